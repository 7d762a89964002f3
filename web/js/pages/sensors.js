// Sensors (lab equipment) and their calibration: the six-position wizard runs on a
// capture (POST /sensors/{id}/calibration, multipart "file"; ?dry_run=true previews).
import { api, all, upload } from '../api.js';
import { page, esc, num, date, onSubmit, showError } from '../ui.js';
import { chart } from '../chart.js';

const AXIS_COLORS = { x: '#1f6feb', y: '#d1242f', z: '#1a7f37' };

const calText = (c) =>
  c ? `offset ${c.offset_m_s2.map((v) => num(v, 3)).join(' / ')} m/s², gain ${c.gain.map((v) => num(v, 4)).join(' / ')} (${esc(c.method)}, ${esc(c.date)})` : 'not calibrated';

export async function list() {
  const sensors = await all('/sensors');
  const main = page(
    'Sensors and calibration',
    `<table><thead><tr><th>Serial</th><th>Model</th><th>Range</th><th>Resolution</th><th>Calibration</th></tr></thead><tbody>${
      sensors.map((s) => `<tr><td><a href="#/sensors/${s.id}">${esc(s.serial)}</a></td><td>${esc(s.model)}</td><td>±${num(s.range_g, 0)} g</td>
        <td>${esc(s.resolution)}</td><td>${calText(s.calibration)}</td></tr>`).join('') || '<tr><td colspan="5">No sensors registered.</td></tr>'
    }</tbody></table>
    <form id="new-sensor" class="panel inline" aria-label="Register a sensor">
      <label>Model <input name="model" required value="ADXL345"></label>
      <label>Serial or board label <input name="serial" required></label>
      <label>Range <select name="range_g"><option value="2">±2 g</option><option value="4">±4 g</option><option value="8">±8 g</option><option value="16" selected>±16 g</option></select></label>
      <label>Resolution <select name="resolution"><option value="full_resolution">full resolution (3.9 mg/LSB)</option><option value="10_bit">10 bit</option></select></label>
      <button type="submit">Register sensor</button>
      <p id="sensor-error" hidden></p>
    </form>`,
  );
  onSubmit(main.querySelector('#new-sensor'), main.querySelector('#sensor-error'), async (v) => {
    const s = await api('POST', '/sensors', { model: v.model, serial: v.serial, range_g: Number(v.range_g), resolution: v.resolution });
    location.hash = `#/sensors/${s.id}`;
  });
}

const POSITIONS = ['+x up', '−x up', '+y up', '−y up', '+z up', '−z up'];

export async function detail(id) {
  const [s, fr] = await Promise.all([api('GET', `/sensors/${id}`), api('GET', `/sensors/${id}/frequency-response`)]);
  const latest = fr.responses[0];
  const main = page(
    `Sensor ${s.serial}`,
    `<p><a href="#/sensors">← All sensors</a> · ${esc(s.model)}, ±${num(s.range_g, 0)} g, ${esc(s.resolution)}, registered ${date(s.created_at)}</p>
    <section class="panel"><h3>Current calibration</h3><p id="current">${calText(s.calibration)}</p>
      ${s.calibration ? '<button type="button" id="clear" class="secondary">Clear calibration</button>' : ''}</section>
    <section class="panel" aria-labelledby="fr-title"><h3 id="fr-title">Frequency response</h3>
      ${latest
        ? `<p class="hint">Measured ${date(latest.created_at)} against the reference beside it (<a href="#/sessions/${latest.session_id}/agreement">session #${latest.session_id}</a>): |H1|, sensor per unit reference, per one-third-octave band where the two are coherent (γ² ≥ 0.5)${fr.responses.length > 1 ? `; ${fr.responses.length - 1} earlier measurement(s) kept` : ''}.</p><div class="chart" id="frequency-response"></div>`
        : '<p class="hint">Not measured: compare the sensor with a reference beside it on a shaker sweep (a session\'s sensor agreement page) and keep the response there.</p>'}
    </section>
    <section class="panel" aria-labelledby="wizard-title"><h3 id="wizard-title">Six-position calibration</h3>
      <ol class="steps">
        <li>Record one capture with the sensor resting still in each of the six positions in turn, a few seconds each:
          ${POSITIONS.map((p) => `<span class="chip">${p}</span>`).join(' ')}.</li>
        <li>Choose the capture file and preview: the server finds the six rests and fits offset and gain per axis against 1 g.</li>
        <li>Check the result and save it; data of streams recorded with this sensor is corrected with it.</li>
      </ol>
      <form id="wizard" class="inline">
        <label>Capture <input name="file" type="file" required></label>
        <button type="submit">Preview calibration</button>
        <button type="button" id="save" disabled>Save calibration</button>
      </form>
      <progress max="1" value="0" aria-label="Upload progress"></progress>
      <div id="cal-result" aria-live="polite"></div>
    </section>`,
  );
  if (latest) {
    const axes = Object.entries(latest.response.axes);
    const bands = axes[0]?.[1].bands.map((b) => b.nominal_hz) ?? [];
    await chart(main.querySelector('#frequency-response'), {
      xLabel: 'frequency (Hz)',
      yLabel: '|H1| sensor / reference',
      logX: true,
      series: axes.map(([axis]) => ({ label: `|H1| ${axis}`, color: AXIS_COLORS[axis], points: true, width: 1.5 })),
      data: [bands, ...axes.map(([, x]) => bands.map((f) => {
        const b = x.bands.find((c) => c.nominal_hz === f);
        return b && b.coherence >= 0.5 ? b.h1_magnitude : null;
      }))],
    });
  }
  const form = main.querySelector('#wizard');
  const out = main.querySelector('#cal-result');
  const bar = main.querySelector('progress');
  const save = main.querySelector('#save');
  const send = async (dry) => {
    const file = form.elements.file.files[0];
    if (!file) throw Object.assign(new Error('Choose a capture file first.'), { field: 'file' });
    return upload(`/sensors/${id}/calibration${dry ? '?dry_run=true' : ''}`, file, (p) => (bar.value = p));
  };
  form.addEventListener('submit', async (e) => {
    e.preventDefault();
    save.disabled = true;
    try {
      const r = await send(true);
      out.innerHTML = result(r, true);
      save.disabled = false;
    } catch (err) {
      showError(out, err, form);
    }
  });
  save.addEventListener('click', async () => {
    save.disabled = true;
    try {
      const r = await send(false);
      out.innerHTML = result(r, false);
      const fresh = await api('GET', `/sensors/${id}`);
      main.querySelector('#current').innerHTML = calText(fresh.calibration);
    } catch (err) {
      save.disabled = false;
      showError(out, err, form);
    }
  });
  main.querySelector('#clear')?.addEventListener('click', async () => {
    try {
      await api('PATCH', `/sensors/${id}`, { calibration: null });
      await detail(id);
    } catch (err) {
      showError(out, err);
    }
  });
}

function result(r, preview) {
  const c = r.calibration ?? r;
  const off = c.offset_m_s2 ?? [];
  const gain = c.gain ?? [];
  const positions = r.positions ?? r.rests ?? [];
  return `<p class="${preview ? 'hint' : 'ok-msg'}">${preview ? 'Preview: not saved yet.' : 'Saved.'}</p>
    <table class="kv"><thead><tr><th>Axis</th><th>Offset (m/s²)</th><th>Gain</th></tr></thead><tbody>${
      ['x', 'y', 'z'].map((a, i) => `<tr><th scope="row">${a}</th><td>${num(off[i], 4)}</td><td>${num(gain[i], 5)}</td></tr>`).join('')
    }</tbody></table>
    ${r.residual_m_s2 != null ? `<p>Residual ${num(r.residual_m_s2, 4)} m/s².</p>` : ''}
    ${positions.length ? `<p class="hint">${positions.length} rest positions found.</p>` : ''}
    ${r.warnings?.length ? `<ul class="warnings">${r.warnings.map((w) => `<li>${esc(w.message ?? w)}</li>`).join('')}</ul>` : ''}`;
}

