// Browser test of `kr210ctl view`: Debian's chromium, headless, loads the replay page that
// kr210ctl serves on 127.0.0.1 (and the file it writes with --out), and the checks read what a
// person would see: screenshot pixels of the arm where the arm must be (with a negative control
// that hides it), the drawn gripper against the kinematics module's FK, and the cylinder in the
// bin after scrubbing to the end.
//
// Run by tools/browser-test, which makes the inputs. Environment:
//   KR210CTL          the kr210ctl executable
//   KR210_VIEWER_PAGE the bundled page (build/viewer/viewer.html)
//   KR210_TEST_DIR    folder with syn.csv and syn.json (kr210_synth_telemetry), and optionally
//                     real.csv from `kr210ctl pick-place --backend sim` when that run succeeded,
//                     failed.csv from one with --remove-object-at, all.csv from --all
//   CHROMIUM          the browser (default /usr/bin/chromium)
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn, spawnSync } from 'node:child_process';
import { existsSync, mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { createRequire } from 'node:module';
import { countPixels, decodePng } from './png.mjs';

const require = createRequire(import.meta.url);
const here = new URL('.', import.meta.url).pathname;
const { chromium } = require(join(here, '..', '..', 'tools', 'viewer', 'node_modules', 'playwright-core'));

const kr210ctl = process.env.KR210CTL;
const pagePath = process.env.KR210_VIEWER_PAGE;
const dir = process.env.KR210_TEST_DIR;
const browserPath = process.env.CHROMIUM || '/usr/bin/chromium';
assert.ok(kr210ctl && pagePath && dir, 'set KR210CTL, KR210_VIEWER_PAGE and KR210_TEST_DIR');
const expected = JSON.parse(readFileSync(join(dir, 'syn.json'), 'utf8'));

// The arm is KUKA orange (hue 30 deg); nothing else in the scene has that hue and saturation.
const isArm = (h, s, v) => h >= 15 && h <= 45 && s > 0.55 && v > 0.25;
// The cylinder is saturated blue; the shelf's blue-grey is far less saturated.
const isCylinder = (h, s, v) => h >= 205 && h <= 240 && s > 0.55 && v > 0.3;

let context;
let userDataDir;
let server;
let serverUrl;
let serverExit;

function startServer(csv) {
  const child = spawn(kr210ctl, ['view', csv, '--port', '0', '--page', pagePath], {
    stdio: ['ignore', 'pipe', 'pipe'],
  });
  const exited = new Promise((resolve) => child.on('exit', (code, signal) => resolve({ code, signal })));
  const url = new Promise((resolve, reject) => {
    let out = '';
    child.stdout.on('data', (chunk) => {
      out += chunk;
      const m = out.match(/http:\/\/127\.0\.0\.1:(\d+)\//);
      if (m) resolve(m[0]);
    });
    child.stderr.on('data', (chunk) => process.stderr.write(chunk));
    exited.then((e) => reject(new Error(`kr210ctl view exited early: ${JSON.stringify(e)} ${out}`)));
    setTimeout(() => reject(new Error('kr210ctl view printed no URL within 20 s')), 20000);
  });
  return { child, url, exited };
}

before(async () => {
  userDataDir = mkdtempSync(join(tmpdir(), 'kr210-chromium-'));
  // A fresh profile each run (playwright passes it as --user-data-dir).
  context = await chromium.launchPersistentContext(userDataDir, {
    executablePath: browserPath,
    headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
    viewport: { width: 1200, height: 760 },
    deviceScaleFactor: 1,
  });
  server = startServer(join(dir, 'syn.csv'));
  serverUrl = await server.url;
  serverExit = server.exited;
});

after(async () => {
  if (context) await context.close();
  if (server && server.child.exitCode === null) server.child.kill('SIGKILL');
  if (userDataDir) rmSync(userDataDir, { recursive: true, force: true });
});

/** Opens the page at `url` and waits until the replay is ready; records every request. */
async function open(url) {
  const page = await context.newPage();
  const requests = [];
  const errors = [];
  page.on('request', (r) => requests.push(r.url()));
  page.on('pageerror', (e) => errors.push(e.message));
  page.on('console', (m) => {
    if (m.type() === 'error') errors.push(m.text());
  });
  await page.goto(url);
  await page.waitForFunction(() => window.kr210 && window.kr210.ready, null, { timeout: 20000 });
  return { page, requests, errors };
}

async function shot(page, name) {
  const buffer = await page.screenshot({ path: join(dir, `${name}.png`) });
  return decodePng(buffer);
}

async function canvasRect(page) {
  return page.evaluate(() => {
    const r = document.querySelector('#view canvas').getBoundingClientRect();
    return [r.left, r.top, r.right, r.bottom];
  });
}

/** Screen rectangle around the arm: the projections of the base, shoulder and FK gripper. */
async function armRegion(page, gripper) {
  const points = [[0, 0, 0], [0, 0, 0.75], [0.35, 0, 0.75], gripper];
  const xy = await page.evaluate((ps) => ps.map((p) => window.kr210.project(p)), points);
  const xs = xy.map((p) => p[0]);
  const ys = xy.map((p) => p[1]);
  const pad = 60;
  return [Math.min(...xs) - pad, Math.min(...ys) - pad, Math.max(...xs) + pad, Math.max(...ys) + pad];
}

function sampleAt(t) {
  return expected.samples.reduce((best, s) => (Math.abs(s.t - t) < Math.abs(best.t - t) ? s : best));
}

test('the served page loads on loopback and fetches nothing else', async () => {
  assert.match(serverUrl, /^http:\/\/127\.0\.0\.1:\d+\/$/);
  const { page, requests, errors } = await open(`${serverUrl}?t=0`);
  assert.deepEqual(errors, []);
  const others = requests.filter((u) => u !== `${serverUrl}?t=0` && !u.startsWith('data:'));
  assert.deepEqual(others, [], 'the page must load nothing but itself');
  const state = await page.evaluate(() => window.kr210.state());
  assert.equal(state.phaseName, 'idle');
  assert.ok(Math.abs((await page.evaluate(() => window.kr210.duration)) - expected.duration) < 1e-6);
  await page.close();
  // Without ?t= the page opens on the outcome: the end of the file.
  const plain = await open(serverUrl);
  const end = await plain.page.evaluate(() => window.kr210.state());
  assert.ok(Math.abs(end.time - expected.duration) < 1e-6, `opened at ${end.time} s`);
  assert.equal(end.phaseName, 'done');
  await plain.page.close();
});

test('the server answers only the page: other paths are 404, other methods 405', async () => {
  const missing = await fetch(new URL('/secret', serverUrl));
  assert.equal(missing.status, 404);
  const post = await fetch(serverUrl, { method: 'POST', body: 'x' });
  assert.equal(post.status, 405);
  const page = await fetch(serverUrl);
  assert.equal(page.status, 200);
  assert.match(await page.text(), /id="kr210-data"/);
});

test('the arm is drawn where it stands (and not when hidden: negative control)', async () => {
  const home = expected.samples[0];
  const shown = await open(`${serverUrl}?t=${home.t}`);
  const region = await armRegion(shown.page, home.gripper);
  const canvas = await canvasRect(shown.page);
  const withArm = await shot(shown.page, 'arm');
  const inRegion = countPixels(withArm, region, isArm);
  const everywhere = countPixels(withArm, canvas, isArm);
  await shown.page.close();

  const hidden = await open(`${serverUrl}?t=${home.t}&hideArm=1`);
  assert.equal((await hidden.page.evaluate(() => window.kr210.state())).armVisible, false);
  const withoutArm = await shot(hidden.page, 'arm-hidden');
  const hiddenCount = countPixels(withoutArm, canvas, isArm).count;
  await hidden.page.close();

  console.log(`arm pixels: ${inRegion.count} in its region, ${everywhere.count} in the canvas, ` +
    `${hiddenCount} with the arm hidden`);
  assert.ok(inRegion.count > 3000, `too few arm pixels where the arm stands: ${inRegion.count}`);
  assert.ok(inRegion.count >= 0.97 * everywhere.count, 'arm pixels outside the arm region');
  // The axes helper's x axis runs from red to orange: a few dozen orange pixels near the origin.
  assert.ok(hiddenCount < 150, `arm-coloured pixels with the arm hidden: ${hiddenCount}`);
});

test('the drawn arm follows the telemetry: gripper matches the kinematics FK', async () => {
  const { page } = await open(serverUrl);
  let worst = 0;
  for (const s of expected.samples) {
    const state = await page.evaluate((t) => {
      window.kr210.seek(t);
      return window.kr210.state();
    }, s.t);
    for (let k = 0; k < 6; ++k) assert.ok(Math.abs(state.q[k] - s.q[k]) < 1e-4, `q${k + 1} at ${s.t}`);
    const d = Math.hypot(...state.gripper.map((v, k) => v - s.gripper[k]));
    worst = Math.max(worst, d);
    assert.ok(d < 0.002, `drawn gripper ${state.gripper} vs FK ${s.gripper} at t=${s.t}: ${d} m`);
  }
  console.log(`gripper: drawn vs FK within ${(worst * 1000).toFixed(3)} mm over ${expected.samples.length} samples`);
  // And on the screen: the arm's pixels move when joint 1 has turned the arm towards the bin.
  const before = countPixels(await shot(page, 'arm-start'), await canvasRect(page), isArm);
  const turned = expected.samples.reduce((a, b) => (Math.abs(b.q[0]) > Math.abs(a.q[0]) ? b : a));
  await page.evaluate((t) => window.kr210.seek(t), turned.t);
  const after = countPixels(await shot(page, 'arm-turned'), await canvasRect(page), isArm);
  const moved = Math.hypot(after.centroid[0] - before.centroid[0], after.centroid[1] - before.centroid[1]);
  assert.ok(moved > 40, `arm centroid moved only ${moved.toFixed(1)} px when q1 = ${turned.q[0]}`);
  await page.close();
});

/** Screen rectangle of the bin's inside: the projections of its inner cylinder's bounding box. */
async function binRegion(page, bin) {
  const corners = [];
  for (const dx of [-1, 1]) for (const dy of [-1, 1]) for (const z of [bin.bottom_z, bin.bottom_z + bin.height]) {
    corners.push([bin.center[0] + dx * bin.inner_radius, bin.center[1] + dy * bin.inner_radius, z]);
  }
  const xy = await page.evaluate((ps) => ps.map((p) => window.kr210.project(p)), corners);
  const xs = xy.map((p) => p[0]);
  const ys = xy.map((p) => p[1]);
  return [Math.min(...xs), Math.min(...ys), Math.max(...xs), Math.max(...ys)];
}

for (const view of ['front', 'top']) test(`scrubbing to the end shows the cylinder in the bin (${view} view)`, async () => {
  // The default camera is the front one: the cylinder must show there, through the bin's walls.
  const { page } = await open(view === 'front' ? `${serverUrl}?t=0` : `${serverUrl}?t=0&view=top`);
  const bin = expected.bin;
  const start = countPixels(await shot(page, `${view}-start`), await binRegion(page, bin), isCylinder);
  // Scrub like a user: focus the slider and press End.
  await page.focus('#scrub');
  await page.keyboard.press('End');
  const state = await page.evaluate(() => window.kr210.state());
  assert.ok(Math.abs(state.time - expected.duration) < 1e-6, `at ${state.time} s after End`);
  assert.equal(await page.textContent('#phase'), 'done');
  const [x, y, z] = state.cylinder;
  const r = Math.hypot(x - bin.center[0], y - bin.center[1]);
  assert.ok(r < bin.inner_radius, `cylinder ${r} m from the bin axis`);
  assert.ok(z > bin.bottom_z && z < bin.bottom_z + bin.height, `cylinder at z ${z}`);
  const d = Math.hypot(...state.cylinder.map((v, k) => v - expected.final_object[k]));
  assert.ok(d < 0.005, `drawn cylinder ${state.cylinder} vs telemetry ${expected.final_object}`);
  assert.equal(await page.textContent('#obj-x'), x.toFixed(3));
  const end = countPixels(await shot(page, `${view}-end`), await binRegion(page, bin), isCylinder);
  console.log(`${view} view: cylinder pixels inside the bin outline: ${start.count} at the start, ${end.count} at the end`);
  assert.ok(start.count < 20, 'cylinder pixels in the bin before the run');
  // The far-off front camera sees the small cylinder through the bin's wall: fewer pixels.
  const least = view === 'front' ? 60 : 100;
  assert.ok(end.count > least, `too few cylinder pixels in the bin at the end: ${end.count}`);
  await page.close();
});

test('play runs the replay forward at the chosen speed, pause stops it', async () => {
  const { page } = await open(`${serverUrl}?t=0`);
  // 2x: the pause click must land before the replay's end, also on a loaded machine.
  await page.selectOption('#speed', '2');
  await page.click('#play');
  await page.waitForFunction(() => window.kr210.state().time > 1.0, null, { timeout: 10000 });
  await page.click('#play');
  const paused = await page.evaluate(() => window.kr210.state());
  assert.equal(paused.playing, false);
  assert.notEqual(paused.phaseName, 'idle');
  await page.waitForTimeout(300);
  const later = await page.evaluate(() => window.kr210.state());
  assert.equal(later.time, paused.time);
  const shownDeg = Number(await page.textContent('#q-1'));
  assert.ok(Math.abs(shownDeg - (paused.q[0] * 180) / Math.PI) < 0.051, 'joint table shows q1');
  await page.close();
});

test('--out writes one self-contained file that replays the same run', async () => {
  const out = join(dir, 'syn.html');
  const r = spawnSync(kr210ctl, ['view', join(dir, 'syn.csv'), '--out', out, '--page', pagePath]);
  assert.equal(r.status, 0, String(r.stderr));
  const { page, requests, errors } = await open(`file://${out}`);
  assert.deepEqual(errors, []);
  assert.deepEqual(requests.filter((u) => u !== `file://${out}`), []);
  const image = await shot(page, 'file');
  assert.ok(countPixels(image, await canvasRect(page), isArm).count > 3000);
  await page.close();
});

test('a real simulated pick-and-place ends with the cylinder in the bin', { skip: !existsSync(join(dir, 'real.csv')) && 'no real run (kr210ctl pick-place --backend sim not available or failed)' }, async () => {
  const real = startServer(join(dir, 'real.csv'));
  try {
    const { page, errors } = await open(await real.url);
    assert.deepEqual(errors, []);
    await page.focus('#scrub');
    await page.keyboard.press('End');
    const state = await page.evaluate(() => window.kr210.state());
    const bin = state.bin;
    const [x, y, z] = state.cylinder;
    console.log(`real run: ${state.time.toFixed(2)} s, phase ${state.phaseName}, cylinder (${x.toFixed(3)}, ${y.toFixed(3)}, ${z.toFixed(3)})`);
    assert.ok(Math.hypot(x - bin.center[0], y - bin.center[1]) < bin.inner_radius);
    assert.ok(z > bin.center[2] && z < bin.center[2] + bin.height);
    await shot(page, 'real-end');
    await page.close();
  } finally {
    real.child.kill('SIGINT');
    await real.exited;
  }
});

/** Serves `csv`, opens it (at its end, the default) and hands the page to `check`. */
async function withServed(csv, check) {
  const served = startServer(csv);
  try {
    const { page, errors } = await open(await served.url);
    assert.deepEqual(errors, []);
    await check(page);
    await page.close();
  } finally {
    served.child.kill('SIGINT');
    await served.exited;
  }
}

/** Pixels of the result banner that are its red (failed) or green (placed) background. */
async function bannerPixels(page, name) {
  const box = await page.evaluate(() => {
    const r = document.getElementById('result').getBoundingClientRect();
    return [r.left, r.top, r.right, r.bottom];
  });
  const image = await shot(page, name);
  return {
    red: countPixels(image, box, (h, s, v) => (h < 10 || h > 350) && s > 0.6 && v > 0.5).count,
    green: countPixels(image, box, (h, s, v) => h > 120 && h < 160 && s > 0.6 && v > 0.35).count,
  };
}

const failedCsv = join(dir, 'failed.csv');
test('a failed run ends showing its reason, not a bare phase', { skip: !existsSync(failedCsv) && 'no failed.csv' }, async () => {
  const runs = JSON.parse(readFileSync(join(dir, 'failed.runs.json'), 'utf8')).runs;
  assert.equal(runs.length, 1);
  assert.equal(runs[0].result, 'failed');
  assert.ok(runs[0].reason, 'the sidecar has the reason');
  await withServed(failedCsv, async (page) => {
    const state = await page.evaluate(() => window.kr210.state());
    assert.ok(Math.abs(state.time - (await page.evaluate(() => window.kr210.duration))) < 1e-6);
    const banner = await page.textContent('#result');
    console.log(`failed run: phase ${state.phaseName}, banner "${banner}"`);
    assert.match(banner, /^run 1 of 1: FAILED/);
    assert.ok(banner.includes(runs[0].reason), `banner "${banner}" lacks "${runs[0].reason}"`);
    const px = await bannerPixels(page, 'failed-end');
    assert.ok(px.red > 500 && px.green < 20, `banner pixels: ${JSON.stringify(px)}`);
  });
});

const allCsv = join(dir, 'all.csv');
test('a file of several runs marks each run and its result', { skip: !existsSync(allCsv) && 'no all.csv' }, async () => {
  const runs = JSON.parse(readFileSync(join(dir, 'all.runs.json'), 'utf8')).runs;
  assert.ok(runs.length > 1);
  await withServed(allCsv, async (page) => {
    const marks = await page.$$eval('#runbar .run', (els) => els.map((e) => ({
      text: e.textContent, good: e.classList.contains('good'), width: e.getBoundingClientRect().width })));
    assert.equal(marks.length, runs.length);
    marks.forEach((m, k) => {
      assert.equal(m.text, String(k + 1));
      assert.equal(m.good, runs[k].result === 'placed');
      assert.ok(m.width > 5, `run ${k + 1} mark ${m.width} px wide`);
    });
    const items = await page.$$eval('#runs li', (els) => els.map((e) => e.textContent));
    assert.equal(items.length, runs.length);
    // A click on a run's mark shows that run's end and its result.
    const k = Math.min(2, runs.length - 1);
    await page.click(`#runbar .run:nth-child(${k + 1})`);
    const state = await page.evaluate(() => window.kr210.state());
    assert.equal(state.run, runs[k].run);
    // state.time counts from the file's first row, the first run's start.
    const want = runs[k].t_end_s - runs[0].t_start_s;
    assert.ok(Math.abs(state.time - want) < 0.05, `at ${state.time} s; run ${runs[k].run} ends at ${want} s`);
    assert.match(await page.textContent('#result'), new RegExp(`^run ${runs[k].run} of ${runs.length}: `));
    // At that run's end its cylinder lies in the bin (not blended towards the next run's spawn).
    const [x, y] = state.cylinder;
    assert.ok(Math.hypot(x - state.bin.center[0], y - state.bin.center[1]) < state.bin.inner_radius,
      `cylinder at (${x}, ${y}) at the end of run ${runs[k].run}`);
    await shot(page, 'all-run3');
  });
});

test('Ctrl-C stops the server cleanly', async () => {
  server.child.kill('SIGINT');
  const timeout = new Promise((resolve) => setTimeout(() => resolve('timeout'), 5000));
  const result = await Promise.race([serverExit, timeout]);
  assert.deepEqual(result, { code: 0, signal: null });
});
