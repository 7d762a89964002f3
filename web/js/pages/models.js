// Models: pick a template, fill it from a subject's anthropometry, solve (natural
// frequencies, mode shapes), FRF over a measured spectrum, and fit to a measured
// transmissibility.
import { api, all } from '../api.js';
import { page, esc, num, showError, options } from '../ui.js';
import { chart } from '../chart.js';

/** The entries of a list parameter's text (`1000, 2000`). */
const listOf = (text) => text.split(/[,\s]+/).filter(Boolean);

// Template parameter ← subject anthropometry field, where the names differ.
const FROM_SUBJECT = { upper_arm_mass_kg: 'arm_mass_kg', upper_arm_length_m: 'arm_length_m' };

export async function view() {
  const [templates, subjects, sessions] = await Promise.all([api('GET', '/models/templates'), all('/subjects'), all('/sessions', 500)]);
  const list = Array.isArray(templates) ? templates : templates.templates ?? templates.items ?? [];
  const main = page(
    'Models',
    `<form id="model-form" class="panel">
      <div class="inline">
        <label>Template <select name="template">${options(list, (t) => t.template, (t) => t.template)}</select></label>
        <label>Fill from subject <select id="subject"><option value="">—</option>${options(subjects, (s) => s.id, (s) => s.code)}</select></label>
        <button type="button" id="fill" class="secondary">Fill parameters</button>
      </div>
      <p id="template-info" class="hint"></p>
      <div id="params" class="grid"></div>
      <div class="actions"><button type="submit">Solve</button></div>
      <p id="model-error" hidden></p>
    </form>
    <section id="solution" class="panel" hidden aria-live="polite"></section>
    <section class="panel" aria-labelledby="measured-title"><h3 id="measured-title">Against a measurement</h3>
      <form id="measured" class="inline">
        <label>Session <select name="session"><option value="">—</option>${options(sessions, (s) => s.id, (s) => `#${s.id} ${s.activity} ${s.condition}`)}</select></label>
        <label>Input stream <select name="input"></select></label>
        <label>Output stream <select name="output"></select></label>
        <label>Axis <select name="axis"><option>z</option><option>x</option><option>y</option></select></label>
        <button type="submit">FRF over the measured spectrum</button>
        <button type="button" id="fit" class="secondary">Fit to the measured transmissibility</button>
      </form>
      <div id="fit-params" class="checks"></div>
      <div class="chart compare"></div>
      <div id="compare-out" aria-live="polite"></div>
    </section>`,
  );
  const form = main.querySelector('#model-form');
  const params = main.querySelector('#params');
  const err = main.querySelector('#model-error');
  const current = () => list.find((t) => t.template === form.elements.template.value);
  // A base spring (sdof, chain) or a moving ground (knee): a transmissibility to compare and fit.
  const hasBase = () => (current()?.transmissibility_outputs ?? []).length > 0;
  const renderParams = () => {
    const t = current();
    main.querySelector('#template-info').textContent = t ? `${t.description} (${t.source}). DOFs: ${t.dofs}.` : '';
    params.innerHTML = (t?.parameters ?? [])
      .map((p) => {
        const label = `${esc(p.name)} <span class="unit">(${esc(p.unit)})</span>`;
        if (p.choices) return `<label title="${esc(p.description)}">${label} <select name="${esc(p.name)}">${options(p.choices, (c) => c, (c) => c, p.default)}</select></label>`;
        if (Array.isArray(p.default)) return `<label title="${esc(p.description)}">${label} <input name="${esc(p.name)}" data-list="1" value="${p.default.join(', ')}"></label>`;
        return `<label title="${esc(p.description)}">${label} <input name="${esc(p.name)}" type="number" step="any" value="${p.default}"></label>`;
      })
      .join('');
    renderFitParams();
  };
  // Every parameter the schema marks fittable; a list (the chain's) offers each
  // entry of its current value, `stiffnesses_n_m[0]` …
  const renderFitParams = () => {
    const names = (current()?.parameters ?? []).filter((p) => p.fittable).flatMap((p) => {
      if (!Array.isArray(p.default)) return [p.name];
      const el = params.querySelector(`[name="${p.name}"]`);
      const n = listOf(el?.value ?? '').length;
      return Array.from({ length: n }, (_, i) => `${p.name}[${i}]`);
    });
    main.querySelector('#fit-params').innerHTML = names
      .map((n) => `<label class="check"><input type="checkbox" name="fit" value="${esc(n)}"${/spring|stiffness/.test(n) ? ' checked' : ''}> fit ${esc(n)}</label>`)
      .join('');
  };
  params.addEventListener('change', (e) => {
    if (e.target.dataset.list) renderFitParams();
  });
  /** The form's value of a fittable parameter (`name`, or `name[i]` of a list). */
  const parameterValue = (name) => {
    const [, base, index] = name.match(/^([a-z0-9_]+)(?:\[(\d+)\])?$/) ?? [];
    const el = params.querySelector(`[name="${base}"]`);
    if (!el) return NaN;
    return index === undefined ? Number(el.value) : Number(listOf(el.value)[Number(index)]);
  };
  /** The transmissibility output a body sensor observes: the schema's (the knee's
   * knee point, a base-coupled template's last DOF), or a chain's last mass. */
  const outputDof = () => {
    const t = current();
    const masses = params.querySelector('[name=masses_kg]');
    return masses ? Math.max(0, listOf(masses.value).length - 1) : t.output_dof;
  };
  const model = () => {
    const parameters = {};
    for (const el of params.querySelectorAll('[name]')) {
      if (el.dataset.list) parameters[el.name] = listOf(el.value).map(Number);
      else if (el.type === 'number') parameters[el.name] = Number(el.value);
      else parameters[el.name] = el.value;
    }
    return { template: form.elements.template.value, parameters };
  };
  form.elements.template.addEventListener('change', renderParams);
  renderParams();
  main.querySelector('#fill').addEventListener('click', async () => {
    const id = main.querySelector('#subject').value;
    if (!id) return;
    try {
      const s = await api('GET', `/subjects/${id}`);
      const a = s.anthropometry ?? {};
      const filled = [];
      for (const el of params.querySelectorAll('input[type=number]')) {
        const v = a[FROM_SUBJECT[el.name] ?? el.name];
        if (typeof v === 'number') {
          el.value = v;
          filled.push(el.name);
        }
      }
      err.hidden = false;
      err.className = 'hint';
      err.textContent = filled.length ? `Filled from subject ${s.code}: ${filled.join(', ')}.` : `Subject ${s.code} has no anthropometry this template uses.`;
    } catch (e) {
      showError(err, e);
    }
  });
  form.addEventListener('submit', async (e) => {
    e.preventDefault();
    err.hidden = true;
    try {
      const m = model();
      const sol = await api('POST', '/models/solve', m);
      const frf = await api('POST', '/models/frf', { model: m, frequencies: { start_hz: 0.5, stop_hz: 500, points: 400, spacing: 'logarithmic' } });
      const out = main.querySelector('#solution');
      out.hidden = false;
      out.innerHTML = `<h3>Natural frequencies and mode shapes</h3>
        <table><thead><tr><th>Mode</th><th>f (Hz)</th><th>ω (rad/s)</th><th>ζ</th><th>Shape (mass-normalised)</th></tr></thead><tbody>${
          sol.modes.map((md, i) => `<tr><td>${i + 1}</td><td>${num(md.frequency_hz, 3)}</td><td>${num(md.omega_rad_s, 2)}</td><td>${num(md.damping_ratio, 3)}</td><td>${md.shape.map((v) => num(v, 4)).join(', ')}</td></tr>`).join('')
        }</tbody></table>
        ${sol.warnings?.length ? `<ul class="warnings">${sol.warnings.map((w) => `<li>${esc(w.message ?? w)}</li>`).join('')}</ul>` : ''}
        <h4>Mode shapes</h4>
        <div class="toolbar" role="group" aria-label="Mode to animate">${sol.modes.map((md, i) => `<button type="button" class="small secondary" data-mode="${i}" aria-pressed="${i === 0}">Mode ${i + 1}: ${num(md.frequency_hz, 2)} Hz</button>`).join('')}</div>
        <canvas class="mode-shape" width="420" height="300" role="img"></canvas>
        <p class="hint mode-info"></p>
        <h4>FRF (${esc(frf.kind)})</h4><div class="chart frf"></div>`;
      animateModes(out, current(), m.parameters, sol.modes);
      await chart(out.querySelector('.frf'), {
        xLabel: 'frequency (Hz)',
        yLabel: '|H|',
        logX: true,
        logY: true,
        series: frf.outputs.map((c, i) => ({ label: `DOF ${i}` })),
        data: [frf.frequency_hz, ...frf.outputs.map((c) => c.magnitude.map((v) => Math.max(v, 1e-12)))],
      });
    } catch (x) {
      showError(err, x, form);
    }
  });

  const mform = main.querySelector('#measured');
  const cout = main.querySelector('#compare-out');
  mform.elements.session.addEventListener('change', async () => {
    const id = mform.elements.session.value;
    const streams = id ? await api('GET', `/sessions/${id}/streams`) : [];
    const o = (sel) => `<option value="">—</option>${options(streams, (s) => s.id, (s) => `${s.placement} (#${s.id})`, sel)}`;
    mform.elements.input.innerHTML = o(streams[0]?.id);
    mform.elements.output.innerHTML = o(streams[1]?.id ?? streams[0]?.id);
  });
  mform.addEventListener('submit', async (e) => {
    e.preventDefault();
    const f = new FormData(mform);
    try {
      if (!f.get('output')) throw new Error('Choose a session and an output stream.');
      const body = { model: model(), stream_id: Number(f.get('output')), axis: f.get('axis') };
      // The model transmissibility overlay needs a template with a base (sdof, chain).
      if (hasBase() && f.get('input') && f.get('input') !== f.get('output')) body.input_stream_id = Number(f.get('input'));
      const r = await api('POST', '/models/compare', body);
      const psd = r.psd;
      const start = psd.frequency_hz[0] > 0 ? 0 : 1;
      const fr = psd.frequency_hz.slice(start);
      const frf = await api('POST', '/models/frf', { model: body.model, frequencies: { frequencies_hz: fr } });
      const dof = frf.outputs.length - 1;
      await chart(main.querySelector('.chart.compare'), {
        xLabel: 'frequency (Hz)',
        yLabel: 'PSD (m/s²)²/Hz',
        // Log frequency: modes at 2–4 Hz are not squeezed against the left edge.
        logX: true,
        logY: true,
        series: [{ label: 'measured PSD' }, { label: `model |H| (DOF ${dof})`, scale: 'y2', color: '#d1242f' }],
        data: [fr, psd.psd_m2_s4_hz.slice(start).map((v) => Math.max(v, 1e-12)), frf.outputs[dof].magnitude.map((v) => Math.max(v, 1e-12))],
        y2: { distr: 3 },
      });
      cout.innerHTML = `<table><thead><tr><th>Mode</th><th>model f (Hz)</th><th>nearest measured peak (Hz)</th><th>difference</th></tr></thead><tbody>${
        r.modes.map((m, i) => `<tr><td>${i + 1}</td><td>${num(m.frequency_hz, 2)}</td><td>${num(m.nearest_peak_hz, 2)}</td><td>${m.relative_difference == null ? '–' : `${num(m.relative_difference * 100, 1)} %`}</td></tr>`).join('')
      }</tbody></table>${r.transmissibility ? '<p class="hint">Model transmissibility over the measured H1 is included in the answer (needs a template with a base).</p>' : ''}
      <div class="toolbar"><button type="button" id="save-to-report" class="secondary">Save to the session's report</button><span id="save-msg" class="hint" aria-live="polite">Not in the report until saved.</span></div>`;
      const save = cout.querySelector('#save-to-report');
      save.addEventListener('click', async () => {
        save.disabled = true;
        try {
          await api('POST', '/models/compare', { ...body, save_to_report: true });
          cout.querySelector('#save-msg').innerHTML = `Saved: the session's report shows this comparison under “Model and measurement” (<a href="/api/v1/sessions/${encodeURIComponent(f.get('session'))}/report?format=pdf">PDF</a>).`;
        } catch (err) {
          showError(cout.querySelector('#save-msg'), err);
          save.disabled = false;
        }
      });
    } catch (x) {
      showError(cout, x);
    }
  });
  main.querySelector('#fit').addEventListener('click', async () => {
    const f = new FormData(mform);
    try {
      if (!f.get('input') || !f.get('output') || f.get('input') === f.get('output')) throw new Error('Choose two different streams of one session to fit to their transmissibility.');
      const names = [...main.querySelectorAll('[name=fit]:checked')].map((c) => c.value);
      if (!names.length) throw new Error('Tick at least one parameter to fit.');
      // The fit works on each parameter's logarithm: it cannot start from 0.
      const atZero = names.filter((n) => !(parameterValue(n) > 0));
      if (atZero.length) throw new Error(`${atZero.join(', ')} start${atZero.length === 1 ? 's' : ''} at 0: set a start value above 0 to fit ${atZero.length === 1 ? 'it' : 'them'} (the fit works on the logarithm of each parameter).`);
      if (!hasBase()) throw new Error(`The ${current().template} template has no base coupling nor moving ground, so it gives no transmissibility to fit (its inputs are forces: ${current().excitations.join(', ') || 'a force on a DOF'}); choose sdof, chain or knee_double_pendulum.`);
      const t = await api('GET', `/sessions/${f.get('session')}/transmissibility?input=${f.get('input')}&output=${f.get('output')}&axis=${f.get('axis')}`);
      const keep = t.frequency_hz.map((fr, i) => fr > 0 && t.magnitude[i] > 0);
      const pick = (a) => a.filter((_, i) => keep[i]);
      const m = model();
      const r = await api('POST', '/models/fit', {
        model: m,
        fit: names.map((name) => ({ name })),
        measurement: { frequency_hz: pick(t.frequency_hz), magnitude: pick(t.magnitude), coherence: pick(t.coherence) },
        input: 'template_base',
        // The template's schema says which DOF a body sensor observes.
        output_dof: outputDof(),
      });
      cout.innerHTML = `<h4>Fit</h4><table class="kv"><tbody>${(r.parameters ?? [])
        .map((p) => `<tr><th scope="row">${esc(p.name)}</th><td>${num(p.value, 4)} <span class="hint">(from ${num(p.initial, 4)}${p.relative_standard_error != null ? `, ± ${num(100 * p.relative_standard_error, 1)} %` : ''})</span></td></tr>`)
        .join('')}
        ${r.r_squared != null ? `<tr><th scope="row">R² (log magnitude)</th><td>${num(r.r_squared, 4)}</td></tr>` : ''}
        ${r.termination ? `<tr><th scope="row">stopped because</th><td>${esc(r.termination.replaceAll('_', ' '))}</td></tr>` : ''}</tbody></table>
        <h4>Measured and fitted transmissibility</h4><div class="chart fitted"></div>`;
      // The measured |T| (H1) beside the fitted model's, over the same frequencies.
      const fitted = await api('POST', '/models/compare', {
        model: r.model,
        stream_id: Number(f.get('output')),
        input_stream_id: Number(f.get('input')),
        axis: f.get('axis'),
        output_dof: outputDof(),
      });
      const overlay = fitted.transmissibility;
      await chart(cout.querySelector('.chart.fitted'), {
        xLabel: 'frequency (Hz)',
        yLabel: '|T|',
        logX: true,
        logY: true,
        series: [{ label: 'measured |H1|' }, { label: 'fitted model', color: '#d1242f', width: 2 }, { label: 'coherence γ²', scale: 'y2', color: '#8c959f', dash: [4, 4] }],
        data: [overlay.frequency_hz, overlay.measured_magnitude.map((v) => Math.max(v, 1e-9)), overlay.model_magnitude.map((v) => Math.max(v, 1e-9)), overlay.coherence],
      });
    } catch (x) {
      showError(cout, x);
    }
  });
}

/** Animates mode `i` of `modes` on the solution's canvas: the chain's masses moving
 * along its axis, or the two segments of a pendulum template turning about their
 * joints, each DOF by its mass-normalised shape entry scaled so the largest swings
 * visibly. One cycle takes 1.5 s whatever the frequency (the label says the real one). */
function animateModes(out, template, parameters, modes) {
  const canvas = out.querySelector('canvas.mode-shape');
  const info = out.querySelector('.mode-info');
  const ctx = canvas.getContext('2d');
  let mode = 0;
  let frames = 0;
  const buttons = [...out.querySelectorAll('[data-mode]')];
  const pick = (i) => {
    mode = i;
    buttons.forEach((b, j) => b.setAttribute('aria-pressed', String(j === i)));
    const md = modes[i];
    const shape = md.shape.map((v) => num(v, 3)).join(', ');
    canvas.setAttribute('aria-label', `Mode ${i + 1} of the ${template.template} model at ${num(md.frequency_hz, 2)} Hz, shape ${shape}`);
    info.textContent = `Mode ${i + 1}: ${num(md.frequency_hz, 3)} Hz; shape (${template.coordinates.join(', ')}) = ${shape}. Slowed to one cycle per 1.5 s.`;
  };
  buttons.forEach((b, i) => b.addEventListener('click', () => pick(i)));
  pick(0);
  const t0 = performance.now();
  const draw = (now) => {
    if (!canvas.isConnected) return; // the page moved on
    const shape = modes[mode].shape;
    const peak = Math.max(...shape.map(Math.abs), 1e-12);
    const phase = Math.sin((2 * Math.PI * (now - t0)) / 1500);
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    ctx.lineWidth = 2;
    ctx.strokeStyle = '#444';
    ctx.fillStyle = '#1f6feb';
    if (template.drawing.kind === 'pendulum') drawPendulum(ctx, canvas, template.drawing, parameters, shape.map((v) => (0.45 * v * phase) / peak));
    else drawChain(ctx, canvas, shape.map((v) => (v * phase) / peak));
    frames += 1;
    canvas.dataset.frames = String(frames);
    requestAnimationFrame(draw);
  };
  requestAnimationFrame(draw);
}

/** Two segments from a pivot: each at its rest angle plus its DOF's rotation (rad). */
function drawPendulum(ctx, canvas, drawing, parameters, angles) {
  const lengths = drawing.lengths.map((name) => Number(parameters[name]) || 0.3);
  const inverted = parameters.orientation === 'inverted';
  const scale = (0.75 * Math.min(canvas.width, canvas.height)) / (lengths[0] + lengths[1]);
  let [x, y] = [canvas.width / 2, inverted ? canvas.height * 0.85 : canvas.height * 0.12];
  ctx.beginPath();
  ctx.moveTo(x - 30, y);
  ctx.lineTo(x + 30, y);
  ctx.stroke();
  for (let s = 0; s < 2; s += 1) {
    const rest = ((inverted ? -1 : 1) * drawing.rest_angles_deg[s] * Math.PI) / 180;
    // Each coordinate's sense: the elbow's two angles turn opposite ways.
    const a = rest + drawing.senses[s] * angles[drawing.dofs[s]];
    const [nx, ny] = [x + scale * lengths[s] * Math.cos(a), y - scale * lengths[s] * Math.sin(a)];
    ctx.strokeStyle = s === 0 ? '#1f6feb' : '#d1242f';
    ctx.lineWidth = 8;
    ctx.beginPath();
    ctx.moveTo(x, y);
    ctx.lineTo(nx, ny);
    ctx.stroke();
    ctx.beginPath();
    ctx.fillStyle = '#444';
    ctx.arc(x, y, 6, 0, 2 * Math.PI);
    ctx.fill();
    [x, y] = [nx, ny];
  }
}

/** Masses in a column above the base, each displaced by its share of the spacing. */
function drawChain(ctx, canvas, displacements) {
  const n = displacements.length;
  const gap = (canvas.height - 40) / (n + 1);
  const x = canvas.width / 2;
  const base = canvas.height - 20;
  ctx.fillStyle = '#444';
  ctx.fillRect(x - 60, base, 120, 6);
  let below = base;
  displacements.forEach((d, i) => {
    const y = base - gap * (i + 1) - 0.35 * gap * d;
    // The spring from the one below, as a zigzag.
    ctx.strokeStyle = '#444';
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    ctx.moveTo(x, below);
    const turns = 8;
    for (let k = 1; k <= turns; k += 1) ctx.lineTo(x + (k % 2 ? 10 : -10), below + ((y + 14 - below) * k) / (turns + 1));
    ctx.lineTo(x, y + 14);
    ctx.stroke();
    ctx.fillStyle = '#1f6feb';
    ctx.fillRect(x - 28, y - 14, 56, 28);
    below = y - 14;
  });
}
