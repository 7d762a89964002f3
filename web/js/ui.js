// Small DOM helpers shared by the pages.

export const esc = (s) =>
  String(s ?? '').replace(/[&<>"']/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', "'": '&#39;' })[c]);

/** A number with `d` decimals, or an en dash when absent. */
export const num = (v, d = 2) => (typeof v === 'number' && Number.isFinite(v) ? v.toFixed(d) : '–');

/** Hours as "3 h 12 min" (or "more than 24 h"). */
export function hours(h) {
  if (h === null) return 'never reached';
  if (typeof h !== 'number' || !Number.isFinite(h)) return '–';
  if (h > 24) return 'more than 24 h';
  const whole = Math.floor(h);
  const min = Math.round((h - whole) * 60);
  return whole ? `${whole} h ${min} min` : `${min} min`;
}

export const date = (s) => (s ? String(s).replace('T', ' ').replace(/\.\d+/, '').replace(/\+00:00$|Z$/, ' UTC') : '–');

/** Sets the page heading and body; returns the main element. */
export function page(title, html) {
  const main = document.getElementById('main');
  document.title = `${title} · Vibrolab`;
  main.innerHTML = `<h2 id="page-title" tabindex="-1">${esc(title)}</h2>${html}`;
  return main;
}

/** Shows an error (an ApiError or any Error) in `target` as an alert; marks the field at fault. */
export function showError(target, err, form) {
  if (!target) return;
  target.hidden = false;
  target.className = 'error';
  target.setAttribute('role', 'alert');
  target.textContent = err.message || String(err);
  if (form) {
    form.querySelectorAll('[aria-invalid]').forEach((e) => e.removeAttribute('aria-invalid'));
    if (err.field) {
      const leaf = String(err.field).split('.').pop();
      const input = form.querySelector(`[name="${err.field}"]`) || form.querySelector(`[name="${leaf}"]`);
      if (input) {
        input.setAttribute('aria-invalid', 'true');
        input.focus();
      }
    }
  }
}

export function showOk(target, text) {
  if (!target) return;
  target.hidden = false;
  target.className = 'ok-msg';
  target.setAttribute('role', 'status');
  target.textContent = text;
}

/** The values of a form as an object; number inputs as numbers, empty ones left out. */
export function formValues(form) {
  const out = {};
  for (const el of form.elements) {
    if (!el.name || el.disabled) continue;
    if (el.type === 'checkbox') {
      out[el.name] = el.checked;
      continue;
    }
    const v = el.value.trim();
    if (v === '') continue;
    out[el.name] = el.type === 'number' ? Number(v) : v;
  }
  return out;
}

/** `<option>`s from items. */
export const options = (items, value, label, selected) =>
  items.map((i) => `<option value="${esc(value(i))}"${String(value(i)) === String(selected ?? '') ? ' selected' : ''}>${esc(label(i))}</option>`).join('');

/** Runs `fn` on submit, with the button disabled and errors shown in `out`. */
export function onSubmit(form, out, fn) {
  form.addEventListener('submit', async (e) => {
    e.preventDefault();
    if (out) out.hidden = true;
    const button = form.querySelector('button[type=submit]');
    if (button) button.disabled = true;
    try {
      await fn(formValues(form));
    } catch (err) {
      showError(out, err, form);
    } finally {
      if (button) button.disabled = false;
    }
  });
}

/** Directive 2002/44/EC daily exposure action and limit values, m/s² A(8). */
export const VALUES = { 'hand-arm': [2.5, 5.0], 'whole-body': [0.5, 1.15] };

export const STATUS = {
  below_action_value: ['ok', 'Below the action value'],
  above_action_value: ['warn', 'Above the action value'],
  above_limit_value: ['bad', 'Above the limit value'],
};

/** The traffic light of an exposure status. */
export function light(status, text) {
  const [cls, label] = STATUS[status] ?? ['', String(status)];
  return `<div class="light ${cls}" role="status"><span class="lamp" aria-hidden="true"></span><span><strong>${esc(label)}</strong>${text ? ` · ${text}` : ''}</span></div>`;
}

/** The query parameters of the hash route (`#/sessions?study_id=1`). */
export const hashParams = () => new URLSearchParams(location.hash.split('?')[1] ?? '');
