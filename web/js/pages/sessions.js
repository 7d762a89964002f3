// Sessions: a filterable list, and the form that creates one.
import { api, all, qs } from '../api.js';
import { page, esc, date, num, onSubmit, options, hashParams, STATUS } from '../ui.js';

const FILTERS = ['study_id', 'subject_id', 'activity', 'started_from', 'started_to'];

export async function list() {
  const p = hashParams();
  const filter = Object.fromEntries(FILTERS.map((k) => [k, p.get(k) ?? '']));
  const offset = Number(p.get('offset') ?? 0);
  const [studies, subjects] = await Promise.all([all('/studies'), all('/subjects')]);
  const query = { ...filter };
  for (const k of ['started_from', 'started_to']) if (query[k]) query[k] = new Date(query[k]).toISOString();
  const res = await api('GET', `/sessions${qs({ ...query, limit: 50, offset })}`);
  const code = Object.fromEntries(subjects.map((s) => [s.id, s.code]));
  const main = page(
    'Sessions',
    `<form id="filter" class="panel inline" role="search" aria-label="Filter sessions">
      <label>Study <select name="study_id"><option value="">all</option>${options(studies, (s) => s.id, (s) => s.name, filter.study_id)}</select></label>
      <label>Subject <select name="subject_id"><option value="">all</option>${options(subjects, (s) => s.id, (s) => s.code, filter.subject_id)}</select></label>
      <label>Activity <input name="activity" value="${esc(filter.activity)}" placeholder="drill"></label>
      <label>Started from <input name="started_from" type="datetime-local" value="${esc(filter.started_from)}"></label>
      <label>to <input name="started_to" type="datetime-local" value="${esc(filter.started_to)}"></label>
      <button type="submit">Filter</button>
      <a class="button" href="#/sessions/new">New session</a>
    </form>
    <p class="hint">${res.total} session${res.total === 1 ? '' : 's'}${res.total > res.items.length ? `, showing ${offset + 1}–${offset + res.items.length}` : ''}.</p>
    <table><thead><tr><th>Id</th><th>Subject</th><th>Activity</th><th>Condition</th><th>Posture</th><th>Location</th><th>Started</th><th>A(8)</th><th>Status</th></tr></thead><tbody>${
      res.items.map((s) => `<tr><td><a href="#/sessions/${s.id}">#${s.id}</a></td><td>${esc(code[s.subject_id] ?? s.subject_id)}</td>
        <td><a href="#/sessions/${s.id}">${esc(s.activity)}</a></td><td>${esc(s.condition)}</td><td>${esc(s.posture)}</td><td>${esc(s.location)}</td><td>${date(s.started_at)}</td>
        <td class="a8" data-session="${s.id}"><span class="pending">…</span></td><td class="status" data-session="${s.id}"></td></tr>`).join('') ||
      '<tr><td colspan="9">No sessions match.</td></tr>'
    }</tbody></table>
    <div class="pager">${offset > 0 ? `<a href="${link(filter, Math.max(0, offset - 50))}">← Previous</a>` : ''}
      ${offset + res.items.length < res.total ? `<a href="${link(filter, offset + 50)}">Next →</a>` : ''}</div>`,
  );
  exposureColumns(main, res.items, (await api('GET', '/placements')).placements);
  main.querySelector('#filter').addEventListener('submit', (e) => {
    e.preventDefault();
    const f = new FormData(e.target);
    location.hash = link(Object.fromEntries(FILTERS.map((k) => [k, f.get(k)])), 0);
  });
}

/** Fills each row's A(8) and status: the highest daily exposure (8 h, the kind its
 * placement and the session's posture give) among the session's streams where
 * exposure is measured (not on the body), a few sessions at a time. The server
 * stores each exposure it computes, so the list is quick the second time. */
async function exposureColumns(main, sessions, placements) {
  const source = new Set(placements.filter((p) => p.role === 'source').map((p) => p.name));
  const fill = async (s) => {
    const [a8, status] = ['a8', 'status'].map((c) => main.querySelector(`td.${c}[data-session="${s.id}"]`));
    if (!a8) return;
    try {
      const streams = (await api('GET', `/sessions/${s.id}/streams`)).filter((st) => st.sample_count > 0 && st.kind !== 'logged_values');
      // Where exposure is measured: a body placement's document is no exposure.
      const sources = streams.filter((st) => source.has(st.placement));
      const docs = (await Promise.all(sources.map((st) => api('GET', `/streams/${st.id}/exposure`).catch(() => null)))).filter(Boolean);
      // The highest against its own action value (hand-arm and whole-body limits differ):
      // exposure points, 100 at the action value for both.
      const top = docs.reduce((best, d) => (!best || d.daily.points > best.daily.points ? d : best), null);
      if (!top) {
        a8.innerHTML = '<span class="hint">–</span>';
        a8.title = streams.length ? 'only body placements: no exposure' : 'no samples yet';
        return;
      }
      const [cls, label] = STATUS[top.daily.status] ?? ['', top.daily.status];
      a8.textContent = `${num(top.daily.a8_m_s2)} m/s² (${top.kind})`;
      a8.title = `${top.kind}, 8 h`;
      status.innerHTML = `<span class="badge ${cls}">${esc(label)}</span>`;
    } catch {
      a8.innerHTML = '<span class="hint">?</span>';
    }
  };
  const queue = [...sessions];
  const worker = async () => {
    while (queue.length && main.isConnected) await fill(queue.shift());
  };
  await Promise.all([worker(), worker(), worker()]);
}

function link(filter, offset) {
  const q = new URLSearchParams();
  for (const [k, v] of Object.entries(filter)) if (v) q.set(k, v);
  if (offset) q.set('offset', offset);
  const s = q.toString();
  return `#/sessions${s ? `?${s}` : ''}`;
}

export async function create() {
  const subjects = await all('/subjects');
  const studies = Object.fromEntries((await all('/studies')).map((s) => [s.id, s.name]));
  const now = new Date(Date.now() - new Date().getTimezoneOffset() * 60000).toISOString().slice(0, 16);
  const main = page(
    'New session',
    subjects.length === 0
      ? '<p>Create a <a href="#/subjects/new">subject</a> first: every session belongs to one.</p>'
      : `<form id="session-form" class="panel">
      <div class="grid">
        <label>Subject <select name="subject_id" required>${options(subjects, (s) => s.id, (s) => `${s.code} (${studies[s.study_id] ?? s.study_id})`, hashParams().get('subject_id'))}</select></label>
        <label>Activity <input name="activity" required list="activities" placeholder="drill"></label>
        <label>Condition <input name="condition" list="conditions" placeholder="empty"></label>
        <label>Posture <select name="posture"><option value="">not recorded</option><option value="standing">standing</option><option value="seated">seated</option><option value="recumbent">recumbent (no whole-body health guidance)</option></select></label>
        <label>Location <input name="location" placeholder="lab"></label>
        <label>Started at <input name="started_at" type="datetime-local" value="${now}"></label>
      </div>
      <label>Equipment and notes <textarea name="notes" rows="2" placeholder="drill model, bit, sensor mounting"></textarea></label>
      <datalist id="activities"><option value="drill"><option value="scooter"><option value="grinder"></datalist>
      <datalist id="conditions"><option value="empty"><option value="wood"><option value="concrete"><option value="with_damping"><option value="wood_elbow_90"><option value="concrete_elbow_180"></datalist>
      <button type="submit">Create session</button>
      <p id="session-error" hidden></p>
    </form>`,
  );
  const form = main.querySelector('#session-form');
  if (!form) return;
  onSubmit(form, main.querySelector('#session-error'), async (v) => {
    const body = { subject_id: Number(v.subject_id), activity: v.activity };
    for (const k of ['condition', 'posture', 'location', 'notes']) if (v[k]) body[k] = v[k];
    if (v.started_at) body.started_at = new Date(v.started_at).toISOString();
    const s = await api('POST', '/sessions', body);
    location.hash = `#/sessions/${s.id}/upload`;
  });
}
