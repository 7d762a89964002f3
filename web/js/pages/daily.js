// Daily exposure builder: a worker's day from tasks (measured streams or declared tool
// values, each with a duration; whole-body declared tasks per axis) → A(8), points,
// status, time allowed.
import { api, all } from '../api.js';
import { page, esc, num, hours, light, showError, options, VALUES } from '../ui.js';

export async function view() {
  const sessions = await all('/sessions', 500);
  const streams = (await Promise.all(sessions.slice(0, 100).map((s) => api('GET', `/sessions/${s.id}/streams`).then((l) => l.map((st) => ({ ...st, session: s }))).catch(() => []))))
    .flat()
    .filter((st) => st.sample_count > 0);
  const main = page(
    'Daily exposure',
    `<p>Build a worker's day from tasks: a measured stream, or a tool's declared vibration value, each with its duration.</p>
    <form id="daily" class="panel">
      <label>Kind <select name="kind"><option value="hand-arm">hand-arm (a_hv, ISO 5349)</option><option value="whole-body">whole-body (a_w, ISO 2631)</option></select></label>
      <table class="tasks"><thead><tr><th>Task</th><th>Source</th><th>Value (m/s²) or stream</th><th>Duration (h)</th><th><span class="sr-only">Remove</span></th></tr></thead><tbody id="tasks"></tbody></table>
      <div class="actions">
        <button type="button" id="add-declared" class="secondary">Add declared task</button>
        <button type="button" id="add-measured" class="secondary" ${streams.length ? '' : 'disabled'}>Add measured task</button>
        <button type="submit">Compute the day</button>
      </div>
      <p id="daily-error" hidden></p>
    </form>
    <section id="daily-result" class="panel" hidden aria-live="polite"></section>`,
  );
  const tbody = main.querySelector('#tasks');
  const streamOptions = options(streams, (s) => s.id, (s) => `session #${s.session.id} ${s.session.activity} ${s.session.condition} · ${s.placement} (#${s.id})`);
  const addRow = (measured) => {
    const tr = document.createElement('tr');
    const n = tbody.children.length + 1;
    tr.innerHTML = `<td><input name="name" required value="${measured ? 'measured task' : 'task'} ${n}" aria-label="Task ${n} name"></td>
      <td>${measured ? 'measured stream' : 'declared value'}</td>
      <td>${measured ? `<select name="stream_id" aria-label="Task ${n} stream">${streamOptions}</select>` : `<span class="one-value"><input name="a_hv_m_s2" type="number" min="0" max="1000" step="any" required value="4" aria-label="Task ${n} vibration value (m/s²)" class="short"></span>
        <span class="axis-values" hidden>${['x', 'y', 'z'].map((a) => `<label>${a} <input name="a_w_${a}" type="number" min="0" max="1000" step="any" value="${a === 'z' ? 0.5 : 0.2}" aria-label="Task ${n} a_w ${a} (m/s², before k)" class="short"></label>`).join(' ')}</span>`}</td>
      <td><input name="duration_h" type="number" min="0" max="24" step="any" required value="1" aria-label="Task ${n} duration (h)" class="short"></td>
      <td><button type="button" class="link danger" aria-label="Remove task ${n}">Remove</button></td>`;
    tr.querySelector('button').addEventListener('click', () => tr.remove());
    tbody.append(tr);
    showKind(tr);
  };
  // Whole-body declared tasks give each axis's a_w (before k): the day combines each
  // axis over the tasks, then takes the highest (Directive 2002/44/EC Annex B.1).
  const kindSelect = main.querySelector('[name=kind]');
  const showKind = (tr) => {
    const perAxis = kindSelect.value === 'whole-body';
    const one = tr.querySelector('.one-value');
    if (!one) return;
    one.hidden = perAxis;
    one.querySelector('input').required = !perAxis;
    tr.querySelector('.axis-values').hidden = !perAxis;
    tr.querySelectorAll('.axis-values input').forEach((i) => { i.required = perAxis; });
  };
  kindSelect.addEventListener('change', () => [...tbody.children].forEach(showKind));
  addRow(false);
  main.querySelector('#add-declared').addEventListener('click', () => addRow(false));
  main.querySelector('#add-measured').addEventListener('click', () => addRow(true));
  const form = main.querySelector('#daily');
  const err = main.querySelector('#daily-error');
  const out = main.querySelector('#daily-result');
  form.addEventListener('submit', async (e) => {
    e.preventDefault();
    err.hidden = true;
    const tasks = [...tbody.children].map((tr) => {
      const t = { name: tr.querySelector('[name=name]').value, duration_h: Number(tr.querySelector('[name=duration_h]').value) };
      const s = tr.querySelector('[name=stream_id]');
      if (s) t.stream_id = Number(s.value);
      else if (kindSelect.value === 'whole-body') {
        t.a_w_m_s2 = Object.fromEntries(['x', 'y', 'z'].map((a) => [a, Number(tr.querySelector(`[name=a_w_${a}]`).value)]));
      } else t.a_hv_m_s2 = Number(tr.querySelector('[name=a_hv_m_s2]').value);
      return t;
    });
    try {
      const kind = form.elements.kind.value;
      const r = await api('POST', '/exposure/daily', { kind, tasks });
      // A(8) grows with √T: at the day's mix, the action (limit) value is reached after
      // T · (value / A(8))² hours in all.
      const [eav, elv] = VALUES[kind];
      const left = (v) => (r.a8_m_s2 > 0 ? Math.max(0, r.exposure_h * (v / r.a8_m_s2) ** 2 - r.exposure_h) : null);
      // Already reached: say so, not "0 min".
      const timeLeft = (v, name) => (r.a8_m_s2 >= v ? `<strong>exceeded</strong>: this day is over the ${name} value` : hours(left(v)));
      out.hidden = false;
      out.innerHTML = `<h3>The day</h3>
        ${light(r.status, `A(8) ${num(r.a8_m_s2)} m/s², ${num(r.points, 0)} points`)}
        <table class="kv"><tbody>
          <tr><th scope="row">Total duration</th><td>${num(r.exposure_h, 2)} h</td></tr>
          <tr><th scope="row">Action / limit value</th><td>${eav} / ${elv} m/s² A(8); 100 / ${num(100 * (elv / eav) ** 2, 0)} points</td></tr>
          ${r.dominant_axis ? `<tr><th scope="row">Highest axis</th><td>${esc(r.dominant_axis)} (each axis combined over the tasks first)</td></tr>` : ''}
          ${r.vdv_m_s1_75 != null ? `<tr><th scope="row">Daily VDV</th><td>${num(r.vdv_m_s1_75)} m/s^1.75 (action / limit 9.1 / 21), ${esc((r.vdv_status ?? '').replaceAll('_', ' '))}</td></tr>` : ''}
          <tr><th scope="row">Time left at this mix before the action value</th><td class="time-left-action">${timeLeft(eav, 'action')}</td></tr>
          <tr><th scope="row">Time left at this mix before the limit value</th><td class="time-left-limit">${timeLeft(elv, 'limit')}</td></tr>
        </tbody></table>
        ${r.axes ? `<h4>Axes</h4><table class="axes"><thead><tr><th>Axis</th><th>k</th><th>A(8) (m/s²)</th><th>Points</th><th>VDV (m/s^1.75)</th></tr></thead><tbody>${
          ['x', 'y', 'z'].map((a) => `<tr><td>${a}</td><td>${num(r.k?.[a], 1)}</td><td>${num(r.axes[a].a8_m_s2)}</td><td>${num(r.axes[a].points, 0)}</td><td>${r.axes[a].vdv_m_s1_75 != null ? num(r.axes[a].vdv_m_s1_75) : '—'}</td></tr>`).join('')
        }</tbody></table>` : ''}
        <h4>Tasks</h4>
        <table><thead><tr><th>Task</th><th>Duration (h)</th><th>Partial A(8) (m/s²)</th><th>Points</th></tr></thead><tbody>${
          (r.partials ?? []).map((p, i) => `<tr><td>${esc(p.name)}</td><td>${num(tasks[i]?.duration_h)}</td><td>${num(p.a8_m_s2)}</td><td>${num(p.points, 0)}</td></tr>`).join('')
        }</tbody></table>`;
    } catch (x) {
      showError(err, x);
      const m = /tasks\[(\d+)\]\.?(\w+)?/.exec(x.field ?? '');
      if (m) tbody.children[Number(m[1])]?.querySelector(`[name=${m[2] ?? 'name'}]`)?.focus();
    }
  });
}
