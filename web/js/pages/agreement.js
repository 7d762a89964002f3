// Sensor agreement: a test sensor (the Arduino) against a reference beside it, from
// GET /sessions/{id}/agreement: per axis the lag, the weighted r.m.s. ratio, the
// Bland–Altman bias and limits (plotted), the band ratios, and the correction, which
// a researcher can write into the test sensor's calibration.
import { api, qs } from '../api.js';
import { page, esc, num, options, showError, showOk } from '../ui.js';
import { chart } from '../chart.js';

const AXIS_COLORS = { x: '#1f6feb', y: '#d1242f', z: '#1a7f37' };

const name = (s) => `${s.placement}${s.label ? ` ${s.label}` : ''} (#${s.id})`;

export async function view(id) {
  const [session, streams] = await Promise.all([api('GET', `/sessions/${id}`), api('GET', `/sessions/${id}/streams`)]);
  const withSamples = streams.filter((s) => s.sample_count > 0);
  const logs = streams.filter((s) => s.kind === 'logged_values');
  const reference = withSamples.find((s) => s.label === 'reference') ?? withSamples[0];
  const test = withSamples.find((s) => reference && s.id !== reference.id && s.placement === reference.placement) ?? withSamples.find((s) => s.id !== reference?.id);
  const main = page(
    `Sensor agreement · session #${session.id}`,
    `<p class="meta"><a href="#/sessions/${id}">Back to the session</a> · two sensors side by side, timed on one clock: the slower resampled onto the faster's grid.</p>
    ${withSamples.length < 2 ? '<p>This session needs two streams with samples (label co-located sensors, e.g. <code>reference</code> and <code>arduino</code>).</p>' : ''}
    <form id="agreement-form" class="inline">
      <label>Test sensor <select name="test">${options(withSamples, (s) => s.id, name, test?.id)}</select></label>
      <label>Reference <select name="reference">${options(withSamples, (s) => s.id, name, reference?.id)}</select></label>
      <label>Weighting <select name="kind"><option value="hand-arm">hand-arm (Wh)</option><option value="whole-body">whole-body (Wd, Wd, Wk)</option></select></label>
      <button type="submit">Compare</button>
    </form>
    <p id="agreement-msg" class="hint" aria-live="polite"></p>
    <div id="agreement-result"></div>
    ${logs.length ? `<section class="panel" aria-labelledby="meter-title"><h3 id="meter-title">Against a meter's logged values</h3>
      <form id="meter-form" class="inline">
        <label>Sensor <select name="test">${options(withSamples, (s) => s.id, name, test?.id)}</select></label>
        <label>Meter log <select name="reference">${options(logs, (s) => s.id, name, logs[0].id)}</select></label>
        <label>Weighting <select name="kind"><option value="hand-arm">hand-arm (Wh)</option><option value="whole-body">whole-body (Wd, Wd, Wk)</option></select></label>
        <label>Offset (s) <input name="offset_s" type="number" step="any" placeholder="found" size="8"></label>
        <button type="submit">Compare with the log</button>
      </form>
      <p id="meter-msg" class="hint" aria-live="polite"></p>
      <div id="meter-result"></div></section>` : ''}`,
  );
  const meterForm = main.querySelector('#meter-form');
  if (meterForm) {
    meterForm.addEventListener('submit', async (e) => {
      e.preventDefault();
      await compareLog(id, meterForm);
    });
    if (withSamples.length) await compareLog(id, meterForm);
  }
  const form = main.querySelector('#agreement-form');
  const msg = main.querySelector('#agreement-msg');
  form.addEventListener('submit', async (e) => {
    e.preventDefault();
    await compare(id, form, msg, streams);
  });
  if (withSamples.length >= 2) await compare(id, form, msg, streams);
}

async function compare(id, form, msg, streams) {
  const f = new FormData(form);
  const out = document.getElementById('agreement-result');
  out.innerHTML = '';
  msg.className = 'hint';
  msg.textContent = 'comparing…';
  try {
    const q = { test: f.get('test'), reference: f.get('reference'), kind: f.get('kind') };
    const a = await api('GET', `/sessions/${id}/agreement${qs(q)}`);
    const test = streams.find((s) => String(s.id) === String(a.test));
    msg.textContent = `${num(a.compared_s, 1)} s compared at ${num(a.sample_rate_hz, 1)} Hz on the ${a.grid === 'test' ? 'test sensor' : 'reference'}'s grid (the clocks' mismatch corrected by ${num(1e6 * a.rate_mismatch_corrected_rel, 0)} ppm)${a.truncated ? '; the first 20 min of a longer span' : ''}.`;
    const axes = Object.entries(a.axes);
    out.innerHTML = `<section class="panel" aria-labelledby="ag-table-title"><h3 id="ag-table-title">Per axis</h3>
      <div class="table-scroll"><table id="agreement-table"><thead><tr><th>Axis</th><th>Lag (ms)</th><th>a<sub>w</sub> ratio</th><th>Bias (m/s²)</th><th>Limits of agreement (m/s²)</th><th>Windows</th><th>Gain</th><th>Offset (m/s²)</th></tr></thead><tbody>
      ${axes
        .map(
          ([axis, x]) => `<tr data-axis="${axis}"><td>${axis}</td><td class="n">${num(1000 * x.lag_s, 1)}</td><td class="n">${num(x.a_w_ratio, 3)}</td><td class="n">${num(x.bias_m_s2, 3)}</td>
          <td class="n">${num(x.limits_of_agreement_m_s2[0], 3)} … ${num(x.limits_of_agreement_m_s2[1], 3)}</td><td class="n">${x.windows}</td><td class="n">${num(x.correction.gain, 4)}</td><td class="n">${num(x.correction.offset_m_s2, 3)}</td></tr>`,
        )
        .join('')}</tbody></table></div>
      <p class="hint">Lag: positive when the test sensor is later. a<sub>w</sub> ratio: test / reference. Bland–Altman over ${axes[0]?.[1].windows ?? 0} windows of ${num(axes[0]?.[1].window_s, 0)} s. The gain and offset bring the test onto the reference.</p>
      <div class="toolbar">
        <button type="button" id="apply-correction"${test?.sensor_id ? '' : ' disabled'}>Write the correction into sensor ${test?.sensor_id ? `#${test.sensor_id}` : '(none registered)'}</button>
        <button type="button" id="keep-response" class="secondary"${test?.sensor_id ? '' : ' disabled'}>Keep as the sensor's frequency response</button>
        <span id="apply-msg" class="hint" aria-live="polite">${test?.sensor_id ? '' : 'The test stream has no registered sensor to calibrate.'}</span>
      </div></section>
      <section class="panel" aria-labelledby="ba-title"><h3 id="ba-title">Bland–Altman</h3><div id="bland-altman"></div></section>
      <section class="panel" aria-labelledby="br-title"><h3 id="br-title">One-third-octave band ratio, test / reference (bands with coherence γ² ≥ 0.5)</h3><div class="chart" id="band-ratio"></div></section>`;
    out.querySelector('#bland-altman').innerHTML = blandAltman(axes);
    const bands = axes[0]?.[1].bands.map((b) => b.nominal_hz) ?? [];
    await chart(out.querySelector('#band-ratio'), {
      xLabel: 'frequency (Hz)',
      yLabel: 'test / reference',
      logX: true,
      series: axes.map(([axis]) => ({ label: `ratio ${axis}`, color: AXIS_COLORS[axis], points: true, width: 1.5 })),
      // Only where the two sensors are coherent (γ² ≥ 0.5): elsewhere the ratio is of noise.
      data: [bands, ...axes.map(([, x]) => bands.map((f) => {
        const b = x.bands.find((c) => c.nominal_hz === f);
        return b && b.coherence >= 0.5 ? b.ratio : null;
      }))],
    });
    const keep = out.querySelector('#keep-response');
    keep.addEventListener('click', async () => {
      const box = out.querySelector('#apply-msg');
      keep.disabled = true;
      try {
        const r = await api('POST', `/sessions/${id}/agreement/frequency-response${qs(q)}`);
        box.className = 'hint';
        box.innerHTML = `Frequency response kept with <a href="#/sensors/${r.sensor_id}">sensor #${r.sensor_id}</a>.`;
      } catch (err) {
        showError(box, err);
        keep.disabled = false;
      }
    });
    const apply = out.querySelector('#apply-correction');
    apply.addEventListener('click', async () => {
      const box = out.querySelector('#apply-msg');
      apply.disabled = true;
      try {
        const r = await api('POST', `/sessions/${id}/agreement/correction${qs(q)}`);
        showOk(box, `Sensor #${r.sensor_id} calibrated (${r.calibration.method}): gain ${r.calibration.gain.map((g) => num(g, 4)).join(', ')}, offset ${r.calibration.offset_m_s2.map((o) => num(o, 3)).join(', ')} m/s².`);
      } catch (err) {
        showError(box, err);
        apply.disabled = false;
      }
    });
  } catch (err) {
    showError(msg, err);
  }
}

/** A sensor's stream against a meter's log: per axis the offset found, the ratios and the Bland–Altman limits of the interval values. */
async function compareLog(id, form) {
  const f = new FormData(form);
  const msg = document.getElementById('meter-msg');
  const out = document.getElementById('meter-result');
  out.innerHTML = '';
  msg.className = 'hint';
  msg.textContent = 'comparing with the log…';
  try {
    const q = { test: f.get('test'), reference: f.get('reference'), kind: f.get('kind') };
    if (f.get('offset_s')) q.offset_s = f.get('offset_s');
    const a = await api('GET', `/sessions/${id}/agreement/logged${qs(q)}`);
    const axes = Object.entries(a.axes);
    msg.textContent = `${num(a.compared_s, 1)} s of the sensor at ${num(a.sample_rate_hz, 1)} Hz, over the meter's intervals.`;
    const metric = (x, m) => x.metrics.find((c) => c.metric === m);
    const ratio = (x, m) => (metric(x, m) ? num(metric(x, m).ratio, 3) : '—');
    out.innerHTML = `<div class="table-scroll"><table id="meter-table"><thead><tr><th>Axis</th><th>Offset (s)</th><th>Aligned by</th><th>Correlation</th><th>Intervals</th><th>a<sub>w</sub> ratio</th><th>MTVV ratio</th><th>VDV ratio</th><th>Peak ratio</th><th>Bias (m/s²)</th><th>Limits of agreement (m/s²)</th></tr></thead><tbody>
      ${axes
        .map(
          ([axis, x]) => `<tr data-axis="${axis}"><td>${axis}</td><td class="n">${num(x.offset_s, 3)}</td><td>${esc(x.aligned_by)}</td><td class="n">${x.correlation == null ? '—' : num(x.correlation, 3)}</td><td class="n">${x.intervals}</td>
          <td class="n">${num(x.a_w_ratio, 3)}</td><td class="n">${ratio(x, 'mtvv')}</td><td class="n">${ratio(x, 'vdv')}</td><td class="n">${ratio(x, 'peak')}</td><td class="n">${num(x.bias_m_s2, 3)}</td>
          <td class="n">${num(x.limits_of_agreement_m_s2[0], 3)} … ${num(x.limits_of_agreement_m_s2[1], 3)}</td></tr>`,
        )
        .join('')}</tbody></table></div>
      <p class="hint">Offset: meter time + offset = the sensor's time, found by cross-correlating the two series of a<sub>w</sub> values unless given (a steady vibration has nothing to align on). Ratios: sensor / meter, each computed over the paired intervals as the meter does.</p>
      <div id="meter-bland-altman"></div>`;
    out.querySelector('#meter-bland-altman').innerHTML = blandAltman(
      axes.map(([axis, x]) => [axis, { ...x, reference_windows_m_s2: x.windows.map((w) => w.reference_a_w_m_s2), test_windows_m_s2: x.windows.map((w) => w.test_a_w_m_s2) }]),
      'the meter\'s intervals',
    );
  } catch (err) {
    showError(msg, err);
  }
}

/** The Bland–Altman plot as SVG: each window's difference over its mean, per axis, with the bias (solid) and limits (dashed). */
function blandAltman(axes, windows = '1-s') {
  const W = 760;
  const H = 300;
  const pad = { l: 64, r: 16, t: 12, b: 40 };
  const pts = axes.map(([axis, a]) => ({
    axis,
    a,
    xy: a.reference_windows_m_s2.map((r, i) => [(r + a.test_windows_m_s2[i]) / 2, a.test_windows_m_s2[i] - r]),
  }));
  const xs = pts.flatMap((p) => p.xy.map((q) => q[0]));
  const ys = pts.flatMap((p) => [...p.xy.map((q) => q[1]), ...p.a.limits_of_agreement_m_s2, 0]);
  if (!xs.length) return '<p>No windows to plot.</p>';
  const [x0, x1] = [Math.min(...xs), Math.max(...xs)];
  const [y0, y1] = [Math.min(...ys), Math.max(...ys)];
  const dx = (x1 - x0 || 1) * 0.05;
  const dy = (y1 - y0 || 1) * 0.08;
  const X = (v) => pad.l + ((v - (x0 - dx)) / (x1 - x0 + 2 * dx)) * (W - pad.l - pad.r);
  const Y = (v) => H - pad.b - ((v - (y0 - dy)) / (y1 - y0 + 2 * dy)) * (H - pad.t - pad.b);
  const ticks = (lo, hi, n) => Array.from({ length: n + 1 }, (_, i) => lo + ((hi - lo) * i) / n);
  const line = (y, color, dash) => `<line x1="${pad.l}" x2="${W - pad.r}" y1="${Y(y)}" y2="${Y(y)}" stroke="${color}" stroke-width="${dash ? 1 : 1.5}"${dash ? ' stroke-dasharray="6 4"' : ''}/>`;
  return `<svg viewBox="0 0 ${W} ${H}" role="img" aria-label="Bland–Altman plot: difference of test and reference over their mean, per axis" class="bland-altman">
    <rect x="${pad.l}" y="${pad.t}" width="${W - pad.l - pad.r}" height="${H - pad.t - pad.b}" fill="none" stroke="#ccc"/>
    ${ticks(x0 - dx, x1 + dx, 5).map((v) => `<text x="${X(v)}" y="${H - pad.b + 16}" text-anchor="middle" font-size="12">${num(v, 2)}</text>`).join('')}
    ${ticks(y0 - dy, y1 + dy, 4).map((v) => `<text x="${pad.l - 6}" y="${Y(v) + 4}" text-anchor="end" font-size="12">${num(v, 3)}</text>`).join('')}
    <text x="${(W + pad.l) / 2}" y="${H - 6}" text-anchor="middle" font-size="13">mean of test and reference, weighted r.m.s. over ${windows} windows (m/s²)</text>
    <text x="14" y="${(H - pad.b) / 2}" text-anchor="middle" font-size="13" transform="rotate(-90 14 ${(H - pad.b) / 2})">test − reference (m/s²)</text>
    ${line(0, '#999', false)}
    ${pts
      .map(
        (p) => `${line(p.a.bias_m_s2, AXIS_COLORS[p.axis], false)}${p.a.limits_of_agreement_m_s2.map((l) => line(l, AXIS_COLORS[p.axis], true)).join('')}
        ${p.xy.map(([x, y]) => `<circle cx="${X(x)}" cy="${Y(y)}" r="3" fill="${AXIS_COLORS[p.axis]}"><title>${esc(p.axis)}: mean ${num(x, 3)}, difference ${num(y, 3)} m/s²</title></circle>`).join('')}`,
      )
      .join('')}
    ${pts.map((p, i) => `<text x="${W - pad.r - 8}" y="${pad.t + 16 + 16 * i}" text-anchor="end" font-size="12" fill="${AXIS_COLORS[p.axis]}">${esc(p.axis)}: bias ${num(p.a.bias_m_s2, 3)}, limits ${num(p.a.limits_of_agreement_m_s2[0], 3)} … ${num(p.a.limits_of_agreement_m_s2[1], 3)}</text>`).join('')}
  </svg>`;
}
