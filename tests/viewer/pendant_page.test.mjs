// Page-level checks of the pendant in Debian's chromium, headless, against a stand-in server
// (fake_serve.mjs) that records what the page sends and when: the dead-man's renewals as the
// browser really times them, the stop on release, on focus loss and on a dropped stream, a refused
// jog, the fault box and its acknowledge, a pick-place target clicked in the view. The end-to-end
// test against `kr210ctl serve --backend sim` is pendant.test.mjs.
//
// Run by tools/browser-test. Environment: KR210CTL (to make the model geometry with
// `kr210ctl view --out`), KR210_PENDANT_PAGE (build/viewer/pendant/index.html), KR210_TEST_DIR
// (syn.csv from kr210_synth_telemetry; screenshots go there), CHROMIUM.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawnSync } from 'node:child_process';
import { mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { createRequire } from 'node:module';
import { startFakeServe } from './fake_serve.mjs';

const require = createRequire(import.meta.url);
const here = new URL('.', import.meta.url).pathname;
const { chromium } = require(join(here, '..', '..', 'tools', 'viewer', 'node_modules', 'playwright-core'));

const kr210ctl = process.env.KR210CTL;
const pagePath = process.env.KR210_PENDANT_PAGE;
const dir = process.env.KR210_TEST_DIR;
const browserPath = process.env.CHROMIUM || '/usr/bin/chromium';
assert.ok(kr210ctl && pagePath && dir, 'set KR210CTL, KR210_PENDANT_PAGE and KR210_TEST_DIR');

let browser;
let fake;
let tmp;

/** The robot and scene geometry, taken from the data `kr210ctl view` embeds in a replay page. */
function modelFromView() {
  const out = join(tmp, 'view.html');
  const r = spawnSync(kr210ctl, ['view', join(dir, 'syn.csv'), '--out', out], { encoding: 'utf8' });
  assert.equal(r.status, 0, r.stderr);
  const html = readFileSync(out, 'utf8');
  const m = html.match(/<script id="kr210-data" type="application\/json">([\s\S]*?)<\/script>/);
  assert.ok(m, 'the replay page carries its data');
  const data = JSON.parse(m[1]);
  return { api: 1, robot: data.robot, scene: data.scene, phases: data.phases };
}

before(async () => {
  tmp = mkdtempSync(join(tmpdir(), 'kr210-pendant-'));
  fake = await startFakeServe({ pagePath, model: modelFromView() });
  browser = await chromium.launch({
    executablePath: browserPath,
    headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
});

after(async () => {
  if (browser) await browser.close();
  if (fake) await fake.close();
  if (tmp) rmSync(tmp, { recursive: true, force: true });
});

async function open() {
  const page = await browser.newPage({ viewport: { width: 1200, height: 800 }, deviceScaleFactor: 1 });
  const errors = [];
  const urls = [];
  page.on('pageerror', (e) => errors.push(e.message));
  page.on('console', (m) => {
    if (m.type() === 'error') errors.push(m.text());
  });
  page.on('request', (r) => urls.push(r.url()));
  await page.goto(fake.url);
  await page.waitForFunction(() => window.pendant && window.pendant.ready, null, { timeout: 60000 });
  return { page, errors, urls };
}

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const since = (t0) => fake.requests.filter((r) => r.t >= t0);
const jogs = (rs) => rs.filter((r) => r.path === 'jog');

/** Holds the mouse on the button with `id` for `ms`; returns the requests during and after. */
async function hold(page, id, ms, after = 400) {
  const box = await page.locator(`#${id}`).boundingBox();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  const t0 = performance.now();
  await page.mouse.down();
  await sleep(ms);
  const tUp = performance.now();
  await page.mouse.up();
  await sleep(after);
  return { t0, tUp, requests: since(t0) };
}

test('the pendant loads from the server, draws the arm and goes live on the stream', async () => {
  const { page, errors, urls } = await open();
  const s = await page.evaluate(() => window.pendant.state());
  assert.equal(s.connection, 'live');
  assert.ok(s.messages > 0);
  assert.equal(await page.locator('#conn').textContent(), 'live');
  // The drawn joints are the streamed ones (read back from the scene graph).
  for (let k = 0; k < 6; ++k) assert.ok(Math.abs(s.drawn[k] - s.status.joints.position[k]) < 1e-6, `joint ${k + 1}`);
  const foreign = urls.filter((u) => !u.startsWith(fake.url) && !u.startsWith(fake.url.replace('http', 'ws')));
  assert.deepEqual(foreign, [], 'the page talks only to its server');
  assert.deepEqual(errors, []);
  await page.close();
});

test('a held jog button is renewed while held and stops with one stop on release', async () => {
  const { page, errors } = await open();
  await page.click('#enable');
  await page.waitForFunction(() => window.pendant.state().status.enabled);
  const q0 = (await page.evaluate(() => window.pendant.state())).status.joints.position[1];
  const { tUp, requests } = await hold(page, 'jog-2-plus', 1200);
  const during = jogs(requests).filter((r) => r.t < tUp);
  // The renewal period itself (RENEW_MS < 200 ms) is checked with a fake clock in
  // pendant_model.test.mjs; on this shared machine the arrival gaps swing with the load, so they
  // are reported here, and only renewals as such are required.
  const gaps = during.slice(1).map((r, i) => r.t - during[i].t);
  console.log(`pendant: ${during.length} jog requests in 1.2 s held; arrival gaps ${gaps.map((g) => g.toFixed(0)).join(' ')} ms`);
  assert.ok(during.length >= 3, `${during.length} jog requests in 1.2 s: not renewed`);
  for (const r of during) assert.deepEqual(r.body, { mode: 'joint', axis: 1, speed: 20 });
  const afterUp = jogs(requests).filter((r) => r.t >= tUp);
  assert.deepEqual(afterUp.map((r) => r.body), [{ mode: 'stop' }], 'one stop and nothing more after release');
  const s = await page.evaluate(() => window.pendant.state());
  assert.equal(s.jogActive, false);
  assert.ok(s.status.joints.position[1] > q0 + 0.005, `joint 2 moved ${s.status.joints.position[1] - q0} rad`);
  assert.ok(Math.abs(s.drawn[1] - s.status.joints.position[1]) < 1e-6, 'the view shows the streamed joint');
  assert.deepEqual(errors, []);
  await page.close();
});

test('losing focus or the stream while holding stops the jog', async () => {
  const { page } = await open();
  await page.click('#enable');
  const box = await page.locator('#jog-3-minus').boundingBox();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  let t0 = performance.now();
  await page.mouse.down();
  await sleep(300);
  await page.evaluate(() => window.dispatchEvent(new Event('blur')));
  const tBlur = performance.now();
  await sleep(400);
  let rs = jogs(since(t0));
  assert.ok(rs.filter((r) => r.t < tBlur).length >= 1);
  // The stop comes last (one request at a time), and nothing follows it.
  assert.deepEqual(rs.at(-1).body, { mode: 'stop' });
  assert.equal(rs.filter((r) => r.body.mode === 'stop').length, 1);
  assert.ok(rs.filter((r) => r.t >= tBlur).length <= 2, 'at most the renewal in flight and the stop');
  assert.equal(await page.evaluate(() => window.pendant.state().jogActive), false);
  await page.mouse.up();

  await page.mouse.down();
  await sleep(300);
  t0 = performance.now();
  fake.dropStreams();
  await page.waitForFunction(() => window.pendant.state().connection !== 'live', null, { timeout: 3000 });
  const tDown = performance.now();
  await sleep(400);
  rs = jogs(since(t0));
  assert.equal(await page.evaluate(() => window.pendant.state().jogActive), false);
  assert.deepEqual(rs.at(-1).body, { mode: 'stop' }, 'the stop comes last once the stream is down');
  assert.ok(rs.filter((r) => r.t > tDown).length <= 1, 'no renewal once the stream is down');
  await page.mouse.up();
  // It reconnects by itself.
  await page.waitForFunction(() => window.pendant.state().connection === 'live', null, { timeout: 5000 });
  await page.close();
});

test('a refused jog shows the error and is not renewed', async () => {
  const { page } = await open();
  await page.click('#disable');
  await page.waitForFunction(() => !window.pendant.state().status.enabled);
  const { requests } = await hold(page, 'jog-1-plus', 800);
  const sent = jogs(requests).filter((r) => r.body.mode !== 'stop');
  assert.ok(sent.length <= 2, `${sent.length} jog requests after a 409`);
  assert.match(await page.locator('#error').textContent(), /409 not enabled/);
  await page.close();
});

test('a fault shows with its reason and the acknowledge button clears it', async () => {
  const { page } = await open();
  fake.state.fault = { reason: 'joint_limit', joint: 1, value: 1.2, limit: 1.1345, message: 'A2 beyond its limit' };
  await page.waitForSelector('#fault-box:not([hidden])', { timeout: 3000 });
  assert.match(await page.locator('#fault').textContent(), /joint_limit, joint 2.*A2 beyond its limit/);
  await page.screenshot({ path: join(dir, 'pendant-fault.png') });
  const t0 = performance.now();
  await page.click('#acknowledge');
  await page.waitForSelector('#fault-box', { state: 'hidden', timeout: 3000 });
  assert.ok(since(t0).some((r) => r.path === 'acknowledge' && r.method === 'POST'));
  await page.close();
});

test('a click in the view sets the pick-place target, and the button sends it', async () => {
  const { page } = await open();
  // A point on the floor in front of the robot, where nothing else is drawn.
  const [x, y] = await page.evaluate(() => window.pendant.project([1.0, -1.0, 0]));
  await page.mouse.click(x, y);
  const target = (await page.evaluate(() => window.pendant.state())).pickTarget.map(Number);
  assert.ok(Math.abs(target[0] - 1.0) < 0.02 && Math.abs(target[1] + 1.0) < 0.02 && Math.abs(target[2]) < 0.02,
    `clicked target ${target}`);
  const t0 = performance.now();
  await page.click('#pick');
  await sleep(300);
  const sent = since(t0).filter((r) => r.path === 'pick-place');
  assert.equal(sent.length, 1);
  assert.deepEqual(sent[0].body.target, target);
  // A typed target that is not a number is refused on the page, naming the field.
  await page.fill('#pick-y', 'abc');
  await page.click('#pick');
  assert.match(await page.locator('#error').textContent(), /target y: "abc" is not a number/);
  await page.close();
});
