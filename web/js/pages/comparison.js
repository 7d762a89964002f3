// A study's results side by side: one row per session × stream with its exposure
// metrics, grouped by the columns chosen (n, mean, s.d., range), with a chart of
// the groups' means and the table as CSV.
import { api, qs } from '../api.js';
import { page, esc, num, showError, hashParams } from '../ui.js';
import { chart } from '../chart.js';

const COLUMNS = ['activity', 'condition', 'placement', 'subject_code', 'sex', 'posture', 'role', 'kind', 'label'];
const METRIC_LABELS = { a8_m_s2: 'A(8) (m/s²)', a_hv_m_s2: 'a_hv (m/s²)', a_w_max_m_s2: 'highest k·a_w (m/s²)', vdv_m_s1_75: 'VDV (m/s^1.75)' };

export async function view(id) {
  const p = hashParams();
  const choice = {
    group_by: p.get('group_by') ?? 'activity,condition,placement',
    kind: p.get('kind') ?? '',
    role: p.get('role') ?? 'source',
    exposure_hours: p.get('exposure_hours') ?? '8',
    metric: p.get('metric') ?? 'a8_m_s2',
  };
  const study = await api('GET', `/studies/${id}`);
  const grouped = new Set(choice.group_by.split(',').filter(Boolean));
  const main = page(
    `Comparison: ${study.name}`,
    `<form id="comparison-form" class="panel" aria-label="What to compare">
      <fieldset class="checks"><legend>Group by</legend>${COLUMNS.map((c) => `<label class="check"><input type="checkbox" name="group" value="${c}"${grouped.has(c) ? ' checked' : ''}> ${c.replace('_', ' ')}</label>`).join('')}</fieldset>
      <div class="inline">
        <label>Streams <select name="role"><option value="source">where exposure is measured</option><option value="body">on the body</option><option value="">all</option></select></label>
        <label>Exposure <select name="kind"><option value="">by placement</option><option value="hand-arm">hand-arm (ISO 5349)</option><option value="whole-body">whole-body (ISO 2631)</option></select></label>
        <label>Daily duration (h) <input name="exposure_hours" type="number" min="0.01" max="24" step="any" class="short" value="${esc(choice.exposure_hours)}"></label>
        <label>Chart <select name="metric">${Object.entries(METRIC_LABELS).map(([k, v]) => `<option value="${k}">${esc(v)}</option>`).join('')}</select></label>
        <button type="submit">Compare</button>
        <a class="button secondary" id="comparison-csv" href="#">Download CSV</a>
      </div>
    </form>
    <p id="comparison-status" class="hint" aria-live="polite">computing the study's exposures…</p>
    <section class="panel"><h3>Groups</h3><div class="chart groups"></div><div id="groups"></div></section>
    <section class="panel"><h3>Every stream</h3><div id="rows"></div></section>`,
  );
  const form = main.querySelector('#comparison-form');
  for (const k of ['role', 'kind', 'metric']) form.elements[k].value = choice[k];
  form.addEventListener('submit', (e) => {
    e.preventDefault();
    const f = new FormData(form);
    const q = new URLSearchParams({ group_by: f.getAll('group').join(','), role: f.get('role'), kind: f.get('kind'), exposure_hours: f.get('exposure_hours'), metric: f.get('metric') });
    location.hash = `#/studies/${id}/comparison?${q}`;
  });
  const query = { group_by: choice.group_by, kind: choice.kind || undefined, role: choice.role || undefined, exposure_hours: choice.exposure_hours };
  main.querySelector('#comparison-csv').href = `/api/v1/studies/${id}/comparison${qs({ ...query, format: 'csv' })}`;
  const status = main.querySelector('#comparison-status');
  try {
    const c = await api('GET', `/studies/${id}/comparison${qs(query)}`);
    status.textContent = `${c.rows.length} stream${c.rows.length === 1 ? '' : 's'} in ${c.groups.length} group${c.groups.length === 1 ? '' : 's'}; A(8) for ${num(c.exposure_hours, 2)} h.`;
    const stats = (s) => (s ? `${num(s.mean)}${s.sd != null ? ` ± ${num(s.sd)}` : ''} <span class="hint">(${num(s.min)}–${num(s.max)}, n = ${s.n})</span>` : '–');
    main.querySelector('#groups').innerHTML = `<div class="table-scroll"><table class="groups"><thead><tr>${c.group_by.map((g) => `<th>${esc(g.replace('_', ' '))}</th>`).join('')}<th>n</th><th>subjects</th>${Object.values(METRIC_LABELS).map((l) => `<th>${esc(l)} mean ± s.d.</th>`).join('')}</tr></thead><tbody>${
      c.groups.map((g) => `<tr>${c.group_by.map((k) => `<td>${esc(g.key[k])}</td>`).join('')}<td>${g.n}</td><td>${g.subjects}</td>${Object.keys(METRIC_LABELS).map((m) => `<td>${stats(g.metrics[m])}</td>`).join('')}</tr>`).join('') ||
      `<tr><td colspan="${c.group_by.length + 6}">No streams with samples.</td></tr>`
    }</tbody></table></div>`;
    main.querySelector('#rows').innerHTML = `<div class="table-scroll"><table class="rows"><thead><tr><th>Session</th><th>Subject</th><th>Activity</th><th>Condition</th><th>Placement</th><th>Kind</th><th>a_w x, y, z (m/s²)</th><th>a_hv / k·a_w max</th><th>A(8)</th><th>VDV</th><th>Crest</th></tr></thead><tbody>${
      c.rows.map((r) => `<tr><td><a href="#/sessions/${r.session_id}">#${r.session_id}</a></td><td>${esc(r.subject_code)}</td><td>${esc(r.activity)}</td><td>${esc(r.condition)}</td><td>${esc(r.placement)}${r.label ? ` (${esc(r.label)})` : ''}</td><td>${esc(r.kind)}</td>
        <td>${[r.a_w_x_m_s2, r.a_w_y_m_s2, r.a_w_z_m_s2].map((v) => num(v)).join(', ')}</td><td>${num(r.a_hv_m_s2 ?? r.a_w_max_m_s2)}</td><td>${num(r.a8_m_s2)}</td><td>${num(r.vdv_m_s1_75)}</td><td>${num(r.crest_factor)}</td></tr>`).join('')
    }</tbody></table></div>`;
    // The chosen metric's group means as bars, one per group.
    const withMetric = c.groups.filter((g) => g.metrics[choice.metric]);
    if (withMetric.length) {
      await chart(main.querySelector('.chart.groups'), {
        xLabel: `group (${c.group_by.join(' · ')})`,
        yLabel: METRIC_LABELS[choice.metric],
        bars: true,
        series: [{ label: `mean ${METRIC_LABELS[choice.metric]}` }],
        data: [withMetric.map((_, i) => i), withMetric.map((g) => g.metrics[choice.metric].mean)],
        xAxis: { values: (u, splits) => splits.map((i) => (Number.isInteger(i) && withMetric[i] ? Object.values(withMetric[i].key).join(' · ') : '')) },
      });
    }
  } catch (err) {
    showError(status, err);
  }
}
