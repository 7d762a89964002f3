// One session: a panel per stream (zoomable time series decimated by the server,
// spectrum, one-third-octave bars, exposure card) and the transmissibility between two
// chosen streams.
import { api, qs, ApiError, CSRF } from '../api.js';
import { page, esc, num, date, hours, light, showError, options, VALUES } from '../ui.js';
import { chart } from '../chart.js';

const POINTS = 2000;

export async function view(id) {
  const [session, streams] = await Promise.all([api('GET', `/sessions/${id}`), api('GET', `/sessions/${id}/streams`)]);
  const subject = await api('GET', `/subjects/${session.subject_id}`).catch(() => null);
  const main = page(
    `Session #${session.id}: ${session.activity}${session.condition ? ` · ${session.condition}` : ''}`,
    `<p class="meta">Subject <a href="#/subjects/${session.subject_id}">${esc(subject?.code ?? session.subject_id)}</a>
      · ${esc(session.posture || 'posture not recorded')} · ${esc(session.location || 'location not recorded')} · started ${date(session.started_at)}</p>
    ${session.notes ? `<p>${esc(session.notes)}</p>` : ''}
    <div class="toolbar">
      <a class="button" href="#/sessions/${id}/upload">Upload captures</a>
      <a class="button" href="#/sessions/${id}/live">Live view</a>
      ${colocated(streams) ? `<a class="button" id="agreement-link" href="#/sessions/${id}/agreement">Sensor agreement</a>` : ''}
      <a class="button secondary" id="report-pdf" href="/api/v1/sessions/${id}/report?format=pdf" download="session-${id}.pdf">Download PDF report</a>
      <a class="button secondary" href="/api/v1/sessions/${id}/report?format=html" target="_blank" rel="noopener">HTML report</a>
      <button type="button" class="secondary danger" id="delete-session">Delete session</button>
      <span id="report-status" class="hint" aria-live="polite"></span>
      <label>Exposure <select id="kind"><option value="">by placement (a handle hand-arm; a seat, floor or deck whole-body)</option><option value="hand-arm">hand-arm (ISO 5349)</option><option value="whole-body">whole-body (ISO 2631)</option></select></label>
      <label>Daily duration (h) <input id="exposure-hours" type="number" min="0.01" max="24" step="any" value="8" class="short"></label>
      <label>MTVV <select id="running-rms"><option value="linear">linear 1 s window</option><option value="exponential">exponential τ = 1 s ("slow")</option></select></label>
    </div>
    ${streams.length === 0 ? `<p>No streams yet: <a href="#/sessions/${id}/upload">upload a capture</a> or stream one live.</p>` : ''}
    <div id="streams"></div>
    ${streams.length >= 2 ? transmissibilityForm(streams) : ''}`,
  );
  const panels = main.querySelector('#streams');
  const cards = [];
  for (const st of streams) {
    const section = document.createElement('section');
    section.className = 'panel stream';
    section.setAttribute('aria-labelledby', `stream-${st.id}-title`);
    section.innerHTML = `<h3 id="stream-${st.id}-title">${esc(st.placement)}${st.label ? ` (${esc(st.label)})` : ''} <button type="button" class="small secondary danger delete-stream" aria-label="Delete stream #${st.id}">Delete</button> <span class="meta">stream #${st.id} · ${st.sample_count} samples at ${num(st.sample_rate_hz, 0)} Hz${st.axes && st.axes.length < 3 ? ` · axes ${st.axes.join(', ')} only` : ''}${st.axis_orientation ? ` · ${esc(st.axis_orientation)}` : ''}</span></h3>
      <div class="stream-grid">
        <div class="exposure card" aria-live="polite"><p class="pending">computing exposure…</p></div>
        <div class="chart-box wide">
          <div class="chart-head"><h4>Time series</h4>
            <span class="zoom" role="group" aria-label="Zoom the time series">
              <button type="button" class="small" data-zoom="in">Zoom in</button>
              <button type="button" class="small" data-zoom="out">Zoom out</button>
              <button type="button" class="small" data-zoom="full">Full record</button>
            </span></div>
          <div class="chart ts"></div>
          <p class="hint ts-info">Drag across the chart to zoom; the server sends full resolution once the window is short enough.</p>
        </div>
        <div class="chart-box"><h4>Spectrum (Welch PSD)</h4><div class="chart psd"></div><p class="hint peaks"></p></div>
        <div class="chart-box"><h4>One-third-octave bands</h4><div class="chart bands"></div></div>
        <div class="chart-box wide weighted-box"><h4>Weighted signal</h4><div class="chart weighted"></div>
          <h4>Running r.m.s. (1 s) with the MTVV</h4><div class="chart running"></div><p class="hint mtvv-info"></p></div>
        <div class="chart-box wide"><h4>Spectrogram (z)</h4><div class="chart spectrogram"></div><p class="hint sg-info"></p></div>
      </div>`;
    panels.append(section);
    section.querySelector('.delete-stream').addEventListener('click', async (e) => {
      if (!confirm(`Delete stream #${st.id} (${st.placement}${st.label ? ` ${st.label}` : ''}) with its ${st.sample_count} samples?`)) return;
      try {
        await api('DELETE', `/streams/${st.id}`);
        section.remove();
      } catch (err) {
        showError(section.querySelector('.meta') ?? section, err);
        e.target.disabled = false;
      }
    });
    if (st.kind === 'logged_values') {
      section.querySelector('.meta').textContent = `stream #${st.id} · a meter's logged values`;
      section.querySelector('.stream-grid').innerHTML = `<p class="hint">A human-vibration meter's per-interval values: compared with the sensors beside it on the <a href="#/sessions/${id}/agreement">sensor agreement</a> page; <a href="/api/v1/streams/${st.id}/logged-values?format=csv">download (CSV)</a>.</p>`;
      continue;
    }
    if (!st.sample_count) {
      section.querySelector('.stream-grid').innerHTML = '<p class="hint">No samples yet.</p>';
      continue;
    }
    cards.push([st, section.querySelector('.exposure')]);
    timeSeries(st, section);
    spectrum(st, section);
    bands(st, section);
    spectrogram(st, section);
  }
  main.querySelector('#delete-session').addEventListener('click', async () => {
    if (!confirm(`Delete session #${id} with its ${streams.length} stream(s) and their samples? This cannot be undone.`)) return;
    try {
      await api('DELETE', `/sessions/${id}`);
      location.hash = '#/sessions';
    } catch (err) {
      showError(main.querySelector('#report-status'), err);
    }
  });
  const refresh = () => cards.forEach(([st, el]) => {
    exposure(st, el);
    weightedSignal(st, el.closest('section'));
  });
  // The report links ask what the cards show: `name` set to `value` (removed when empty).
  const reportParam = (name, value) => {
    for (const a of main.querySelectorAll('a[href*="/report?"]')) {
      const url = new URL(a.getAttribute('href'), location.origin);
      if (value) url.searchParams.set(name, value);
      else url.searchParams.delete(name);
      a.setAttribute('href', url.pathname + url.search);
    }
  };
  main.querySelector('#kind').addEventListener('change', () => {
    refresh();
    reportParam('kind', document.getElementById('kind').value);
  });
  main.querySelector('#exposure-hours').addEventListener('change', () => {
    refresh();
    // As the cards read it: an empty or zero duration is the 8-h day.
    reportParam('exposure_hours', String(Number(document.getElementById('exposure-hours').value) || 8));
  });
  // A long session's report takes seconds: it is fetched here, with the server's
  // progress on each stream shown meanwhile, then saved.
  main.querySelector('#report-pdf').addEventListener('click', (e) => {
    e.preventDefault();
    downloadReport(e.currentTarget, streams.filter((st) => st.sample_count), main.querySelector('#report-status'));
  });
  main.querySelector('#running-rms').addEventListener('change', () => {
    refresh();
    reportParam('running_rms', document.getElementById('running-rms').value);
  });
  refresh();
  const tf = main.querySelector('#transmissibility');
  if (tf) tf.addEventListener('submit', (e) => {
    e.preventDefault();
    transmissibility(id, tf);
  });
}

// A(8) ± U under the study's uncertainty budget (ISO 5349-2), when the study keeps one.
function uncertaintyRow(u) {
  return `<tr><th scope="row">A(8) ± U <span class="hint">(k = ${num(u.coverage_factor, 2)})</span></th>
    <td>${num(u.value_m_s2)} ± ${num(u.expanded_uncertainty_m_s2)} m/s² <span class="hint">(${num(u.lower_m_s2)} to ${num(u.upper_m_s2)} m/s²; the study's budget, u<sub>rel</sub> ${num(100 * u.relative_combined_uncertainty, 1)} %)</span></td></tr>`;
}

async function exposure(st, el) {
  const asked = document.getElementById('kind').value;
  const h = Number(document.getElementById('exposure-hours').value) || 8;
  const running = document.getElementById('running-rms').value;
  el.innerHTML = '<p class="pending">computing exposure…</p>';
  // A long stream takes seconds: show how far the server is while waiting.
  const poll = setInterval(() => showProgress(st, el, 'exposure'), 500);
  try {
    const e = await api('GET', `/streams/${st.id}/exposure${qs({ kind: asked || undefined, exposure_hours: h, running_rms: running })}`);
    clearInterval(poll);
    // Without a choice the server takes the placement's kind; the document says which.
    const kind = e.kind;
    const onBody = e.warnings?.some((w) => w.code === 'body_placement');
    const segs = e.segments ?? [];
    const d = e.daily ?? {};
    const value = kind === 'hand-arm' ? `a_hv ${num(e.a_hv_m_s2)} m/s²` : `a_w ${num(Math.max(...['x', 'y', 'z'].map((a) => (e.axes?.[a]?.weighted_rms_m_s2 ?? 0) * (e.axes?.[a]?.k ?? 1))))} m/s²`;
    const [eav, elv] = VALUES[kind];
    el.innerHTML = `<h4>${onBody ? 'Transmitted vibration' : 'Exposure'} (${esc(kind)})</h4>
      ${onBody ? `<p class="hint">On the body (${esc(st.placement)}): what the body transmits here, not an exposure; the A(8) below is for comparison only.</p>` : ''}
      ${light(d.status, `A(8) ${num(d.a8_m_s2)} m/s²`)}
      <table class="kv"><tbody>
        <tr><th scope="row">${kind === 'hand-arm' ? 'Vibration total value' : 'Highest weighted axis'}</th><td>${value}</td></tr>
        <tr><th scope="row">A(8) for ${num(h, 2)} h</th><td>${num(d.a8_m_s2)} m/s² <span class="hint">(action ${eav}, limit ${elv})</span></td></tr>
        ${e.a8_uncertainty ? uncertaintyRow(e.a8_uncertainty) : ''}
        <tr><th scope="row">Exposure points</th><td>${num(d.points, 0)} <span class="hint">(action 100, limit 400)</span></td></tr>
        ${kind === 'whole-body' ? `<tr><th scope="row">VDV</th><td>${num(d.vdv_m_s1_75)} m/s<sup>1.75</sup></td></tr>` : ''}
        <tr><th scope="row">Time allowed before action value</th><td>${hours(d.time_to_action_value_h)}</td></tr>
        <tr><th scope="row">Time allowed before limit value</th><td>${hours(d.time_to_limit_value_h)}</td></tr>
        ${e.guidance ? guidanceRows(e.guidance) : ''}
        <tr><th scope="row">Analysed</th><td>${num(e.duration_s, 1)} s at ${num(e.sample_rate_hz, 2)} Hz${segs.length > 1 ? ` in ${segs.length} segments (pauses or resets split the record)` : ''}</td></tr>
      </tbody></table>
      ${e.warnings?.length ? `<details><summary>${e.warnings.length} warning${e.warnings.length === 1 ? '' : 's'}</summary><ul>${e.warnings.map((w) => `<li>${esc(w.message)}</li>`).join('')}</ul></details>` : '<p class="hint">No warnings.</p>'}`;
    // Where exposure is measured (not on the body): the shocks, and the motion sickness dose.
    if (!onBody) sourceRows(st, el.querySelector('table.kv tbody'), kind, h);
  } catch (err) {
    clearInterval(poll);
    showError(el, err);
  }
}

/** The shock events and (whole-body) the motion sickness dose, as rows added before
 * "Analysed" once their stored analyses answer. */
async function sourceRows(st, body, kind, h) {
  const row = (label, html) => {
    const tr = document.createElement('tr');
    tr.innerHTML = `<th scope="row">${label}</th><td>${html}</td>`;
    body.insertBefore(tr, body.lastElementChild);
  };
  const failed = (err) => `<span class="hint">${esc(err?.message ?? String(err))}</span>`;
  try {
    const s = await api('GET', `/streams/${st.id}/shocks${qs({ kind })}`);
    const above = `above ${num(s.options.threshold_m_s2)} m/s² on ${esc(s.axis)} (${esc(s.weighting)})`;
    row('Shock events', s.count
      ? `${s.count} ${above}, carrying ${num(100 * s.events_share_of_dose, 1)} % of the VDV⁴`
      : `none ${above}`);
  } catch (err) {
    row('Shock events', failed(err));
  }
  if (kind !== 'whole-body') return;
  try {
    const m = await api('GET', `/streams/${st.id}/motion-sickness${qs({ exposure_hours: h })}`);
    row('Motion sickness (MSDV<sub>z</sub>)', m.meets_minimum_duration
      ? `${num(m.msdv_z_m_s1_5)} m/s<sup>1.5</sup> over ${num(m.counted_s, 0)} s; ${num(m.msdv_z_exposure_m_s1_5)} over ${num(h, 2)} h (about ${num(m.vomiting_incidence_exposure_percent, 1)} % may vomit, Annex D)`
      : `not assessed: ${num(m.counted_s, 1)} s counted, under the 240 s the dose needs`);
  } catch (err) {
    row('Motion sickness (MSDV<sub>z</sub>)', failed(err));
  }
}

const ZONE = { below_zone: 'below the zone', within_zone: 'within the zone (caution)', above_zone: 'above the zone (health risks likely)' };

/** ISO 2631-1's health guidance (Annex B) and comfort (Annex C) of a whole-body document. */
function guidanceRows(g) {
  const h = g.health;
  const labels = (g.comfort.reactions ?? []).map((r) => r.replaceAll('_', ' ')).join(' or ');
  return `<tr><th scope="row">Health guidance (ISO 2631-1 Annex B)</th><td>${ZONE[h.b1.verdict] ?? esc(h.b1.verdict)} by (B.1), ${ZONE[h.b2.verdict] ?? esc(h.b2.verdict)} by (B.2); VDV ${ZONE[g.vdv.verdict] ?? esc(g.vdv.verdict)}
      <span class="hint">(k·a_w ${num(h.a_w_m_s2)} m/s² over ${num(h.duration_h, 2)} h; ${esc(h.note)})</span></td></tr>
    <tr><th scope="row">Comfort (a_v, Annex C)</th><td>${num(g.comfort.a_v_m_s2)} m/s²: ${esc(labels)}</td></tr>`;
}

/** Fetches the report `link` points at, showing the progress of its analyses in `status`, then saves it. */
async function downloadReport(link, streams, status) {
  if (link.dataset.busy) return;
  link.dataset.busy = '1';
  status.className = 'hint';
  status.removeAttribute('role');
  status.innerHTML = '<span class="pending">preparing the report…</span>';
  const poll = setInterval(() => reportProgress(streams, status), 500);
  try {
    let r;
    try {
      r = await fetch(link.getAttribute('href'), { headers: CSRF, credentials: 'same-origin' });
    } catch (e) {
      throw new ApiError(0, { detail: `The server cannot be reached (${e.message}).` });
    }
    if (!r.ok) {
      const problem = await r.json().catch(() => null);
      throw new ApiError(r.status, problem);
    }
    const url = URL.createObjectURL(await r.blob());
    const save = document.createElement('a');
    save.href = url;
    save.download = link.getAttribute('download');
    document.body.append(save);
    save.click();
    save.remove();
    setTimeout(() => URL.revokeObjectURL(url), 60_000);
    status.textContent = 'report saved';
  } catch (err) {
    showError(status, err);
  } finally {
    clearInterval(poll);
    delete link.dataset.busy;
  }
}

/** What the report's analyses on `streams` have done so far, in `status`. */
async function reportProgress(streams, status) {
  const answers = await Promise.all(streams.map((st) => api('GET', `/streams/${st.id}/progress`).catch(() => null)));
  const pending = status.querySelector('.pending');
  if (!pending) return;
  const running = answers.flatMap((p, i) => (p?.running ?? []).map((r) => ({ ...r, stream: streams[i] })));
  pending.innerHTML = running.length
    ? `preparing the report: ${running.map((r) => `${esc(r.stream.placement)} ${esc(r.analysis)} <progress max="1" value="${r.fraction}" aria-label="Progress of the ${esc(r.analysis)} of stream ${r.stream.id}"></progress> ${num(100 * r.fraction, 0)} %`).join(' · ')}`
    : 'preparing the report…';
}

/** While `el` still waits for `analysis` of stream `st`: its progress (GET /streams/{id}/progress). */
async function showProgress(st, el, analysis) {
  try {
    const p = await api('GET', `/streams/${st.id}/progress`);
    const r = p.running.find((x) => x.analysis === analysis);
    const pending = el.querySelector('.pending');
    if (!r || !pending) return;
    pending.innerHTML = `computing ${esc(analysis)}… <progress max="1" value="${r.fraction}" aria-label="Progress of the ${esc(analysis)}"></progress>
      ${num(100 * r.fraction, 0)} % of ${r.samples_per_pass.toLocaleString()} samples, ${num(r.elapsed_s, 1)} s`;
  } catch {
    // The answer itself reports any failure.
  }
}

async function timeSeries(st, section) {
  const box = section.querySelector('.ts');
  const info = section.querySelector('.ts-info');
  let full = null;
  let plot = null;
  let rate = st.sample_rate_hz;
  const load = async (from, to) => {
    const d = await api('GET', `/streams/${st.id}/samples${qs({ format: 'json', max_points: POINTS, from_s: from, to_s: to })}`);
    // An axis the stream did not measure is null: plotted as a gap.
    return [d.t_s, ...[d.x_m_s2, d.y_m_s2, d.z_m_s2].map((a) => a ?? d.t_s.map(() => null))];
  };
  const show = async (from, to) => {
    try {
      const data = await load(from, to);
      const n = data[0].length;
      if (from === undefined) full = [data[0][0], data[0][n - 1]];
      const span = from === undefined ? full : [from, to];
      const secs = span[1] - span[0];
      if (from === undefined) rate = st.sample_count / Math.max(secs, 1e-9);
      const fullRes = secs * rate <= POINTS;
      info.textContent = `${num(span[0], 3)}–${num(span[1], 3)} s: ${n} points${fullRes ? ' (full resolution)' : ' (decimated min/max by the server)'}.`;
      if (!plot) {
        plot = await chart(box, {
          xLabel: 'time (s)',
          yLabel: 'm/s²',
          series: ['x', 'y', 'z'].map((a) => ({ label: (st.axes ?? ['x', 'y', 'z']).includes(a) ? a : `${a} (not measured)` })),
          data,
          cursor: { drag: { x: true, y: false, setScale: false } },
          hooks: {
            setSelect: [
              (u) => {
                if (u.select.width < 3) return;
                const a = u.posToVal(u.select.left, 'x');
                const b = u.posToVal(u.select.left + u.select.width, 'x');
                u.setSelect({ left: 0, width: 0, top: 0, height: 0 }, false);
                show(a, b);
              },
            ],
          },
        });
        if (plot) plot.over.addEventListener('dblclick', () => show());
      } else {
        plot.setData(data, false);
        plot.setScale('x', { min: span[0], max: span[1] });
      }
      box.dataset.from = span[0];
      box.dataset.to = span[1];
    } catch (err) {
      showError(info, err);
    }
  };
  section.querySelectorAll('[data-zoom]').forEach((b) =>
    b.addEventListener('click', () => {
      if (!full) return;
      const a = Number(box.dataset.from);
      const z = Number(box.dataset.to);
      const mid = (a + z) / 2;
      const half = (z - a) / 2;
      if (b.dataset.zoom === 'full') show();
      else if (b.dataset.zoom === 'in') show(mid - half / 2, mid + half / 2);
      else {
        const lo = Math.max(full[0], mid - half * 2);
        const hi = Math.min(full[1], mid + half * 2);
        if (lo <= full[0] && hi >= full[1]) show();
        else show(lo, hi);
      }
    }),
  );
  await show();
}

async function spectrum(st, section) {
  const box = section.querySelector('.psd');
  try {
    const s = await api('GET', `/streams/${st.id}/spectrum`);
    const f = s.x.frequency_hz;
    const start = f[0] > 0 ? 0 : 1;
    const data = [f.slice(start), ...['x', 'y', 'z'].map((a) => s[a].psd_m2_s4_hz.slice(start).map((v) => Math.max(v, 1e-12)))];
    await chart(box, { xLabel: 'frequency (Hz)', yLabel: '(m/s²)²/Hz', logY: true, series: [{ label: 'x' }, { label: 'y' }, { label: 'z' }], data, height: 200 });
    const peaks = ['x', 'y', 'z'].map((a) => `${a}: ${s[a].peaks.slice(0, 3).map((p) => `${num(p.refined_hz ?? p.frequency_hz, 1)} Hz`).join(', ') || '–'}`);
    section.querySelector('.peaks').textContent = `Peaks — ${peaks.join('; ')}. ${s.segments} segments of ${s.segment_len} (${s.window}), Δf ${num(s.df_hz, 3)} Hz.`;
  } catch (err) {
    showError(box, err);
  }
}

async function bands(st, section) {
  const box = section.querySelector('.bands');
  try {
    const t = await api('GET', `/streams/${st.id}/third-octave`);
    const labels = t.x.bands.map((b) => b.nominal_hz);
    // Grouped bars: x, y, z side by side around each band's index.
    const x = [];
    const ys = [[], [], []];
    t.x.bands.forEach((_, i) => {
      ['x', 'y', 'z'].forEach((a, k) => {
        x.push(i + (k - 1) * 0.28);
        ys.forEach((col, j) => col.push(j === k ? t[a].bands[i].band_rms_m_s2 : null));
      });
    });
    await chart(box, {
      xLabel: 'band centre (Hz)',
      yLabel: 'r.m.s. (m/s²)',
      bars: true,
      series: [{ label: 'x' }, { label: 'y' }, { label: 'z' }],
      data: [x, ...ys],
      height: 200,
      cursor: { drag: { x: false, y: false } },
      xAxis: {
        splits: () => labels.map((_, i) => i).filter((i) => i % Math.ceil(labels.length / 8) === 0),
        values: (u, splits) => splits.map((i) => fmtHz(labels[i])),
      },
    });
  } catch (err) {
    showError(box, err);
  }
}

/** The frequency-weighted signal (each bucket's least and greatest value, drawn as
 * its envelope) and its running r.m.s. with each axis's MTVV marked, for the page's
 * exposure choice: the exposure's own weighting pass, so the peaks and the MTVV
 * are the card's. */
async function weightedSignal(st, section) {
  const info = section.querySelector('.mtvv-info');
  const asked = document.getElementById('kind').value;
  const running = document.getElementById('running-rms').value;
  info.textContent = 'weighting the signal…';
  try {
    const d = await api('GET', `/streams/${st.id}/weighted-signal${qs({ kind: asked || undefined, running_rms: running })}`);
    const axes = ['x', 'y', 'z'];
    const measured = st.axes ?? axes;
    const label = (a, i) => `${a} (${d.weightings[i]})${measured.includes(a) ? '' : ' not measured'}`;
    // Each bucket's least then greatest value at its time: the envelope as one line.
    const sig = d.signal;
    const t = sig.t_s.flatMap((v) => [v, v]);
    const envelope = axes.map((a) => sig[`${a}_min_m_s2`].flatMap((lo, i) => [lo, sig[`${a}_max_m_s2`][i]]));
    await chart(section.querySelector('.chart.weighted'), {
      xLabel: 'time (s)',
      yLabel: 'weighted m/s²',
      series: axes.map((a, i) => ({ label: label(a, i) })),
      data: [t, ...envelope],
    });
    const r = d.running_rms_m_s2;
    // The MTVV of each axis, marked where its window ends.
    const marks = r.t_s.map(() => null);
    d.mtvv.forEach((m) => {
      if (!m) return;
      const i = r.t_s.indexOf(m.t_s);
      if (i >= 0) marks[i] = Math.max(marks[i] ?? 0, m.value_m_s2);
    });
    await chart(section.querySelector('.chart.running'), {
      xLabel: 'time (s)',
      yLabel: 'running r.m.s. m/s²',
      series: [...axes.map((a, i) => ({ label: label(a, i) })), { label: 'MTVV', color: '#bf8700', line: false, points: { show: true, size: 10, fill: '#bf8700' } }],
      data: [r.t_s, r.x_m_s2, r.y_m_s2, r.z_m_s2, marks],
    });
    info.textContent = d.mtvv.some(Boolean)
      ? `MTVV (${d.running_rms === 'exponential' ? 'exponential, τ = 1 s' : 'linear 1 s window'}, ${d.kind}): ${d.mtvv.map((m, i) => (m ? `${axes[i]} ${num(m.value_m_s2)} m/s² at ${num(m.t_s, 1)} s` : `${axes[i]} –`)).join(' · ')}.`
      : 'No MTVV: every segment is shorter than the 1 s window.';
  } catch (err) {
    showError(info, err);
  }
}

/** The z axis's spectrogram (the server averages segments so at most `max_columns` come back), as a heat map. */
async function spectrogram(st, section) {
  const box = section.querySelector('.spectrogram');
  try {
    const width = Math.max(200, Math.min(600, Math.floor(box.clientWidth || 600)));
    const s = await api('GET', `/streams/${st.id}/spectrogram${qs({ axis: 'z', segment_len: 256, max_columns: width })}`);
    const cols = s.psd_m2_s4_hz;
    const bins = s.frequency_hz.length;
    const canvas = document.createElement('canvas');
    canvas.width = cols.length;
    canvas.height = bins;
    canvas.setAttribute('role', 'img');
    canvas.setAttribute('aria-label', `Spectrogram of the z axis: ${cols.length} columns over ${num(s.time_s.at(-1) ?? 0, 1)} s, 0 to ${num(s.frequency_hz.at(-1), 0)} Hz, colour the PSD in decibels`);
    canvas.className = 'heatmap';
    const ctx = canvas.getContext('2d');
    const image = ctx.createImageData(cols.length, bins);
    // Decibels over the 60 dB below the highest value, dark (low) to yellow (high).
    let top = -Infinity;
    for (const c of cols) for (const v of c) if (v > 0) top = Math.max(top, Math.log10(v));
    cols.forEach((c, i) => {
      c.forEach((v, k) => {
        const level = v > 0 ? Math.min(1, Math.max(0, (Math.log10(v) - top + 6) / 6)) : 0;
        const at = ((bins - 1 - k) * cols.length + i) * 4; // low frequencies at the bottom
        image.data[at] = Math.round(255 * Math.min(1, 1.6 * level));
        image.data[at + 1] = Math.round(255 * level * level);
        image.data[at + 2] = Math.round(255 * Math.max(0, 0.6 - level));
        image.data[at + 3] = 255;
      });
    });
    ctx.putImageData(image, 0, 0);
    box.replaceChildren(canvas);
    section.querySelector('.sg-info').textContent = `Time 0–${num(s.time_s.at(-1) ?? 0, 1)} s across, 0–${num(s.frequency_hz.at(-1), 0)} Hz up; colour: PSD over the 60 dB below its highest value. ${cols.length} columns of ${s.segments_per_column} Welch segment${s.segments_per_column === 1 ? '' : 's'} each (${s.config.segment_len} samples, Δf ${num(s.df_hz, 2)} Hz).`;
  } catch (err) {
    showError(box, err);
  }
}

/** Whether two streams share a placement (co-located sensors to compare). */
const colocated = (streams) => new Set(streams.map((s) => s.placement)).size < streams.length;

const fmtHz = (f) => (f === undefined ? '' : f >= 1000 ? `${f / 1000}k` : String(f));

function transmissibilityForm(streams) {
  const opts = (sel) => options(streams, (s) => s.id, (s) => `${s.placement}${s.label ? ` ${s.label}` : ''} (#${s.id})`, sel);
  // Welch needs several segments in the common span: about a quarter of the shorter record.
  const shortest = Math.min(...streams.map((s) => s.sample_count || 0));
  const seg = Math.max(128, Math.min(1024, 2 ** Math.floor(Math.log2(Math.max(1, shortest / 4)))));
  return `<section class="panel" aria-labelledby="tr-title"><h3 id="tr-title">Transmissibility between two streams</h3>
    <form id="transmissibility" class="inline">
      <label>Input <select name="input">${opts(streams[0].id)}</select></label>
      <label>Output <select name="output">${opts(streams[1].id)}</select></label>
      <label>Axis <select name="axis"><option>z</option><option>x</option><option>y</option></select></label>
      <label>Segment length <select name="segment_len">${[128, 256, 512, 1024, 2048, 4096].map((n) => `<option${n === seg ? ' selected' : ''}>${n}</option>`).join('')}</select></label>
      <button type="submit">Compute H1</button>
    </form>
    <div class="chart tr"></div><p id="tr-msg" class="hint"></p></section>`;
}

async function transmissibility(id, form) {
  const f = new FormData(form);
  const box = document.querySelector('.chart.tr');
  const msg = document.getElementById('tr-msg');
  msg.className = 'hint';
  msg.textContent = 'computing…';
  try {
    const t = await api('GET', `/sessions/${id}/transmissibility${qs({ input: f.get('input'), output: f.get('output'), axis: f.get('axis'), segment_len: f.get('segment_len') })}`);
    const start = t.frequency_hz[0] > 0 ? 0 : 1;
    await chart(box, {
      xLabel: 'frequency (Hz)',
      yLabel: '|H1|',
      logY: true,
      series: [{ label: '|H1|' }, { label: 'coherence γ²', scale: 'y2', color: '#888' }],
      data: [t.frequency_hz.slice(start), t.magnitude.slice(start).map((v) => Math.max(v, 1e-9)), t.coherence.slice(start)],
    });
    msg.textContent = `H1 from stream #${t.input} to #${t.output}, axis ${t.axis}, at ${num(t.sample_rate_hz, 1)} Hz over the common time span.`;
  } catch (err) {
    showError(msg, err);
  }
}
