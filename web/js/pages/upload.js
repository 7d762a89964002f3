// Upload captures into a session: several files dropped at once, one per placement;
// each is first parsed by POST /captures/preview (what parsed, which lines were
// rejected and why: nothing is created), and its stream is created and the capture
// stored only when committed.
import { api, all, upload, qs } from '../api.js';
import { page, esc, num, showError, showOk } from '../ui.js';

const FORMATS = ['auto', 'adafruit_sensortest', 'sparkfun_example', 'i2cdevlib_raw', 'tutorial_xa_ya_za', 'serial_plotter', 'csv', 'wav', 'uff58'];
// The unit values are printed in, when the capture does not say (`auto`: detected).
const UNITS = [['', 'auto'], ['m_s2', 'm/s²'], ['g', 'g'], ['counts', 'raw counts']];
// A declared rate this far from the one the file's timestamps give is asked about before Commit.
const RATE_TOLERANCE = 0.05;

// The closed set of placements (GET /placements): a source measures the exposure,
// a body placement what the body transmits. Filled when the page opens.
let PLACEMENTS = [];
// The registered sensors (GET /sensors): a new stream records the one chosen, and takes
// its calibration when its samples are stored.
let SENSORS = [];

/** The placement a file name mentions (its name or an older alias such as drill), or ''. */
const guessPlacement = (name) => {
  const lower = name.toLowerCase();
  const hit = PLACEMENTS.find((p) => [p.name, ...p.aliases].some((n) => lower.includes(n)));
  return hit?.name ?? '';
};

/** The closed set's name of what the user typed (an alias maps to its placement). */
const canonical = (text) => {
  const t = text.trim().toLowerCase();
  return PLACEMENTS.find((p) => p.name === t || p.aliases.includes(t))?.name ?? t;
};

export async function view(id) {
  const [session, streams, known, sensors] = await Promise.all([
    api('GET', `/sessions/${id}`), api('GET', `/sessions/${id}/streams`), api('GET', '/placements'), all('/sensors')]);
  PLACEMENTS = known.placements;
  SENSORS = sensors;
  const main = page(
    `Upload captures: session #${session.id} (${session.activity})`,
    `<p><a href="#/sessions/${id}">← Back to the session</a></p>
    <div id="drop" class="dropzone" tabindex="0" role="button" aria-describedby="drop-hint">
      <p><strong>Drop capture files here</strong>, one per sensor placement, or <label class="filepick">choose files<input id="files" type="file" multiple class="sr-only"></label>.</p>
      <p id="drop-hint" class="hint">Serial Monitor logs, sketch output or CSV; the format is detected. Each file is parsed first and stored only when you commit it.</p>
    </div>
    <div id="uploads"></div>
    <p id="upload-msg" hidden></p>`,
  );
  const list = main.querySelector('#uploads');
  const drop = main.querySelector('#drop');
  const input = main.querySelector('#files');
  const add = (files) => [...files].forEach((f) => list.append(row(id, f, streams)));
  input.addEventListener('change', () => {
    add(input.files);
    input.value = '';
  });
  drop.addEventListener('keydown', (e) => {
    if (e.key === 'Enter' || e.key === ' ') {
      e.preventDefault();
      input.click();
    }
  });
  drop.addEventListener('dragover', (e) => {
    e.preventDefault();
    drop.classList.add('over');
  });
  drop.addEventListener('dragleave', () => drop.classList.remove('over'));
  drop.addEventListener('drop', (e) => {
    e.preventDefault();
    drop.classList.remove('over');
    add(e.dataTransfer.files);
  });
}

function row(sessionId, file, streams) {
  const el = document.createElement('section');
  el.className = 'panel upload';
  const placement = guessPlacement(file.name);
  el.innerHTML = `<h3>${esc(file.name)} <span class="meta">${num(file.size / 1024, 1)} KiB</span></h3>
    <form class="inline">
      <label>Placement <input name="placement" required list="placements" value="${esc(placement)}" placeholder="elbow"></label>
      <label>Nominal rate (Hz) <input name="sample_rate_hz" type="number" min="1" max="100000" step="any" value="400" class="short"></label>
      <label>Format <select name="format">${FORMATS.map((f) => `<option>${f}</option>`).join('')}</select></label>
      <label>Units <select name="units">${UNITS.map(([v, l]) => `<option value="${v}">${l}</option>`).join('')}</select></label>
      <label>Sensor <select name="sensor_id"><option value="">none registered</option>${SENSORS.map((x) => `<option value="${x.id}">${esc(x.serial)} (${esc(x.model)}${x.calibration ? ', calibrated' : ', not calibrated'})</option>`).join('')}</select></label>
      <button type="submit">Preview</button>
      <button type="button" class="commit" disabled>Commit</button>
      <button type="button" class="secondary discard">Remove</button>
    </form>
    <datalist id="placements">${PLACEMENTS.map((p) => `<option value="${p.name}">${p.role === 'source' ? 'source: the exposure' : 'on the body: transmission'}</option>`).join('')}</datalist>
    <progress max="1" value="0" aria-label="Upload progress of ${esc(file.name)}"></progress>
    <div class="summary" aria-live="polite"></div>`;
  const form = el.querySelector('form');
  const bar = el.querySelector('progress');
  const out = el.querySelector('.summary');
  const commit = el.querySelector('.commit');
  let stream = null;
  let created = false;
  let previewed = null; // the last preview's summary, and the rate it was asked at
  let confirmed = false;

  const ensureStream = async (v) => {
    // An older name (drill) is stored as its placement's (handle): compare those.
    const name = canonical(v.placement);
    if (stream && stream.placement === name) return stream;
    const existing = streams.find((s) => s.placement === name);
    if (existing) {
      stream = existing;
      created = false;
    } else {
      stream = await api('POST', `/sessions/${sessionId}/streams`, {
        placement: v.placement,
        sample_rate_hz: Number(v.sample_rate_hz),
        sensor_id: v.sensor_id ? Number(v.sensor_id) : undefined,
      });
      streams.push(stream);
      created = true;
    }
    return stream;
  };

  const query = (v) => ({ format: v.format, units: v.units || undefined });
  form.addEventListener('submit', async (e) => {
    e.preventDefault();
    commit.disabled = true;
    commit.textContent = 'Commit';
    confirmed = false;
    const v = Object.fromEntries(new FormData(form));
    try {
      bar.value = 0;
      // Nothing is created: the preview needs no stream.
      const summary = await upload(`/captures/preview${qs({ ...query(v), sample_rate_hz: v.sample_rate_hz })}`, file, (p) => (bar.value = p));
      bar.value = 1;
      previewed = { summary, rate: Number(v.sample_rate_hz) };
      out.innerHTML = render(summary, v.placement, true);
      commit.disabled = summary.accepted === 0;
      if (commit.disabled) {
        out.insertAdjacentHTML('beforeend', '<p class="hint">Nothing to commit: the capture holds no accepted sample (see the rejected lines and warnings above).</p>');
      } else {
        commit.focus();
      }
    } catch (err) {
      showError(out, err, form);
    }
  });
  commit.addEventListener('click', async () => {
    const v = Object.fromEntries(new FormData(form));
    const declared = Number(v.sample_rate_hz);
    const measured = previewed?.summary.sample_rate_hz;
    // The file's timestamps give another rate than the one declared: ask first.
    if (!confirmed && measured && Math.abs(measured / declared - 1) > RATE_TOLERANCE) {
      confirmed = true;
      commit.textContent = 'Commit anyway';
      out.insertAdjacentHTML('beforeend', `<p class="warning rate-mismatch" role="alert">The file's timestamps give ${num(measured, 1)} Hz; the stream would declare ${num(declared, 1)} Hz. Set the nominal rate and preview again, or commit anyway.</p>`);
      return;
    }
    commit.disabled = true;
    try {
      const s = await ensureStream(v);
      bar.value = 0;
      const summary = await upload(`/streams/${s.id}/samples${qs(query(v))}`, file, (p) => (bar.value = p));
      bar.value = 1;
      out.innerHTML = render(summary, `${s.placement} · stream #${s.id}`, false);
      form.querySelectorAll('input,select,button').forEach((b) => (b.disabled = true));
      el.classList.add('done');
      const msg = document.getElementById('upload-msg');
      showOk(msg, `${file.name}: ${summary.accepted} samples stored in stream #${s.id} (${s.placement}).`);
      msg.insertAdjacentHTML('beforeend', ` <a href="#/sessions/${sessionId}">See the session</a>`);
    } catch (err) {
      commit.disabled = false;
      showError(out, err, form);
    }
  });
  el.querySelector('.discard').addEventListener('click', async () => {
    if (stream && created && !el.classList.contains('done')) {
      await api('DELETE', `/streams/${stream.id}`).catch(() => {});
      streams.splice(streams.indexOf(stream), 1);
    }
    el.remove();
  });
  return el;
}

function render(s, where, preview) {
  const rejected = s.rejected ?? [];
  return `<div class="${preview ? 'preview' : 'stored'}">
    <p><strong>${preview ? 'Preview (nothing stored yet)' : 'Stored'}</strong> for ${esc(where)}:
      ${s.accepted} samples accepted of ${s.lines} lines, format <code>${esc(s.format ?? '?')}</code> (${esc(s.format_source)}),
      ${num(s.sample_rate_hz, 1)} Hz, ${num(s.duration_s, 2)} s${s.jitter_s != null ? `, jitter ${num(s.jitter_s * 1e3, 3)} ms` : ''}.
      ${s.rejected_count} rejected, ${s.skipped_count} empty skipped${s.duplicate_samples ? `, ${s.duplicate_samples} duplicate samples` : ''}.</p>
    ${s.warnings?.length ? `<ul class="warnings">${s.warnings.map((w) => `<li>${esc(w.message ?? w.code ?? w)}</li>`).join('')}</ul>` : ''}
    ${rejected.length ? `<details ${preview ? 'open' : ''}><summary>Rejected lines (${s.rejected_count}${s.rejected_count > rejected.length ? `, first ${rejected.length} listed` : ''})</summary>
      <table class="rejected"><thead><tr><th>Line</th><th>Reason</th><th>Text</th></tr></thead><tbody>${
        rejected.map((r) => `<tr><td>${r.line}</td><td><code>${esc(r.reason)}</code></td><td><code>${esc(r.text ?? '')}</code></td></tr>`).join('')
      }</tbody></table></details>` : ''}
  </div>`;
}
