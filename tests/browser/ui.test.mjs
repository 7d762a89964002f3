// Browser test of the Vibrolab web UI in Debian's headless Chromium (playwright-core,
// no browser download). Run by server/tests/browser.rs against a freshly spawned
// `vibrolab serve`; standalone:
//
//   VIBROLAB_URL=http://127.0.0.1:8080 VIBROLAB_ADMIN_PASSWORD=… VIBROLAB_BIN=target/debug/vibrolab \
//     VIBROLAB_FIXTURES=../shared/fixtures/serial node tests/browser/ui.test.mjs
//
// Journeys: sign in; create a study, a subject (anthropometry, consent) and a session;
// upload two captures by drag and drop (preview with rejected lines, then commit); see
// the exposure card and charts; open the live view while a virtual Arduino
// (`vibrolab simulate` on a socat pty) streams through `vibrolab gateway`; models, daily exposure, sensors, tokens; download the
// PDF report.
// Any console error or page error fails the run. Screenshots of each page go to
// $VIBROLAB_ARTIFACTS (default target/browser-artifacts).

import { execFileSync, spawn } from 'node:child_process';
import { existsSync, mkdirSync, mkdtempSync, readFileSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { createInterface } from 'node:readline';
import { chromium } from 'playwright-core';

const BASE = process.env.VIBROLAB_URL ?? 'http://127.0.0.1:8080';
const PASSWORD = process.env.VIBROLAB_ADMIN_PASSWORD;
const BIN = process.env.VIBROLAB_BIN;
const FIXTURES = process.env.VIBROLAB_FIXTURES;
const ARTIFACTS = process.env.VIBROLAB_ARTIFACTS ?? 'target/browser-artifacts';
const CHROMIUM = process.env.VIBROLAB_CHROMIUM ?? '/usr/bin/chromium';

if (!PASSWORD || !BIN || !FIXTURES) {
  console.error('ui.test.mjs needs VIBROLAB_ADMIN_PASSWORD, VIBROLAB_BIN and VIBROLAB_FIXTURES');
  process.exit(2);
}
mkdirSync(ARTIFACTS, { recursive: true });

let passed = 0;
let failed = 0;
const problems = []; // console and page errors
const allowed = []; // [status, url-part]: HTTP errors a step provokes on purpose

async function step(name, fn) {
  const t0 = Date.now();
  try {
    await fn();
    passed += 1;
    console.log(`ok   ${name} (${Date.now() - t0} ms)`);
  } catch (e) {
    failed += 1;
    console.log(`FAIL ${name}: ${e.stack ?? e}`);
  }
}

/** Polls `done` (sync or async) every 50 ms until it is true, failing after `ms`. */
async function until(done, ms, what) {
  const deadline = Date.now() + ms;
  while (!(await done())) {
    if (Date.now() > deadline) throw new Error(`timed out after ${ms} ms waiting for ${what}`);
    await new Promise((r) => setTimeout(r, 50));
  }
}

function assert(cond, msg) {
  if (!cond) throw new Error(`assertion failed: ${msg}`);
}

const browser = await chromium.launch({ executablePath: CHROMIUM, headless: true, args: ['--no-sandbox'] });
const context = await browser.newContext({ viewport: { width: 1366, height: 900 }, acceptDownloads: true });
const page = await context.newPage();
page.setDefaultTimeout(20000);
page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
page.on('console', (m) => {
  if (m.type() !== 'error') return;
  const text = m.text();
  const url = m.location()?.url ?? '';
  // The browser itself logs every HTTP error answer; those a step provokes on purpose are expected.
  const http = /status of (\d{3})/.exec(text);
  if (http && allowed.some(([s, part]) => String(s) === http[1] && url.includes(part))) return;
  problems.push(`console error: ${text} at ${url}`);
});

let shot = 0;
async function screenshot(name) {
  shot += 1;
  await page.waitForTimeout(150);
  const file = join(ARTIFACTS, `${String(shot).padStart(2, '0')}-${name}.png`);
  await page.screenshot({ path: file, fullPage: true });
  console.log(`     screenshot ${file}`);
}

/** Opens a route and waits until its page has rendered (app.js marks body[data-route]). */
async function go(hash) {
  await page.goto(`${BASE}/${hash}`);
  await page.waitForFunction((h) => document.body.dataset.route === h, hash);
}

/** The API from the test's side, with the browser's session cookie. */
async function api(method, path, body) {
  const r = await page.request.fetch(`${BASE}/api/v1${path}`, {
    method,
    headers: { 'x-requested-with': 'vibrolab', 'content-type': 'application/json' },
    data: body === undefined ? undefined : JSON.stringify(body),
  });
  const json = await r.json().catch(() => null);
  if (!r.ok()) throw new Error(`${method} ${path}: ${r.status()} ${JSON.stringify(json)}`);
  return json;
}

const stamp = Date.now().toString(36);
let sessionId = null;
let liveSessionId = null;

await step('sign-in page shows, wrong password answers the API message, right one signs in', async () => {
  allowed.push([401, '/api/v1/me'], [401, '/api/v1/auth/login']);
  await page.goto(BASE);
  await page.getByLabel('Username').waitFor();
  await screenshot('sign-in');
  await page.getByLabel('Username').fill('admin');
  await page.getByLabel('Password').fill('not the password');
  await page.getByRole('button', { name: 'Sign in' }).click();
  const err = page.locator('#login-error');
  await err.waitFor({ state: 'visible' });
  const text = await err.textContent();
  assert(/password|credentials|sign/i.test(text), `login error names the problem: ${text}`);
  await page.getByLabel('Password').fill(PASSWORD);
  await page.getByRole('button', { name: 'Sign in' }).click();
  await page.locator('nav#nav').waitFor({ state: 'visible' });
  assert((await page.locator('#whoami').textContent()).includes('admin'), 'signed in as admin');
  allowed.length = 0;
});

let studyId;
await step('create a study and see its members', async () => {
  await go('#/studies');
  await page.getByLabel('Name').fill(`Drill study ${stamp}`);
  await page.getByLabel('Description').fill('Elbow and handle, drilling into wood');
  await page.getByRole('button', { name: 'Create study' }).click();
  await page.waitForURL(/#\/studies\/\d+$/);
  studyId = Number(page.url().match(/(\d+)$/)[1]);
  await page.getByRole('heading', { name: /Study: Drill study/ }).waitFor();
  await go('#/studies');
  assert(await page.getByRole('link', { name: `Drill study ${stamp}` }).isVisible(), 'study listed');
  await screenshot('studies');
  await go(`#/studies/${studyId}`);
  await screenshot('study-members');
  // The laboratory's uncertainty budget: calibration 5 % and mounting 10 % on the
  // magnitude, the exposure time 20 % (u_rel = 15 %): every A(8) of the study gets ± U.
  const budget = page.getByRole('form', { name: 'Uncertainty budget' });
  for (const [source, influence, u] of [['transducer_calibration', 'magnitude', '5'], ['mounting', 'magnitude', '10'], ['exposure_duration', 'duration', '20']]) {
    await budget.getByRole('button', { name: 'Add a contribution' }).click();
    await budget.getByLabel('Source').last().selectOption(source);
    await budget.getByLabel('Bears on').last().selectOption(influence);
    await budget.getByLabel('Relative standard uncertainty (%)').last().fill(u);
  }
  await budget.getByRole('button', { name: 'Save budget' }).click();
  await page.getByText('3 contribution(s), k = 2').waitFor();
  const saved = (await api('GET', `/studies/${studyId}`)).uncertainty_budget;
  assert(saved?.contributions?.length === 3 && Math.abs(saved.contributions[1].relative_standard_uncertainty - 0.1) < 1e-12, `budget stored: ${JSON.stringify(saved)}`);
});

let subjectId;
await step('create a subject: anthropometry with units, consent; a duplicate code shows the API error', async () => {
  await go(`#/subjects/new?study=${studyId}`);
  await page.getByLabel('Code').fill('S1');
  await page.getByLabel('Sex').selectOption('male');
  await page.getByLabel('Age').fill('34');
  await page.getByLabel('Body mass').fill('104');
  await page.locator('input[name=height_m]').fill('1.86');
  await page.getByLabel('Forearm length, elbow to hand').fill('0.27');
  await page.getByLabel('Forearm mass').fill('2.1');
  await page.getByLabel('Date given').fill('2024-03-01');
  await page.getByLabel('Scope').fill('vibration measurement, pseudonymised publication');
  // Out of range: caught before anything is sent, naming the field.
  await page.getByLabel('Body mass').fill('1000');
  await page.getByRole('button', { name: 'Create subject' }).click();
  const msg = page.locator('#subject-msg');
  await msg.waitFor({ state: 'visible' });
  assert(/Body mass/.test(await msg.textContent()), 'client validation names body mass');
  assert((await page.getByLabel('Body mass').getAttribute('aria-invalid')) === 'true', 'body mass marked invalid');
  await page.getByLabel('Body mass').fill('104');
  await screenshot('subject-form');
  await page.getByRole('button', { name: 'Create subject' }).click();
  await page.waitForURL(/#\/subjects\/\d+$/);
  subjectId = Number(page.url().match(/(\d+)$/)[1]);
  const s = await api('GET', `/subjects/${subjectId}`);
  assert(s.code === 'S1' && s.body_mass_kg === 104 && s.anthropometry.forearm_length_m === 0.27, `stored subject ${JSON.stringify(s)}`);
  assert(s.consent.date === '2024-03-01', 'consent stored');
  // The same code again: the server refuses, the page shows its problem+json detail.
  allowed.push([409, '/api/v1/subjects'], [422, '/api/v1/subjects']);
  await go(`#/subjects/new?study=${studyId}`);
  await page.getByLabel('Code').fill('S1');
  await page.getByRole('button', { name: 'Create subject' }).click();
  await msg.waitFor({ state: 'visible' });
  const text = await msg.textContent();
  assert(/code/i.test(text), `duplicate code error names the code: ${text}`);
  await screenshot('subject-duplicate-error');
  allowed.length = 0;
  await go(`#/subjects?study=${studyId}`);
  assert(await page.getByRole('link', { name: 'S1' }).isVisible(), 'subject listed');
  await screenshot('subjects');
});

await step('create a session from the form', async () => {
  await go('#/sessions/new');
  await page.getByLabel('Subject').selectOption(String(subjectId));
  await page.getByLabel('Activity').fill('drill');
  await page.getByLabel('Condition').fill('wood_elbow_90');
  await page.getByLabel('Posture').selectOption('standing');
  await page.getByLabel('Location').fill('lab');
  await screenshot('session-new');
  await page.getByRole('button', { name: 'Create session' }).click();
  await page.waitForURL(/#\/sessions\/\d+\/upload$/);
  sessionId = Number(page.url().match(/sessions\/(\d+)/)[1]);
});

await step('upload two captures by drag and drop: preview with rejected lines, then commit', async () => {
  // A registered board, chosen for the first file: its stream records it.
  const board = await api('POST', '/sensors', { model: 'ADXL345', serial: `uploaded-with-${stamp}`, range_g: 16, resolution: 'full_resolution' });
  await go(`#/sessions/${sessionId}/upload`);
  const files = [
    ['adafruit_sensortest_400hz_500000.txt', 'elbow'],
    ['fault_partial_first_line.csv', 'drill'],
  ].map(([name, placement]) => ({ name, placement, data: readFileSync(join(FIXTURES, name)) }));
  // A real drop event carrying both files (DataTransfer built in the page).
  const handle = await page.evaluateHandle((fs) => {
    const dt = new DataTransfer();
    for (const f of fs) dt.items.add(new File([new Uint8Array(f.bytes)], f.name, { type: 'text/plain' }));
    return dt;
  }, files.map((f) => ({ name: f.name, bytes: [...f.data] })));
  await page.locator('#drop').dispatchEvent('drop', { dataTransfer: handle });
  const rows = page.locator('section.upload');
  await rows.nth(1).waitFor();
  for (let i = 0; i < files.length; i++) {
    const row = rows.nth(i);
    await row.getByLabel('Placement').fill(files[i].placement);
    if (i === 0) await row.locator('select[name=sensor_id]').selectOption(String(board.id));
    await row.getByRole('button', { name: 'Preview' }).click();
    await row.locator('.preview').waitFor();
  }
  const csvPreview = await rows.nth(1).locator('.summary').textContent();
  assert(/Preview \(nothing stored yet\)/.test(csvPreview), 'preview says nothing is stored');
  assert(/Rejected lines/.test(csvPreview) && /\b1\b/.test(csvPreview), `rejected first line listed: ${csvPreview.slice(0, 300)}`);
  const streams = await api('GET', `/sessions/${sessionId}/streams`);
  assert(streams.length === 0, `a preview creates nothing: ${streams.length} streams`);
  await screenshot('upload-preview');
  // Declared at a fraction of the rate its timestamps give, the CSV asks before Commit.
  const timed = rows.nth(1);
  await timed.getByLabel('Nominal rate (Hz)').fill('50');
  await timed.getByRole('button', { name: 'Preview' }).click();
  await timed.locator('.preview').waitFor();
  await timed.getByRole('button', { name: 'Commit' }).click();
  await timed.locator('.rate-mismatch').waitFor();
  assert((await api('GET', `/sessions/${sessionId}/streams`)).length === 0, 'the question stores nothing');
  await screenshot('upload-rate-mismatch');
  await timed.getByLabel('Nominal rate (Hz)').fill('400');
  await timed.getByRole('button', { name: 'Preview' }).click();
  await timed.locator('.preview').waitFor();
  for (let i = 0; i < files.length; i++) {
    await rows.nth(i).getByRole('button', { name: 'Commit' }).click();
    // A capture whose timestamps disagree with the declared rate is committed on the second ask.
    const again = rows.nth(i).getByRole('button', { name: 'Commit anyway' });
    if (await again.count()) await again.click();
    await rows.nth(i).locator('.stored').waitFor();
    assert((await rows.nth(i).locator('progress').evaluate((p) => p.value)) === 1, 'progress complete');
  }
  await screenshot('upload-committed');
  const after = await api('GET', `/sessions/${sessionId}/streams`);
  assert(after.every((s) => s.sample_count > 500), `samples stored: ${after.map((s) => s.sample_count)}`);
  assert(after.find((s) => s.placement === 'elbow')?.sensor_id === board.id, 'the chosen sensor is the stream\'s');
});

await step('session view: exposure card with traffic light, time series, spectrum, bands; zoom to full resolution', async () => {
  await go(`#/sessions/${sessionId}`);
  const card = page.locator('section.stream .exposure').first();
  await card.locator('.light').waitFor();
  // By placement: the elbow is on the body (transmission), the drill's handle the exposure.
  await card.getByText('Transmitted vibration (hand-arm)').waitFor();
  await page.locator('section.stream .exposure').nth(1).getByText('Exposure (hand-arm)').waitFor();
  assert(/handle/.test(await page.locator('section.stream h3').nth(1).textContent()), 'the drill is stored as its handle');
  const text = await card.textContent();
  assert(/A\(8\) \d+\.\d\d m\/s²/.test(text), `A(8) shown: ${text}`);
  assert(/(Below|Above) the (action|limit) value/.test(text), 'traffic light label');
  assert(/Time allowed before action value/.test(text), 'time allowed');
  await page.locator('section.stream .ts .u-over').first().waitFor();
  await page.locator('section.stream .psd canvas').first().waitFor();
  await page.locator('section.stream .bands canvas').first().waitFor();
  await page.locator('section.stream .spectrogram canvas.heatmap').first().waitFor();
  // The weighted signal and its running r.m.s., the MTVV marked (the exposure's pass).
  await page.locator('section.stream .chart.weighted canvas').first().waitFor();
  await page.locator('section.stream .chart.running canvas').first().waitFor();
  await page.waitForFunction(() => /^MTVV/.test(document.querySelector('.mtvv-info')?.textContent ?? ''));
  const mtvv = await page.locator('.mtvv-info').first().textContent();
  assert(/^MTVV \(linear 1 s window, hand-arm\): x \d+\.\d\d m\/s² at \d+\.\d s/.test(mtvv), `MTVV marked: ${mtvv}`);
  const elbow = (await api('GET', `/sessions/${sessionId}/streams`)).find((st) => st.placement === 'elbow');
  const doc = await api('GET', `/streams/${elbow.id}/exposure`);
  const shown = Number(mtvv.match(/x (\d+\.\d\d)/)[1]);
  assert(Math.abs(shown - doc.axes.x.mtvv_m_s2) < 0.006, `the chart's MTVV is the document's: ${shown} vs ${doc.axes.x.mtvv_m_s2}`);
  const sg = await page.locator('.sg-info').first().textContent();
  assert(/columns of \d+ Welch segment/.test(sg), `spectrogram described: ${sg}`);
  const info = page.locator('.ts-info').first();
  await page.waitForFunction(() => /points/.test(document.querySelector('.ts-info')?.textContent ?? ''));
  await screenshot('session-view');
  // Keyboard zoom: three times in halves the window to 1/8 of a ~10 s record → full resolution.
  const zoomIn = page.locator('section.stream').first().getByRole('button', { name: 'Zoom in' });
  for (let i = 0; i < 3; i++) {
    const before = await info.textContent();
    await zoomIn.focus();
    await page.keyboard.press('Enter');
    await page.waitForFunction((b) => document.querySelector('.ts-info').textContent !== b, before);
  }
  const zoomed = await info.textContent();
  assert(/full resolution/.test(zoomed), `zoomed window at full resolution: ${zoomed}`);
  await screenshot('session-zoomed');
  // Whole-body, 2 h: the card recomputes.
  await page.getByLabel('Exposure').selectOption('whole-body');
  await card.getByText('Transmitted vibration (whole-body)').waitFor();
  const handle = page.locator('section.stream .exposure').nth(1);
  await handle.getByText('Exposure (whole-body)').waitFor();
  // The source's card adds its shock events and, whole-body, the motion sickness dose
  // (a 10-s record: too short for it); the body placement's card has neither.
  await handle.getByText('Shock events').waitFor();
  // The study's budget (u_rel 15 %, k = 2): A(8) ± U on the card.
  await handle.getByText(/u\s*rel 15\.0 %/).waitFor();
  await handle.getByText(/not assessed: \d+\.\d s counted/).waitFor();
  assert(await card.getByText('Shock events').count() === 0, 'no shock row on a body placement');
  await page.getByRole('button', { name: 'Compute H1' }).click();
  await page.waitForFunction(() => /H1 from stream/.test(document.getElementById('tr-msg').textContent));
  await page.locator('.chart.tr canvas').waitFor();
  await screenshot('session-transmissibility');
});

await step('sessions list filters by activity', async () => {
  await go(`#/sessions?study_id=${studyId}`);
  assert(await page.getByRole('link', { name: `#${sessionId}` }).isVisible(), 'session listed in its study');
  await page.getByLabel('Activity').fill('no-such-activity');
  await page.getByRole('button', { name: 'Filter' }).click();
  await page.getByText('No sessions match.').waitFor();
  await page.getByLabel('Activity').fill('drill');
  await page.getByRole('button', { name: 'Filter' }).click();
  await page.getByRole('link', { name: `#${sessionId}` }).waitFor();
  // The drill's handle gives the session's A(8) and its status.
  await page.waitForFunction((id) => /m\/s²/.test(document.querySelector(`td.a8[data-session="${id}"]`)?.textContent ?? ''), sessionId);
  const status = await page.locator(`td.status[data-session="${sessionId}"]`).textContent();
  assert(/(Below|Above) the (action|limit) value/.test(status), `status column: ${status}`);
  await screenshot('sessions');
});

await step('live view shows a stream while a virtual Arduino streams through vibrolab gateway', async () => {
  const live = await api('POST', '/sessions', { subject_id: subjectId, activity: 'drill', condition: 'live' });
  liveSessionId = live.id;
  const stream = await api('POST', `/sessions/${live.id}/streams`, { placement: 'knee', sample_rate_hz: 200 });
  const { token } = await api('POST', '/tokens', { name: `browser test gateway ${stamp}` });
  await go(`#/sessions/${live.id}/live`);
  await page.locator('.badge[data-state=open]').waitFor();
  // A socat pty pair: `vibrolab simulate` writes one end as an Arduino would, the gateway
  // reads the other, parses, spools and streams to the server's WebSocket ingest.
  const dir = mkdtempSync(join(tmpdir(), 'vibrolab-live-'));
  const [arduino, port] = [join(dir, 'arduino'), join(dir, 'port')];
  const children = [];
  const gatewayLog = [];
  try {
    const socat = spawn('socat', [`pty,rawer,echo=0,link=${arduino}`, `pty,rawer,echo=0,link=${port}`], { stdio: 'ignore' });
    children.push(socat);
    await until(() => existsSync(arduino) && existsSync(port), 10000, 'the socat pty pair');
    const gateway = spawn(BIN, ['gateway', '--server', BASE, '--session', String(live.id), '--port', `${port}=knee`,
      '--spool', join(dir, 'spool'), '--rate', '200'], { stdio: ['ignore', 'pipe', 'pipe'], env: { ...process.env, VIBROLAB_TOKEN: token } });
    children.push(gateway);
    for (const out of [gateway.stdout, gateway.stderr]) {
      createInterface({ input: out }).on('line', (l) => gatewayLog.push(l));
    }
    const logged = (needle) => gatewayLog.some((l) => l.includes(needle));
    await until(() => logged('port open') && logged('server connected'), 15000, 'the gateway to open the port and connect');
    // The virtual Arduino: 200 Hz in real time for 4 s.
    const sim = spawn(BIN, ['simulate', '--pty', arduino, '--format', 'serial_plotter', '--rate', '200',
      '--scenario', 'drill_wood', '--placement', 'knee', '--duration', '4'], { stdio: ['ignore', 'ignore', 'inherit'] });
    children.push(sim);
    await page.locator('.badge[data-state=live]').waitFor();
    await screenshot('live');
    await new Promise((res) => (sim.exitCode !== null ? res() : sim.once('exit', res)));
    assert(sim.exitCode === 0, `vibrolab simulate exited ${sim.exitCode}`);
    // Everything the Arduino printed is committed (the gateway spools until acked) …
    let stored = null;
    await until(async () => {
      stored = await api('GET', `/streams/${stream.id}`);
      return stored.sample_count >= 800;
    }, 15000, 'the 800 samples to be stored');
    assert(stored.sample_count === 800, `exactly the 800 printed samples stored (${stored.sample_count})`);
    // … and the live view saw every one of them.
    await page.waitForFunction((n) => {
      const m = /(\d+) samples received/.exec(document.querySelector('.live .stats').textContent);
      return m && Number(m[1]) >= n;
    }, stored.sample_count);
    const stats = await page.locator('.live .stats').textContent();
    assert(new RegExp(`${stored.sample_count} samples received`).test(stats), `all samples seen live: ${stats}`);
    await screenshot('live-complete');
  } catch (e) {
    console.log(gatewayLog.map((l) => `     gateway| ${l}`).join('\n'));
    throw e;
  } finally {
    for (const child of children.reverse()) if (child.exitCode === null) child.kill('SIGTERM');
  }
});

await step('models: template, fill from subject, frequencies, mode shapes, FRF over a measured spectrum', async () => {
  await go('#/models');
  await page.getByLabel('Template').selectOption('elbow_2dof');
  await page.getByLabel('Fill from subject').selectOption(String(subjectId));
  await page.getByRole('button', { name: 'Fill parameters' }).click();
  await page.getByText(/Filled from subject S1: .*forearm_length_m/).waitFor();
  assert((await page.locator('input[name=forearm_length_m]').inputValue()) === '0.27', 'forearm length from subject');
  await page.getByRole('button', { name: 'Solve' }).click();
  await page.locator('#solution > table > tbody > tr').first().waitFor();
  assert((await page.locator('#solution > table > tbody > tr').count()) === 2, 'two modes');
  await page.locator('#solution .frf canvas').waitFor();
  // The mode shapes swing: frames drawn, mode 2 chosen, its frequency said.
  await page.waitForFunction(() => Number(document.querySelector('canvas.mode-shape')?.dataset.frames ?? 0) > 10);
  await page.getByRole('button', { name: /^Mode 2:/ }).click();
  assert((await page.getByRole('button', { name: /^Mode 2:/ }).getAttribute('aria-pressed')) === 'true', 'mode 2 chosen');
  assert(/^Mode 2: \d+\.\d+ Hz; shape \(theta1_forearm_rad, theta2_upper_arm_rad\)/.test(await page.locator('.mode-info').textContent()), 'mode 2 described');
  const before = Number(await page.locator('canvas.mode-shape').getAttribute('data-frames'));
  await page.waitForFunction((b) => Number(document.querySelector('canvas.mode-shape').dataset.frames) > b + 10, before);
  await screenshot('models-mode-shape');
  // The knee's double pendulum swings too; the chain animates its masses.
  await page.getByLabel('Template').selectOption('knee_double_pendulum');
  await page.getByRole('button', { name: 'Solve' }).click();
  await page.getByText(/^Mode 1: .*theta1_thigh_rad, theta2_calf_rad/).waitFor();
  await page.waitForFunction(() => Number(document.querySelector('canvas.mode-shape')?.dataset.frames ?? 0) > 10);
  await page.getByLabel('Template').selectOption('chain');
  // Every fittable parameter is offered, a list's entries one by one; gravity is not.
  const fitNames = await page.locator('#fit-params input').evaluateAll((els) => els.map((e) => e.value));
  assert(fitNames.includes('stiffnesses_n_m[0]') && fitNames.includes('masses_kg[0]'), `chain entries offered: ${fitNames}`);
  await page.getByLabel('Template').selectOption('knee_double_pendulum');
  const kneeNames = await page.locator('#fit-params input').evaluateAll((els) => els.map((e) => e.value));
  assert(kneeNames.includes('damping_ratio') && !kneeNames.includes('gravity_m_s2'), `knee parameters offered: ${kneeNames}`);
  await page.getByLabel('Template').selectOption('elbow_2dof');
  await page.locator('#measured').getByLabel('Session').selectOption(String(sessionId));
  await page.waitForFunction(() => document.querySelector('#measured [name=output]').options.length > 1);
  await page.getByRole('button', { name: 'FRF over the measured spectrum' }).click();
  await page.locator('#compare-out table').waitFor();
  // A look changes no report; the button saves it there.
  let report = await api('GET', `/sessions/${sessionId}/report?format=json`);
  assert(report.model.available === false, `a look is not reported: ${JSON.stringify(report.model).slice(0, 200)}`);
  await page.getByRole('button', { name: "Save to the session's report" }).click();
  await page.getByText(/^Saved: the session's report shows this comparison/).waitFor();
  report = await api('GET', `/sessions/${sessionId}/report?format=json`);
  assert(report.model.available === true, 'saved, the comparison is reported');
  await screenshot('models');
});

await step('models: the knee template fitted to a demo session converges on the demo knee springs', async () => {
  await go('#/models');
  const demo = (await api('GET', '/sessions?limit=200')).items.find((s) => s.condition === 'pavers');
  const subject = await api('GET', `/subjects/${demo.subject_id}`);
  await page.getByLabel('Template').selectOption('knee_double_pendulum');
  await page.getByLabel('Fill from subject').selectOption(String(subject.id));
  await page.getByRole('button', { name: 'Fill parameters' }).click();
  await page.getByText(/Filled from subject .*thigh_mass_kg/).waitFor();
  await page.locator('input[name=damping_ratio]').fill('0.15');
  await page.locator('#measured').getByLabel('Session').selectOption(String(demo.id));
  await page.waitForFunction(() => document.querySelector('#measured [name=output]').options.length > 2);
  const streams = await api('GET', `/sessions/${demo.id}/streams`);
  await page.locator('#measured').getByLabel('Input stream').selectOption(String(streams.find((s) => s.placement === 'deck').id));
  await page.locator('#measured').getByLabel('Output stream').selectOption(String(streams.find((s) => s.placement === 'knee').id));
  const ticked = await page.locator('#fit-params input:checked').evaluateAll((els) => els.map((e) => e.value));
  assert(ticked.join() === 'thigh_spring_n_m,calf_spring_n_m', `the springs are ticked: ${ticked}`);
  await page.getByRole('button', { name: 'Fit to the measured transmissibility' }).click();
  await page.locator('#compare-out .chart.fitted canvas').waitFor();
  const fit = await page.locator('#compare-out table.kv').textContent();
  assert(/stopped because\s*(gradient small|step small|cost stalled)/.test(fit), `the fit converged: ${fit}`);
  const thigh = Number(fit.match(/thigh_spring_n_m\s*([\d.]+)/)[1]);
  assert(Math.abs(thigh / 1800 - 1) < 0.1, `the demo's thigh springs (1800 N/m) found: ${fit}`);
  await screenshot('models-knee-fit');
});

await step('daily exposure: declared task plus a measured one', async () => {
  await go('#/daily');
  await page.getByLabel('Task 1 vibration value (m/s²)').fill('4');
  await page.getByLabel('Task 1 duration (h)').fill('2');
  await page.getByRole('button', { name: 'Add measured task' }).click();
  await page.getByLabel('Task 2 duration (h)').fill('1');
  await page.getByRole('button', { name: 'Compute the day' }).click();
  const res = page.locator('#daily-result');
  await res.locator('.light').waitFor();
  const text = await res.textContent();
  assert(/A\(8\) \d+\.\d\d m\/s²/.test(text), `daily A(8): ${text}`);
  // More than a day: each field is in range, the API refuses the sum and says why.
  allowed.push([422, '/api/v1/exposure/daily']);
  await page.getByLabel('Task 1 duration (h)').fill('20');
  await page.getByLabel('Task 2 duration (h)').fill('20');
  await page.getByRole('button', { name: 'Compute the day' }).click();
  await page.locator('#daily-error').waitFor({ state: 'visible' });
  const dayErr = await page.locator('#daily-error').textContent();
  assert(/40 h/.test(dayErr) && /field: tasks/.test(dayErr), `error says the day is too long: ${dayErr}`);
  await screenshot('daily-error');
  allowed.length = 0;
  await page.getByLabel('Task 1 duration (h)').fill('2');
  await page.getByLabel('Task 2 duration (h)').fill('1');
  await page.getByRole('button', { name: 'Compute the day' }).click();
  await page.locator('#daily-error').waitFor({ state: 'hidden' });
  await res.locator('.light').waitFor();
  await screenshot('daily');
  // 6 m/s² for 2 h is A(8) 3 m/s² already, over the 2.5 action value: "exceeded", not "0 min".
  await page.getByLabel('Task 1 vibration value (m/s²)').fill('6');
  await page.getByRole('button', { name: 'Compute the day' }).click();
  await res.locator('.time-left-action strong').waitFor();
  const left = await res.locator('.time-left-action').textContent();
  assert(/exceeded/.test(left), `time left before the action value: ${left}`);
  await page.getByLabel('Task 1 vibration value (m/s²)').fill('4');
  // A whole-body day: declared tasks give each axis; the day combines each axis over
  // the tasks, then the highest: z = √((0.3²·4 + 0.7²·4)/8) = 0.54 m/s², not 0.70.
  await page.getByLabel('Kind').selectOption('whole-body');
  await page.getByRole('button', { name: 'Remove task 2' }).click();
  await page.getByRole('button', { name: 'Add declared task' }).click();
  for (const [n, [x, y, z]] of [[1, [0.5, 0.2, 0.3]], [2, [0.2, 0.2, 0.7]]]) {
    await page.getByLabel(`Task ${n} a_w x (m/s², before k)`).fill(String(x));
    await page.getByLabel(`Task ${n} a_w y (m/s², before k)`).fill(String(y));
    await page.getByLabel(`Task ${n} a_w z (m/s², before k)`).fill(String(z));
    await page.getByLabel(`Task ${n} duration (h)`).fill('4');
  }
  await page.getByRole('button', { name: 'Compute the day' }).click();
  await res.locator('table.axes').waitFor();
  const wb = await res.textContent();
  assert(/A\(8\) 0\.54 m\/s²/.test(wb) && /Highest axis\s*z/.test(wb), `whole-body day per axis: ${wb}`);
  await screenshot('daily-whole-body');
});

await step('sensors: register one, run the six-position calibration wizard on a tumble capture', async () => {
  await go('#/sensors');
  await page.getByLabel('Serial or board label').fill(`board-${stamp}`);
  await page.getByRole('button', { name: 'Register sensor' }).click();
  await page.waitForURL(/#\/sensors\/\d+$/);
  const sensorId = Number(/#\/sensors\/(\d+)$/.exec(page.url())[1]);
  await page.getByRole('heading', { name: 'Six-position calibration' }).waitFor();
  // A tumble capture of a sensor with known errors (raw = offset + gain·a, AN-1057).
  const offset = [0.1177, -0.1985, 0.335];
  const gain = [1.0, 1.0121, 0.975];
  await page.getByLabel('Capture').setInputFiles({ name: 'tumble.csv', mimeType: 'text/csv', buffer: Buffer.from(tumbleCsv(offset, gain)) });
  await page.getByRole('button', { name: 'Preview calibration' }).click();
  await page.getByText('Preview: not saved yet.').waitFor();
  const before = await api('GET', `/sensors/${sensorId}`);
  assert(!before.calibration, 'the preview stores nothing');
  await screenshot('sensor-calibration-preview');
  await page.getByRole('button', { name: 'Save calibration' }).click();
  await page.getByText('Saved.').waitFor();
  const stored = (await api('GET', `/sensors/${sensorId}`)).calibration;
  assert(stored?.method === 'six_position', `stored as six_position: ${JSON.stringify(stored)}`);
  for (let k = 0; k < 3; k += 1) {
    assert(Math.abs(stored.offset_m_s2[k] - offset[k]) < 0.01, `offset ${k}: ${stored.offset_m_s2[k]} vs ${offset[k]}`);
    assert(Math.abs(stored.gain[k] - gain[k]) < 0.002, `gain ${k}: ${stored.gain[k]} vs ${gain[k]}`);
  }
  await screenshot('sensor-calibration');
  await go('#/sensors');
  assert(await page.getByRole('link', { name: `board-${stamp}` }).isVisible(), 'sensor listed');
  await screenshot('sensors');
});

/** A six-position capture (CSV, 100 Hz): each axis up and down held 3 s, 1 s turns between. */
function tumbleCsv(offset, gain) {
  const G = 9.80665;
  const rate = 100;
  const poses = [[0, 1], [1, 1], [2, 1], [0, -1], [1, -1], [2, -1]];
  let seed = 42;
  const noise = () => ((seed = (seed * 1103515245 + 12345) % 2147483648) / 2147483648) * 2 - 1;
  const rows = ['t_s,x_m_s2,y_m_s2,z_m_s2'];
  const push = (a) => {
    const t = (rows.length - 1) / rate;
    rows.push([t.toFixed(3), ...a.map((v, k) => (offset[k] + gain[k] * v + 0.03 * noise()).toFixed(5))].join(','));
  };
  const dir = ([axis, sign]) => [0, 1, 2].map((k) => (k === axis ? sign : 0));
  poses.forEach((pose, i) => {
    const g = dir(pose);
    for (let n = 0; n < 3 * rate; n += 1) push(g.map((c) => c * G));
    if (i + 1 < poses.length) {
      const h = dir(poses[i + 1]);
      for (let n = 0; n < rate; n += 1) {
        const f = n / rate;
        const v = g.map((c, k) => (1 - f) * c + f * h[k]);
        const norm = Math.hypot(...v);
        push(v.map((c) => (c / norm) * G));
      }
    }
  });
  return `${rows.join('\n')}\n`;
}

await step('sensor agreement: the Arduino beside a reference, compared; the correction calibrates its sensor', async () => {
  // A pair known by construction: the test reads 1.05 × the reference, 10 ms later.
  const { items } = await api('GET', '/sessions?limit=1');
  const session = await api('POST', '/sessions', { subject_id: items[0].subject_id, activity: 'drill', condition: `side-by-side-${stamp}` });
  const sensor = await api('POST', '/sensors', { model: 'ADXL345', serial: `arduino-${stamp}`, range_g: 16, resolution: 'full_resolution' });
  const tone = (t) => [12, 31.5, 63, 125].reduce((s, f, i) => s + (1 + i) * Math.sin(2 * Math.PI * f * t + i), 0);
  const csv = (gain, delay) => {
    let out = 't_s,x_m_s2,y_m_s2,z_m_s2\n';
    for (let k = 0; k < 20000; k += 1) {
      const t = k / 1000;
      const v = gain * tone(t - delay);
      out += `${t.toFixed(3)},${v.toFixed(5)},${(0.5 * v).toFixed(5)},${(9.81 + 0.8 * v).toFixed(5)}\n`;
    }
    return out;
  };
  const streams = {};
  for (const [label, gain, delay, sensorId] of [['reference', 1, 0, undefined], ['arduino', 1.05, 0.01, sensor.id]]) {
    const s = await api('POST', `/sessions/${session.id}/streams`, { placement: 'elbow', label, sample_rate_hz: 1000, sensor_id: sensorId });
    const r = await page.request.fetch(`${BASE}/api/v1/streams/${s.id}/samples`, { method: 'POST', headers: { 'x-requested-with': 'vibrolab', 'content-type': 'text/csv' }, data: csv(gain, delay) });
    assert(r.ok(), `upload ${label}: ${r.status()} ${await r.text()}`);
    streams[label] = s.id;
  }
  await go(`#/sessions/${session.id}`);
  await page.locator('#agreement-link').click();
  await page.waitForFunction((h) => document.body.dataset.route === h, `#/sessions/${session.id}/agreement`);
  const table = page.locator('#agreement-table');
  await table.waitFor();
  for (const axis of ['x', 'y', 'z']) {
    const cells = await table.locator(`tr[data-axis="${axis}"] td`).allTextContents();
    assert(Math.abs(Number(cells[1]) - 10) <= 1, `${axis}: lag ${cells[1]} ms, want 10`);
    assert(Math.abs(Number(cells[2]) - 1.05) <= 0.01, `${axis}: a_w ratio ${cells[2]}, want 1.050`);
  }
  assert((await page.locator('svg.bland-altman circle').count()) >= 3 * 15, 'the Bland–Altman plot shows every window');
  await page.locator('#band-ratio canvas').first().waitFor();
  await screenshot('sensor-agreement');
  await page.getByRole('button', { name: `Write the correction into sensor #${sensor.id}` }).click();
  await page.getByText(`Sensor #${sensor.id} calibrated (reference_comparison)`).waitFor();
  const stored = (await api('GET', `/sensors/${sensor.id}`)).calibration;
  assert(stored?.method === 'reference_comparison', `stored: ${JSON.stringify(stored)}`);
  for (const g of stored.gain) assert(Math.abs(g - 1.05) < 0.01, `gain ${g}, want 1.05`);

  // The pair's frequency response, kept with the sensor and charted on its page.
  await page.getByRole('button', { name: "Keep as the sensor's frequency response" }).click();
  await page.getByText(`Frequency response kept with sensor #${sensor.id}`).waitFor();
  const kept = await api('GET', `/sensors/${sensor.id}/frequency-response`);
  assert(kept.responses.length === 1, `responses: ${kept.responses.length}`);
  await go(`#/sensors/${sensor.id}`);
  await page.locator('#frequency-response canvas').first().waitFor();
  await screenshot('sensor-frequency-response');
});

await step('meter log: a human-vibration meter\'s logged values beside the Arduino', async () => {
  const { items } = await api('GET', '/sessions?limit=1');
  const session = await api('POST', '/sessions', { subject_id: items[0].subject_id, activity: 'drill', condition: `meter-${stamp}` });
  const arduino = await api('POST', `/sessions/${session.id}/streams`, { placement: 'elbow', label: 'arduino', sample_rate_hz: 1000 });
  let capture = 't_s,x_m_s2,y_m_s2,z_m_s2\n';
  for (let k = 0; k < 20000; k += 1) {
    const t = k / 1000;
    const v = (1 + 0.5 * Math.sin(2 * Math.PI * t / 7)) * Math.sin(2 * Math.PI * 31.5 * t);
    capture += `${t.toFixed(3)},${v.toFixed(5)},0,9.81\n`;
  }
  let r = await page.request.fetch(`${BASE}/api/v1/streams/${arduino.id}/samples`, { method: 'POST', headers: { 'x-requested-with': 'vibrolab', 'content-type': 'text/csv' }, data: capture });
  assert(r.ok(), `upload: ${r.status()} ${await r.text()}`);
  const meter = await api('POST', `/sessions/${session.id}/streams`, { placement: 'elbow', label: 'meter', sample_rate_hz: 1, kind: 'logged_values' });
  // A Romanian Excel's export: `;` and decimal commas, one row a second.
  let log = 'Time;Aw X [m/s2]\n';
  for (let i = 0; i < 15; i += 1) log += `${i};${(0.7 * (1 + 0.5 * Math.sin((2 * Math.PI * (i + 2.5)) / 7))).toFixed(4).replace('.', ',')}\n`;
  r = await page.request.fetch(`${BASE}/api/v1/streams/${meter.id}/logged-values`, { method: 'POST', headers: { 'x-requested-with': 'vibrolab', 'content-type': 'text/csv' }, data: log });
  assert(r.status() === 201, `log: ${r.status()} ${await r.text()}`);
  await go(`#/sessions/${session.id}/agreement`);
  const table = page.locator('#meter-table');
  await table.waitFor();
  const cells = await table.locator('tr[data-axis="x"] td').allTextContents();
  const doc = await api('GET', `/sessions/${session.id}/agreement/logged?test=${arduino.id}&reference=${meter.id}`);
  assert(cells[2] === 'cross-correlation', `aligned by ${cells[2]}`);
  assert(Number(cells[4]) === doc.axes.x.intervals && doc.axes.x.intervals >= 8, `intervals ${cells[4]} vs ${doc.axes.x.intervals}`);
  assert(Math.abs(Number(cells[5]) - doc.axes.x.a_w_ratio) < 0.001, `ratio ${cells[5]} vs ${doc.axes.x.a_w_ratio}`);
  assert((await page.locator('#meter-bland-altman svg circle').count()) === doc.axes.x.intervals, 'a point per interval');
  await screenshot('meter-log');
});

await step('delete a stream and a session from the session page (asked first, audit-logged)', async () => {
  const { items } = await api('GET', '/sessions?limit=1');
  const session = await api('POST', '/sessions', { subject_id: items[0].subject_id, activity: 'drill', condition: `to-delete-${stamp}` });
  const stream = await api('POST', `/sessions/${session.id}/streams`, { placement: 'wrist', sample_rate_hz: 400 });
  await api('POST', `/sessions/${session.id}/streams`, { placement: 'elbow', sample_rate_hz: 400 });
  await go(`#/sessions/${session.id}`);
  page.once('dialog', (d) => d.dismiss());
  await page.getByRole('button', { name: `Delete stream #${stream.id}` }).click();
  assert((await api('GET', `/sessions/${session.id}/streams`)).length === 2, 'dismissed: nothing deleted');
  page.once('dialog', (d) => d.accept());
  await page.getByRole('button', { name: `Delete stream #${stream.id}` }).click();
  await page.locator(`#stream-${stream.id}-title`).waitFor({ state: 'detached' });
  assert((await api('GET', `/sessions/${session.id}/streams`)).length === 1, 'the stream is deleted');
  page.once('dialog', (d) => d.accept());
  await page.getByRole('button', { name: 'Delete session' }).click();
  await page.waitForFunction(() => document.body.dataset.route === '#/sessions');
  const r = await page.request.fetch(`${BASE}/api/v1/sessions/${session.id}`);
  assert(r.status() === 404, `the session is gone: ${r.status()}`);
});

await step('users: an admin creates an account and changes its role; its owner changes their password', async () => {
  await go('#/users');
  const name = `student-${stamp}`;
  const form = page.locator('#new-user');
  await form.getByLabel('Username').fill(name);
  await form.getByLabel('Password').fill('first-password-123');
  await form.getByLabel('Role').selectOption('student');
  await form.getByRole('button', { name: 'Create user' }).click();
  await page.getByRole('cell', { name, exact: true }).waitFor();
  await page.getByLabel(`Role of ${name}`).selectOption('researcher');
  await page.getByText('Role changed.').waitFor();
  const users = await api('GET', '/users?limit=500');
  assert((users.items ?? users).find((u) => u.username === name)?.role === 'researcher', 'the role is stored');
  await screenshot('users');
  // The new user, in a browser of their own, changes their password on the same page.
  const own = await browser.newContext({ viewport: { width: 1366, height: 900 } });
  const theirs = await own.newPage();
  theirs.on('pageerror', (e) => problems.push(`users page: ${e.message}`));
  await theirs.goto(BASE);
  await theirs.getByLabel('Username').fill(name);
  await theirs.getByLabel('Password').fill('first-password-123');
  await theirs.getByRole('button', { name: 'Sign in' }).click();
  await theirs.locator('nav#nav').waitFor({ state: 'visible' });
  await theirs.goto(`${BASE}/#/users`);
  await theirs.getByLabel('New password').fill('second-password-456');
  await theirs.getByLabel('Again').fill('second-password-456');
  await theirs.getByRole('button', { name: 'Change my password' }).click();
  await theirs.getByText('Password changed.').waitFor();
  assert((await theirs.locator('#users').count()) === 0, 'a non-admin sees no user list');
  await own.close();
  const login = await fetch(`${BASE}/api/v1/auth/login`, { method: 'POST', headers: { 'content-type': 'application/json', 'x-requested-with': 'vibrolab' }, body: JSON.stringify({ username: name, password: 'second-password-456' }) });
  assert(login.ok, `the new password signs in: ${login.status}`);
  page.once('dialog', (d) => d.accept());
  await page.getByRole('button', { name: `Remove ${name}` }).click();
  await page.getByRole('cell', { name, exact: true }).waitFor({ state: 'detached' });
});

await step('API tokens: create (secret shown once) and revoke', async () => {
  await go('#/tokens');
  await page.getByLabel('Label').fill(`notebook ${stamp}`);
  await page.getByRole('button', { name: 'Create token' }).click();
  const secret = await page.locator('#secret').textContent();
  assert(secret.length >= 20, 'secret shown');
  const me = await fetch(`${BASE}/api/v1/me`, { headers: { authorization: `Bearer ${secret}` } });
  assert(me.ok, 'the shown token authenticates');
  await screenshot('tokens');
  await page.getByRole('button', { name: `Revoke notebook ${stamp}` }).click();
  await page.getByRole('cell', { name: /revoked/ }).first().waitFor();
});

await step('PDF report download', async () => {
  await go(`#/sessions/${sessionId}`);
  const [download] = await Promise.all([page.waitForEvent('download'), page.locator('#report-pdf').click()]);
  const file = join(ARTIFACTS, `session-${sessionId}.pdf`);
  await download.saveAs(file);
  const head = readFileSync(file).subarray(0, 5).toString('latin1');
  assert(head === '%PDF-', `the report is a PDF (starts ${JSON.stringify(head)})`);
  // Fetched by the page (which shows its progress meanwhile), then saved.
  await page.locator('#report-status', { hasText: 'report saved' }).waitFor({ timeout: 10_000 });
  console.log(`     report ${file}`);
});

await step("study comparison: the demo study's sessions side by side, grouped, charted, as CSV", async () => {
  const demoStudy = (await api('GET', '/studies')).items.find((s) => /Thesis demo/.test(s.name));
  await go(`#/studies/${demoStudy.id}`);
  await page.getByRole('link', { name: 'Comparison' }).click();
  await page.waitForFunction(() => /streams? in \d+ groups?/.test(document.getElementById('comparison-status')?.textContent ?? ''));
  await page.locator('.chart.groups canvas').waitFor();
  // Where exposure is measured, by activity, condition and placement: the drill's
  // handle empty is every subject's.
  const row = page.locator('table.groups tbody tr', { hasText: 'empty_elbow_90' }).filter({ hasText: 'handle' }).first();
  const cells = await row.locator('td').allTextContents();
  assert(cells[0] === 'drill' && cells[3] === '4' && cells[4] === '4', `handle, empty: 4 rows of 4 subjects: ${cells}`);
  // Grouped by subject instead.
  await page.getByLabel('subject code').check();
  for (const c of ['activity', 'condition', 'placement']) await page.getByLabel(c, { exact: true }).uncheck();
  await page.getByRole('button', { name: 'Compare' }).click();
  await page.waitForFunction(() => /in 4 groups/.test(document.getElementById('comparison-status').textContent));
  const csv = await page.locator('#comparison-csv').getAttribute('href');
  assert(/format=csv/.test(csv) && /group_by=subject_code/.test(csv), `CSV link: ${csv}`);
  await screenshot('study-comparison');
});

await step("the demo's scooter session (a standing rider's deck) opens as whole-body, and its PDF says so", async () => {
  const scooter = (await api('GET', '/sessions?limit=200')).items.find((s) => s.condition === 'pavers');
  await go(`#/sessions/${scooter.id}`);
  const [deck, knee] = [0, 1].map((i) => page.locator('section.stream .exposure').nth(i));
  await deck.getByText('Exposure (whole-body)').waitFor();
  await knee.getByText('Transmitted vibration (whole-body)').waitFor();
  const [download] = await Promise.all([page.waitForEvent('download'), page.locator('#report-pdf').click()]);
  const file = join(ARTIFACTS, `session-${scooter.id}-scooter.pdf`);
  await download.saveAs(file);
  // The PDF's own text, as poppler reads it.
  const text = execFileSync('pdftotext', ['-layout', file, '-']).toString();
  assert(/Whole-body vibration exposure report/.test(text), `the PDF's title: ${text.slice(0, 300)}`);
  assert(!/Hand-arm vibration exposure report/.test(text), 'not a hand-arm report');
  await screenshot('session-scooter-whole-body');
});

await step('tablet viewport: the session view reflows without horizontal scrolling', async () => {
  await page.setViewportSize({ width: 820, height: 1180 });
  await go(`#/sessions/${sessionId}`);
  await page.locator('section.stream .exposure .light').first().waitFor();
  await page.locator('section.stream .psd canvas').first().waitFor();
  const overflow = await page.evaluate(() => document.documentElement.scrollWidth - document.documentElement.clientWidth);
  assert(overflow <= 0, `no horizontal overflow (${overflow} px)`);
  await screenshot('session-tablet');
  await page.setViewportSize({ width: 1366, height: 900 });
});

await step('phone viewport (390 px): no page scrolls sideways; the navigation folds behind a menu button', async () => {
  await page.setViewportSize({ width: 390, height: 844 });
  const wide = [];
  const comparisonOf = (await api('GET', '/studies')).items.find((s) => /Thesis demo/.test(s.name)).id;
  for (const route of ['#/sessions', `#/sessions/${sessionId}`, `#/sessions/${sessionId}/upload`, '#/studies', `#/studies/${comparisonOf}/comparison`, '#/subjects', '#/sensors', '#/models', '#/daily', '#/tokens']) {
    await go(route);
    await page.waitForTimeout(300);
    const overflow = await page.evaluate(() => {
      const width = document.documentElement.clientWidth;
      const over = document.documentElement.scrollWidth - width;
      // Name the outermost element that runs past the edge, for the message.
      const culprit = [...document.querySelectorAll('main *')].find((e) => e.getBoundingClientRect().right > width + 1 && !e.parentElement.closest('table, .table-scroll, pre'));
      return over > 0 ? `${over} px (${culprit ? `${culprit.tagName.toLowerCase()}${culprit.id ? `#${culprit.id}` : ''}.${culprit.className}` : '?'})` : '';
    });
    if (overflow) wide.push(`${route}: ${overflow}`);
  }
  try {
    assert(wide.length === 0, `pages wider than the phone: ${wide.join(', ')}`);
    const nav = page.locator('#nav');
    assert(!(await nav.isVisible()), 'the navigation is folded');
    await page.getByRole('button', { name: 'Menu' }).click();
    await page.getByRole('link', { name: 'Daily exposure' }).click();
    await page.waitForFunction(() => document.body.dataset.route === '#/daily');
    assert(!(await nav.isVisible()), 'a choice folds the navigation again');
    await screenshot('phone-daily');
  } finally {
    await page.setViewportSize({ width: 1366, height: 900 });
  }
});

await step('sign out returns to the sign-in page', async () => {
  allowed.push([401, '/api/v1/me']);
  await go('#/sessions');
  // Once the list has its A(8) column (a request still out at sign-out would be a 401).
  await page.waitForFunction(() => document.querySelectorAll('td.a8 .pending').length === 0);
  await page.getByRole('button', { name: 'Sign out' }).click();
  await page.getByRole('heading', { name: 'Sign in' }).waitFor();
  allowed.length = 0;
});

await step('no console errors and no page errors', async () => {
  assert(problems.length === 0, problems.join('\n'));
});

await browser.close();
writeFileSync(join(ARTIFACTS, 'result.txt'), `${passed} passed, ${failed} failed\n`);
console.log(`browser: ${passed} passed, ${failed} failed`);
process.exit(failed ? 1 : 0);
