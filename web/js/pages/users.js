// Users and passwords: everyone changes their own password (PATCH /users/{me}); an
// admin also lists the accounts, creates them, changes a role and removes one.
import { api, all } from '../api.js';
import { page, esc, date, onSubmit, showError, showOk } from '../ui.js';
import { currentUser } from '../context.js';

const ROLES = ['admin', 'researcher', 'student'];

export async function view() {
  const me = currentUser();
  const admin = me?.role === 'admin';
  const users = admin ? await all('/users') : [];
  const main = page(
    admin ? 'Users and passwords' : 'My password',
    `<form id="password" class="panel inline" aria-label="Change my password">
      <h3 class="grow">My password (${esc(me?.username ?? '')})</h3>
      <label>New password <input name="password" type="password" autocomplete="new-password" minlength="10" required></label>
      <label>Again <input name="again" type="password" autocomplete="new-password" minlength="10" required></label>
      <button type="submit">Change my password</button>
      <p id="password-msg" hidden></p>
    </form>
    ${admin ? `<table id="users"><thead><tr><th>Username</th><th>Role</th><th>Created</th><th><span class="sr-only">Actions</span></th></tr></thead><tbody>${
      users.map((u) => `<tr data-user="${u.id}"><td>${esc(u.username)}</td>
        <td><select aria-label="Role of ${esc(u.username)}" data-role="${u.id}"${u.id === me.id ? ' disabled' : ''}>${ROLES.map((r) => `<option${r === u.role ? ' selected' : ''}>${r}</option>`).join('')}</select></td>
        <td>${date(u.created_at)}</td>
        <td>${u.id === me.id ? '' : `<button type="button" class="link danger" data-remove="${u.id}">Remove ${esc(u.username)}</button>`}</td></tr>`).join('')
    }</tbody></table>
    <form id="new-user" class="panel inline" aria-label="Create a user">
      <label>Username <input name="username" required pattern="[A-Za-z0-9._\\-]{3,64}" autocomplete="off"></label>
      <label>Password <input name="password" type="password" minlength="10" required autocomplete="new-password"></label>
      <label>Role <select name="role">${ROLES.map((r) => `<option${r === 'student' ? ' selected' : ''}>${r}</option>`).join('')}</select></label>
      <button type="submit">Create user</button>
      <p id="user-msg" hidden></p>
    </form>` : ''}`,
  );
  const pmsg = main.querySelector('#password-msg');
  onSubmit(main.querySelector('#password'), pmsg, async (v) => {
    if (v.password !== v.again) throw new Error('The two passwords differ.');
    await api('PATCH', `/users/${me.id}`, { password: v.password });
    main.querySelector('#password').reset();
    showOk(pmsg, 'Password changed.');
  });
  if (!admin) return;
  onSubmit(main.querySelector('#new-user'), main.querySelector('#user-msg'), async (v) => {
    await api('POST', '/users', { username: v.username, password: v.password, role: v.role });
    await view();
  });
  main.querySelectorAll('[data-role]').forEach((select) =>
    select.addEventListener('change', async () => {
      try {
        await api('PATCH', `/users/${select.dataset.role}`, { role: select.value });
        showOk(main.querySelector('#user-msg'), 'Role changed.');
      } catch (err) {
        showError(main.querySelector('#user-msg'), err);
      }
    }),
  );
  main.querySelectorAll('[data-remove]').forEach((b) =>
    b.addEventListener('click', async () => {
      if (!confirm(`Remove ${b.textContent.replace(/^Remove /, '')}? Their tokens stop working.`)) return;
      try {
        await api('DELETE', `/users/${b.dataset.remove}`);
        await view();
      } catch (err) {
        showError(main.querySelector('#user-msg'), err);
      }
    }),
  );
}
