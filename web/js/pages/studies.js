// Studies and their members.
import { api, all } from '../api.js';
import { page, esc, date, onSubmit, showError, options } from '../ui.js';
import { currentUser } from '../context.js';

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
    <p><a href="#/subjects?study=${study.id}">Subjects</a> · <a href="#/sessions?study_id=${study.id}">Sessions</a> · <a href="#/studies/${study.id}/comparison">Comparison</a></p>
    <h3>Measurement uncertainty budget</h3>
    <p class="hint">ISO 5349-2:2001 clause 7: each source's relative standard uncertainty, on the magnitude (sensitivity 1 in A(8)) or the exposure time (sensitivity ½). With a budget, every A(8) of the study is shown and reported as A(8) ± U.</p>
    <form id="budget" class="panel" aria-label="Uncertainty budget">
      <table><thead><tr><th>Source</th><th>Bears on</th><th>u (%)</th><th><span class="sr-only">Actions</span></th></tr></thead>
        <tbody id="budget-rows"></tbody></table>
      <p><button type="button" id="budget-add">Add a contribution</button></p>
      <label>Coverage factor k <input name="coverage_factor" type="number" min="0.1" step="any" required value="${study.uncertainty_budget?.coverage_factor ?? 2}"></label>
      <button type="submit">Save budget</button>
      ${study.uncertainty_budget ? '<button type="button" id="budget-remove" class="danger">Remove budget</button>' : ''}
      <p id="budget-status" class="hint">${study.uncertainty_budget ? `${study.uncertainty_budget.contributions.length} contribution(s), k = ${study.uncertainty_budget.coverage_factor}` : 'No budget: A(8) is shown without its uncertainty.'}</p>
      <p id="budget-error" hidden></p>
    </form>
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
  budgetForm(main, study);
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

// The sources ISO 5349-2 clause 7 names, as the API spells them.
const SOURCES = {
  transducer_calibration: 'Transducer calibration and sensitivity',
  cross_axis_sensitivity: 'Cross-axis sensitivity',
  mounting: 'Mounting',
  sampling: 'Sampling of the operation',
  exposure_duration: 'Daily exposure time estimate',
  operator_and_tool_variation: 'Operators, tools and work pieces',
  other: 'Other',
};

function budgetRow(c) {
  const sources = Object.entries(SOURCES)
    .map(([v, label]) => `<option value="${v}"${c.source === v ? ' selected' : ''}>${esc(label)}</option>`)
    .join('');
  const influence = (v, label) => `<option value="${v}"${c.influence === v ? ' selected' : ''}>${label}</option>`;
  return `<tr><td><select name="source" aria-label="Source">${sources}</select></td>
    <td><select name="influence" aria-label="Bears on">${influence('magnitude', 'magnitude')}${influence('duration', 'exposure time')}</select></td>
    <td><input name="u_percent" type="number" min="0" step="any" required aria-label="Relative standard uncertainty (%)" value="${c.relative_standard_uncertainty == null ? '' : +(100 * c.relative_standard_uncertainty).toFixed(6)}"></td>
    <td><button type="button" class="link danger" data-drop>Remove</button></td></tr>`;
}

function budgetForm(main, study) {
  const form = main.querySelector('#budget');
  const rows = form.querySelector('#budget-rows');
  const out = form.querySelector('#budget-error');
  const add = (c) => {
    rows.insertAdjacentHTML('beforeend', budgetRow(c));
    rows.lastElementChild.querySelector('[data-drop]').addEventListener('click', (e) => e.target.closest('tr').remove());
  };
  (study.uncertainty_budget?.contributions ?? []).forEach(add);
  form.querySelector('#budget-add').addEventListener('click', () => add({ source: 'transducer_calibration', influence: 'magnitude' }));
  const save = async (budget) => {
    out.hidden = true;
    try {
      await api('PATCH', `/studies/${study.id}`, { uncertainty_budget: budget });
      await detail(study.id);
    } catch (err) {
      showError(out, err, form);
    }
  };
  form.addEventListener('submit', (e) => {
    e.preventDefault();
    const contributions = [...rows.querySelectorAll('tr')].map((tr) => ({
      source: tr.querySelector('[name=source]').value,
      influence: tr.querySelector('[name=influence]').value,
      relative_standard_uncertainty: Number(tr.querySelector('[name=u_percent]').value) / 100,
    }));
    save({ contributions, coverage_factor: Number(form.querySelector('[name=coverage_factor]').value) });
  });
  form.querySelector('#budget-remove')?.addEventListener('click', () => save(null));
}
