// Subjects: the pseudonymous list, and one form for anthropometry (with units and
// ranges) and the consent record.
import { api, all, qs } from '../api.js';
import { page, esc, num, date, onSubmit, showOk, options, hashParams } from '../ui.js';

export async function list() {
  const studyId = hashParams().get('study') ?? '';
  const studies = await all('/studies');
  const subjects = await all(`/subjects${qs({ study_id: studyId })}`);
  const byId = Object.fromEntries(studies.map((s) => [s.id, s.name]));
  const main = page(
    'Subjects',
    `<div class="toolbar">
      <label>Study <select id="study-filter"><option value="">all studies</option>${options(studies, (s) => s.id, (s) => s.name, studyId)}</select></label>
      <a class="button" href="#/subjects/new${studyId ? `?study=${studyId}` : ''}">New subject</a>
    </div>
    <p class="hint">Subjects are known only by a pseudonymous code; no names are stored.</p>
    <table><thead><tr><th>Code</th><th>Study</th><th>Sex</th><th>Age (years)</th><th>Body mass (kg)</th><th>Height (m)</th><th>Consent</th></tr></thead><tbody>${
      subjects.map((s) => `<tr><td><a href="#/subjects/${s.id}">${esc(s.code)}</a></td><td>${esc(byId[s.study_id] ?? s.study_id)}</td>
        <td>${esc(s.sex ?? '–')}</td><td>${s.age_years ?? '–'}</td><td>${num(s.body_mass_kg, 1)}</td><td>${num(s.height_m, 2)}</td>
        <td>${s.consent?.date ? esc(s.consent.date) : '<span class="warn-text">none recorded</span>'}</td></tr>`).join('') ||
      '<tr><td colspan="7">No subjects yet.</td></tr>'
    }</tbody></table>`,
  );
  main.querySelector('#study-filter').addEventListener('change', (e) => {
    location.hash = `#/subjects${e.target.value ? `?study=${e.target.value}` : ''}`;
  });
}

// [name, label, unit, min, max, step]
const ANTHRO = [
  ['forearm_length_m', 'Forearm length, elbow to hand', 'm', 0.1, 0.6, 0.001],
  ['forearm_mass_kg', 'Forearm mass', 'kg', 0.2, 10, 0.01],
  ['forearm_cg_m', 'Forearm CG from the elbow', 'm', 0.01, 0.4, 0.001],
  ['arm_length_m', 'Upper arm length, shoulder to elbow', 'm', 0.1, 0.6, 0.001],
  ['arm_mass_kg', 'Upper arm mass', 'kg', 0.3, 15, 0.01],
  ['arm_cg_m', 'Upper arm CG from the shoulder', 'm', 0.01, 0.4, 0.001],
  ['thigh_length_m', 'Thigh length, hip to knee', 'm', 0.2, 0.8, 0.001],
  ['thigh_mass_kg', 'Thigh mass', 'kg', 1, 40, 0.01],
  ['thigh_cg_m', 'Thigh CG from the hip', 'm', 0.05, 0.5, 0.001],
  ['calf_length_m', 'Calf length, knee to ankle', 'm', 0.2, 0.7, 0.001],
  ['calf_mass_kg', 'Calf mass', 'kg', 0.5, 20, 0.01],
  ['calf_cg_m', 'Calf CG from the knee', 'm', 0.05, 0.5, 0.001],
  ['foot_height_m', 'Foot height', 'm', 0.02, 0.2, 0.001],
];

const field = (name, label, unit, min, max, step, value) =>
  `<label>${esc(label)} <span class="unit">(${unit})</span>
    <input name="${name}" type="number" min="${min}" max="${max}" step="${step}" value="${value ?? ''}" inputmode="decimal"></label>`;

export async function edit(id) {
  const studies = await all('/studies');
  const s = id ? await api('GET', `/subjects/${id}`) : { study_id: Number(hashParams().get('study')) || studies[0]?.id, anthropometry: {}, consent: {} };
  const a = s.anthropometry ?? {};
  const c = s.consent ?? {};
  const main = page(
    id ? `Subject ${s.code}` : 'New subject',
    `<form id="subject-form" class="panel" novalidate>
      <fieldset><legend>Identity (pseudonymous)</legend>
        <div class="grid">
          <label>Study <select name="study_id" required ${id ? 'disabled' : ''}>${options(studies, (x) => x.id, (x) => x.name, s.study_id)}</select></label>
          <label>Code <input name="code" required maxlength="32" value="${esc(s.code)}" placeholder="e.g. A" aria-describedby="code-hint"></label>
          <label>Sex <select name="sex"><option value="">not recorded</option>${options(['female', 'male', 'other', 'unknown'], (x) => x, (x) => x, s.sex)}</select></label>
          <label>Handedness <select name="handedness"><option value="">not recorded</option>${options(['right', 'left', 'ambidextrous'], (x) => x, (x) => x, s.handedness)}</select></label>
          ${field('age_years', 'Age', 'years', 0, 120, 1, s.age_years)}
          ${field('body_mass_kg', 'Body mass', 'kg', 1, 400, 0.1, s.body_mass_kg)}
          ${field('height_m', 'Height', 'm', 0.3, 2.6, 0.01, s.height_m)}
        </div>
        <p id="code-hint" class="hint">A code unique within the study (1–32 characters). Never a name.</p>
      </fieldset>
      <fieldset><legend>Anthropometry (thesis Tables 1 and 2)</legend>
        <div class="grid">${ANTHRO.map(([n, l, u, mi, ma, st]) => field(n, l, u, mi, ma, st, a[n])).join('')}</div>
      </fieldset>
      <fieldset><legend>Consent record</legend>
        <div class="grid">
          <label>Date given <input name="consent_date" type="date" value="${esc(c.date ?? '')}"></label>
          <label>Ethics reference <input name="ethics_reference" value="${esc(c.ethics_reference ?? '')}"></label>
          <label class="wide">Scope <input name="scope" value="${esc(c.scope ?? '')}" placeholder="vibration measurement, pseudonymised publication"></label>
        </div>
      </fieldset>
      <label>Notes <textarea name="notes" rows="2">${esc(s.notes ?? '')}</textarea></label>
      <div class="actions">
        <button type="submit">${id ? 'Save subject' : 'Create subject'}</button>
        ${id ? `<a class="button secondary" href="/api/v1/subjects/${id}/export" download="subject-${esc(s.code)}.json">Export everything held (JSON)</a>
        <button type="button" id="delete" class="danger">Erase subject and all their data</button>` : ''}
      </div>
      <p id="subject-msg" hidden></p>
    </form>
    ${id ? `<p class="hint">Created ${date(s.created_at)}. <a href="#/sessions?subject_id=${id}">Sessions of this subject</a></p>` : ''}`,
  );
  const form = main.querySelector('#subject-form');
  const out = main.querySelector('#subject-msg');
  onSubmit(form, out, async (v) => {
    for (const el of form.querySelectorAll('input[type=number]')) {
      if (!el.checkValidity()) {
        const label = el.closest('label').textContent.trim().split('\n')[0];
        const err = new Error(`${label}: ${el.validationMessage}`);
        err.field = el.name;
        throw err;
      }
    }
    const anthropometry = {};
    for (const [n] of ANTHRO) if (v[n] !== undefined) anthropometry[n] = v[n];
    const consent = {};
    if (v.consent_date) consent.date = v.consent_date;
    if (v.ethics_reference) consent.ethics_reference = v.ethics_reference;
    if (v.scope) consent.scope = v.scope;
    const body = {
      code: v.code,
      sex: v.sex ?? null,
      handedness: v.handedness ?? null,
      age_years: v.age_years ?? null,
      body_mass_kg: v.body_mass_kg ?? null,
      height_m: v.height_m ?? null,
      anthropometry,
      consent,
      notes: v.notes ?? '',
    };
    if (id) {
      await api('PATCH', `/subjects/${id}`, body);
      showOk(out, 'Saved.');
    } else {
      body.study_id = Number(v.study_id);
      const created = await api('POST', '/subjects', body);
      location.hash = `#/subjects/${created.id}`;
    }
  });
  main.querySelector('#delete')?.addEventListener('click', async () => {
    if (!confirm(`Erase subject ${s.code} with all their sessions, streams and samples?`)) return;
    await api('DELETE', `/subjects/${id}`);
    location.hash = '#/subjects';
  });
}
