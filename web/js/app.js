// Vibrolab web UI: hash routes to one ES module per page, all talking to /api/v1 with
// the session cookie (api.js).
import { api } from './api.js';
import { page, onSubmit, esc } from './ui.js';
import { leavePage, setCurrentUser } from './context.js';

const routes = [
  [/^#\/studies$/, () => import('./pages/studies.js').then((m) => m.list())],
  [/^#\/studies\/(\d+)$/, (id) => import('./pages/studies.js').then((m) => m.detail(id))],
  [/^#\/studies\/(\d+)\/comparison$/, (id) => import('./pages/comparison.js').then((m) => m.view(id))],
  [/^#\/subjects$/, () => import('./pages/subjects.js').then((m) => m.list())],
  [/^#\/subjects\/new$/, () => import('./pages/subjects.js').then((m) => m.edit(null))],
  [/^#\/subjects\/(\d+)$/, (id) => import('./pages/subjects.js').then((m) => m.edit(id))],
  [/^#\/sensors$/, () => import('./pages/sensors.js').then((m) => m.list())],
  [/^#\/sensors\/(\d+)$/, (id) => import('./pages/sensors.js').then((m) => m.detail(id))],
  [/^#\/sessions$/, () => import('./pages/sessions.js').then((m) => m.list())],
  [/^#\/sessions\/new$/, () => import('./pages/sessions.js').then((m) => m.create())],
  [/^#\/sessions\/(\d+)$/, (id) => import('./pages/session.js').then((m) => m.view(id))],
  [/^#\/sessions\/(\d+)\/upload$/, (id) => import('./pages/upload.js').then((m) => m.view(id))],
  [/^#\/sessions\/(\d+)\/live$/, (id) => import('./pages/live.js').then((m) => m.view(id))],
  [/^#\/sessions\/(\d+)\/agreement$/, (id) => import('./pages/agreement.js').then((m) => m.view(id))],
  [/^#\/models$/, () => import('./pages/models.js').then((m) => m.view())],
  [/^#\/daily$/, () => import('./pages/daily.js').then((m) => m.view())],
  [/^#\/tokens$/, () => import('./pages/tokens.js').then((m) => m.view())],
  [/^#\/users$/, () => import('./pages/users.js').then((m) => m.view())],
];

const nav = document.getElementById('nav');
const menu = document.getElementById('menu');
// On a phone the navigation folds behind the menu button (CSS); a choice folds it again.
menu.addEventListener('click', () => {
  const open = menu.getAttribute('aria-expanded') !== 'true';
  menu.setAttribute('aria-expanded', String(open));
  document.body.classList.toggle('nav-open', open);
});
const foldNav = () => {
  menu.setAttribute('aria-expanded', 'false');
  document.body.classList.remove('nav-open');
};

function signIn() {
  nav.hidden = true;
  menu.hidden = true;
  const main = page(
    'Sign in',
    `<form id="login" class="panel narrow" aria-labelledby="page-title">
      <label>Username <input name="username" autocomplete="username" required autofocus></label>
      <label>Password <input name="password" type="password" autocomplete="current-password" required></label>
      <button type="submit">Sign in</button>
      <p id="login-error" hidden></p>
    </form>`,
  );
  const form = main.querySelector('#login');
  onSubmit(form, main.querySelector('#login-error'), async (v) => {
    await api('POST', '/auth/login', { username: v.username, password: v.password });
    await route();
  });
}

async function route() {
  delete document.body.dataset.route;
  leavePage();
  let me;
  try {
    me = await api('GET', '/me');
    setCurrentUser(me);
  } catch (err) {
    setCurrentUser(me);
    if (err.status === 401) return signIn();
    page('Vibrolab', `<p class="error" role="alert">${esc(err.message)}</p>`);
    return;
  }
  nav.hidden = false;
  menu.hidden = false;
  foldNav();
  document.getElementById('whoami').textContent = `${me.username ?? ''} (${me.role ?? ''})`;
  const hash = location.hash || '#/sessions';
  for (const a of nav.querySelectorAll('a[href^="#/"]')) {
    if (hash.split('?')[0].startsWith(a.getAttribute('href'))) a.setAttribute('aria-current', 'page');
    else a.removeAttribute('aria-current');
  }
  const path = hash.split('?')[0];
  for (const [re, show] of routes) {
    const m = path.match(re);
    if (m) {
      try {
        await show(...m.slice(1));
      } catch (err) {
        if (err.status === 401) return signIn();
        page('Something went wrong', `<p class="error" role="alert">${esc(err.message)}</p>`);
      }
      // A newer navigation started while this page was loading and this one may have
      // drawn over it: the last navigation wins.
      if ((location.hash || '#/sessions') !== hash) return route();
      document.getElementById('page-title')?.focus({ preventScroll: true });
      document.body.dataset.route = hash;
      return;
    }
  }
  location.hash = '#/sessions';
}

document.getElementById('logout').addEventListener('click', async () => {
  try {
    await api('POST', '/auth/logout');
  } finally {
    setCurrentUser(null);
    location.hash = '';
    signIn();
  }
});
window.addEventListener('hashchange', route);
route();
