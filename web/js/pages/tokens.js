// API tokens: for scripts (Authorization: Bearer …); the secret is shown once.
import { api } from '../api.js';
import { page, esc, date, onSubmit, showError } from '../ui.js';

export async function view(created) {
  const res = await api('GET', '/tokens');
  const tokens = Array.isArray(res) ? res : res.items ?? [];
  const main = page(
    'API tokens',
    `<p>Scripts authenticate with <code>Authorization: Bearer &lt;token&gt;</code>. The secret is shown once, right after it is created.</p>
    ${created ? `<div class="panel secret" role="status"><p><strong>New token “${esc(created.name)}”</strong> — copy it now, it will not be shown again:</p>
      <p><code id="secret">${esc(created.token)}</code> <button type="button" id="copy" class="small">Copy</button></p>
      <pre>curl -H "Authorization: Bearer ${esc(created.token)}" ${esc(location.origin)}/api/v1/sessions</pre></div>` : ''}
    <form id="new-token" class="panel inline" aria-label="Create a token">
      <label>Label <input name="name" required maxlength="100" placeholder="my analysis script"></label>
      <button type="submit">Create token</button>
      <p id="token-error" hidden></p>
    </form>
    <table><thead><tr><th>Label</th><th>Created</th><th>Last used</th><th>State</th><th><span class="sr-only">Actions</span></th></tr></thead><tbody>${
      tokens.map((t) => `<tr><td>${esc(t.name)}</td><td>${date(t.created_at)}</td><td>${date(t.last_used_at)}</td>
        <td>${t.revoked_at ? `revoked ${date(t.revoked_at)}` : 'active'}</td>
        <td>${t.revoked_at ? '' : `<button type="button" class="link danger" data-revoke="${t.id}">Revoke ${esc(t.name)}</button>`}</td></tr>`).join('') ||
      '<tr><td colspan="5">No tokens yet.</td></tr>'
    }</tbody></table>`,
  );
  const out = main.querySelector('#token-error');
  onSubmit(main.querySelector('#new-token'), out, async (v) => {
    const t = await api('POST', '/tokens', { name: v.name });
    await view(t);
  });
  main.querySelector('#copy')?.addEventListener('click', async (e) => {
    try {
      await navigator.clipboard.writeText(created.token);
      e.target.textContent = 'Copied';
    } catch {
      getSelection().selectAllChildren(main.querySelector('#secret'));
    }
  });
  main.querySelectorAll('[data-revoke]').forEach((b) =>
    b.addEventListener('click', async () => {
      try {
        await api('DELETE', `/tokens/${b.dataset.revoke}`);
        await view();
      } catch (err) {
        showError(out, err);
      }
    }),
  );
}
