// The one way the UI talks to /api/v1: JSON in and out, the session cookie, the CSRF
// header on every request, and RFC 9457 problem+json turned into an ApiError whose
// message names the field at fault.

export const CSRF = { 'x-requested-with': 'vibrolab' };

export class ApiError extends Error {
  constructor(status, problem) {
    const p = problem ?? {};
    const detail = p.detail || p.title || `HTTP ${status}`;
    super(p.field ? `${detail} (field: ${p.field})` : detail);
    this.status = status;
    this.code = p.code;
    this.field = p.field;
    this.problem = p;
  }
}

async function parse(r) {
  const text = await r.text();
  let data = null;
  if (text) {
    try {
      data = JSON.parse(text);
    } catch {
      data = { detail: text.slice(0, 200) };
    }
  }
  if (!r.ok) throw new ApiError(r.status, data);
  return data;
}

/** `api('POST', '/studies', {name})` → the parsed JSON answer, or throws ApiError. */
export async function api(method, path, body) {
  const headers = { ...CSRF, accept: 'application/json' };
  if (body !== undefined) headers['content-type'] = 'application/json';
  let r;
  try {
    r = await fetch(`/api/v1${path}`, {
      method,
      headers,
      credentials: 'same-origin',
      body: body === undefined ? undefined : JSON.stringify(body),
    });
  } catch (e) {
    throw new ApiError(0, { detail: `The server cannot be reached (${e.message}).` });
  }
  return parse(r);
}

/** A query string from an object, leaving out empty values. */
export function qs(params) {
  const q = new URLSearchParams();
  for (const [k, v] of Object.entries(params)) {
    if (v !== undefined && v !== null && v !== '') q.set(k, v);
  }
  const s = q.toString();
  return s ? `?${s}` : '';
}

/**
 * Uploads `file` as multipart field "file" with progress (XMLHttpRequest, since fetch
 * reports no upload progress). `onProgress(fraction)`; resolves to the JSON answer.
 */
export function upload(path, file, onProgress) {
  return new Promise((resolve, reject) => {
    const xhr = new XMLHttpRequest();
    xhr.open('POST', `/api/v1${path}`);
    xhr.setRequestHeader('x-requested-with', 'vibrolab');
    xhr.setRequestHeader('accept', 'application/json');
    xhr.upload.onprogress = (e) => {
      if (e.lengthComputable && onProgress) onProgress(e.loaded / e.total);
    };
    xhr.onerror = () => reject(new ApiError(0, { detail: 'The upload was interrupted: nothing was stored.' }));
    xhr.onload = () => {
      let data = null;
      try {
        data = xhr.responseText ? JSON.parse(xhr.responseText) : null;
      } catch {
        data = { detail: xhr.responseText.slice(0, 200) };
      }
      if (xhr.status >= 200 && xhr.status < 300) resolve(data);
      else reject(new ApiError(xhr.status, data));
    };
    const form = new FormData();
    form.append('file', file, file.name);
    xhr.send(form);
  });
}

/** All items of a paged list (`{items,total}`), up to `max`. */
export async function all(path, max = 2000) {
  const items = [];
  const sep = path.includes('?') ? '&' : '?';
  for (let offset = 0; offset < max; offset += 500) {
    const page = await api('GET', `${path}${sep}limit=500&offset=${offset}`);
    items.push(...page.items);
    if (items.length >= page.total || page.items.length === 0) break;
  }
  return items;
}
