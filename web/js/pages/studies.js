// Studies and their members.
import { api, all } from '../api.js';
import { page, esc, date, onSubmit, showError, options } from '../ui.js';
import { currentUser } from '../app.js';

export async function list() {
  const studies = await all('/studies');
  const main = page(
    'Studies',
    `<form id="new-study" class="panel inline" aria-label="New study">
      <label>Name <input name="name" required maxlength="200"></label>
      <label class="grow">Description <input name="description"></label>
      <button type="submit">Create study</button>
      <p id="study-error" hidden></p>
    </form>
    <table><thead><tr><th>Name</th><th>Description</th><th>Created</th></tr></thead><tbody>${
      studies.map((s) => `<tr><td><a href="#/studies/${s.id}">${esc(s.name)}</a></td><td>${esc(s.description)}</td><td>${date(s.created_at)}</td></tr>`).join('') ||
      '<tr><td colspan="3">No studies yet.</td></tr>'
    }</tbody></table>`,
  );
  onSubmit(main.querySelector('#new-study'), main.querySelector('#study-error'), async (v) => {
    const s = await api('POST', '/studies', { name: v.name, description: v.description ?? '' });
    location.hash = `#/studies/${s.id}`;
  });
}

export async function detail(id) {
  const [study, members] = await Promise.all([api('GET', `/studies/${id}`), api('GET', `/studies/${id}/members`)]);
  const memberList = Array.isArray(members) ? members : members.items ?? [];
  let users = [];
  if (currentUser()?.role === 'admin') users = await all('/users').catch(() => []);
  const userField = users.length
    ? `<select name="user_id" required>${options(users, (u) => u.id, (u) => `${u.username} (${u.role})`)}</select>`
    : '<input name="user_id" type="number" min="1" required>';
  const main = page(
    `Study: ${study.name}`,
    `<p>${esc(study.description)}</p>
    <p><a href="#/subjects?study=${study.id}">Subjects</a> · <a href="#/sessions?study_id=${study.id}">Sessions</a></p>
    <h3>Members</h3>
    <table><thead><tr><th>User</th><th>Role</th><th>Added</th><th><span class="sr-only">Actions</span></th></tr></thead><tbody>${
      memberList.map((m) => `<tr><td>${esc(m.username)}</td><td>${esc(m.role)}</td><td>${date(m.added_at)}</td>
        <td><button type="button" class="link danger" data-remove="${m.user_id}">Remove ${esc(m.username)}</button></td></tr>`).join('') ||
      '<tr><td colspan="4">No members yet.</td></tr>'
    }</tbody></table>
    <form id="add-member" class="panel inline" aria-label="Add a member">
      <label>User ${userField}</label>
      <label>Role <select name="role"><option value="researcher">researcher</option><option value="student">student</option></select></label>
      <button type="submit">Add member</button>
      <p id="member-error" hidden></p>
    </form>`,
  );
  const out = main.querySelector('#member-error');
  onSubmit(main.querySelector('#add-member'), out, async (v) => {
    await api('POST', `/studies/${id}/members`, { user_id: Number(v.user_id), role: v.role });
    await detail(id);
  });
  main.querySelectorAll('[data-remove]').forEach((b) =>
    b.addEventListener('click', async () => {
      try {
        await api('DELETE', `/studies/${id}/members/${b.dataset.remove}`);
        await detail(id);
      } catch (err) {
        showError(out, err);
      }
    }),
  );
}
