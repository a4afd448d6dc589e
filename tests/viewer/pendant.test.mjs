// End-to-end test of the browser pendant: `kr210ctl serve --backend sim` on 127.0.0.1 serves the
// page, headless chromium (Debian's) opens it, and the test works the page as a person would:
// enable, press and hold a jog button, release. The checks read the joint as the live view draws
// it (from the three.js scene graph) and as the table shows it, and compare with GET
// /api/v1/status of the same server: the joint moved in the jog's direction while held, and
// stopped after the release. Then a fault, shown with its reason and acknowledged from the page.
//
// Run by tools/browser-test. Environment:
//   KR210CTL  the kr210ctl executable (with the `serve` subcommand; skipped without it)
//   KR210_PENDANT_DIR  the built pendant folder (build/viewer/pendant): serve must find and serve
//                      that same page by itself (not told where it is)
//   KR210_TEST_DIR  where screenshots and serve's log go
//   CHROMIUM  the browser (default /usr/bin/chromium)
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn, spawnSync } from 'node:child_process';
import { createWriteStream, mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { createServer } from 'node:net';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { createRequire } from 'node:module';

const require = createRequire(import.meta.url);
const here = new URL('.', import.meta.url).pathname;
const { chromium } = require(join(here, '..', '..', 'tools', 'viewer', 'node_modules', 'playwright-core'));

const kr210ctl = process.env.KR210CTL;
const pendantDir = process.env.KR210_PENDANT_DIR;
const dir = process.env.KR210_TEST_DIR;
const browserPath = process.env.CHROMIUM || '/usr/bin/chromium';
assert.ok(kr210ctl && pendantDir && dir, 'set KR210CTL, KR210_PENDANT_DIR and KR210_TEST_DIR');

const help = spawnSync(kr210ctl, ['--help'], { encoding: 'utf8' });
const hasServe = /^\s*serve\b/m.test(help.stdout);
const skip = hasServe ? false : 'kr210ctl has no serve subcommand';
const builtPage = readFileSync(join(pendantDir, 'index.html'), 'utf8');

let browser;
let serve;
let base;
let userDataDir;
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

function freePort() {
  return new Promise((resolve, reject) => {
    const s = createServer();
    s.once('error', reject);
    s.listen(0, '127.0.0.1', () => {
      const { port } = s.address();
      s.close(() => resolve(port));
    });
  });
}

async function api(method, path, body) {
  const res = await fetch(`${base}/api/v1/${path}`, {
    method,
    // serve refuses a state change without a JSON content type (415), as the pendant sends it.
    headers: method === 'GET' ? {} : { 'Content-Type': 'application/json' },
    body: body ? JSON.stringify(body) : undefined,
  });
  const text = await res.text();
  return { status: res.status, json: text ? JSON.parse(text) : null };
}

async function status() {
  const r = await api('GET', 'status');
  assert.equal(r.status, 200);
  return r.json;
}

/** Polls `probe` until it returns a truthy value; fails naming `what` after `ms`. */
async function until(what, probe, ms = 20000) {
  const end = Date.now() + ms;
  let last;
  for (;;) {
    try {
      last = await probe();
      if (last) return last;
    } catch (e) {
      last = e.message;
    }
    if (Date.now() > end) throw new Error(`timed out waiting for ${what} (last: ${JSON.stringify(last)})`);
    await sleep(100);
  }
}

before(async () => {
  if (skip) return;
  const port = await freePort();
  base = `http://127.0.0.1:${port}`;
  const log = createWriteStream(join(dir, 'pendant-serve.log'));
  // No --www and no $KR210_PENDANT_DIR: serve finds the page as an installed tree would, in
  // share/kr210/pendant above the executable (the build tree links it to build/viewer/pendant).
  // --debug-api: POST /api/v1/debug/fault latches a real command fault, for the fault test.
  const env = { ...process.env };
  delete env.KR210_PENDANT_DIR;
  const child = spawn(kr210ctl, ['serve', '--backend', 'sim', '--listen', `127.0.0.1:${port}`,
    '--debug-api'], { stdio: ['ignore', 'pipe', 'pipe'], env });
  child.stdout.pipe(log);
  child.stderr.pipe(log);
  const exited = new Promise((resolve) => child.on('exit', (code, signal) => resolve({ code, signal })));
  serve = { child, exited };
  await Promise.race([
    until('serve to answer GET /api/v1/status', async () => (await status()).api === 1, 60000),
    exited.then((e) => {
      throw new Error(`kr210ctl serve exited early: ${JSON.stringify(e)} (see ${join(dir, 'pendant-serve.log')})`);
    }),
  ]);
  userDataDir = mkdtempSync(join(tmpdir(), 'kr210-pendant-e2e-'));
  browser = await chromium.launch({
    executablePath: browserPath,
    headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
});

after(async () => {
  if (browser) await browser.close();
  if (serve && serve.child.exitCode === null) {
    serve.child.kill('SIGINT');
    const done = await Promise.race([serve.exited, sleep(15000).then(() => null)]);
    if (!done) serve.child.kill('SIGKILL');
  }
  if (userDataDir) rmSync(userDataDir, { recursive: true, force: true });
});

async function open(path = '/pendant/') {
  const page = await browser.newPage({ viewport: { width: 1200, height: 800 }, deviceScaleFactor: 1 });
  const errors = [];
  page.on('pageerror', (e) => errors.push(e.message));
  page.on('console', (m) => {
    if (m.type() === 'error') errors.push(m.text());
  });
  await page.goto(`${base}${path}`);
  await page.waitForFunction(() => window.pendant && window.pendant.ready, null, { timeout: 60000 });
  return { page, errors };
}

const pageState = (page) => page.evaluate(() => window.pendant.state());

test('serve serves the pendant at / and /pendant/, and it goes live on the simulator', { skip }, async () => {
  for (const path of ['/', '/pendant/']) {
    const res = await fetch(`${base}${path}`);
    assert.equal(res.status, 200, path);
    assert.match(res.headers.get('content-type') || '', /text\/html/, path);
    const text = await res.text();
    assert.match(text, /kr210ctl pendant/, path);
    assert.ok(text === builtPage, `${path} is not the page built in ${pendantDir}`);
  }
  const model = await api('GET', 'model');
  assert.equal(model.status, 200);
  assert.equal(model.json.robot.joints.length, 6);
  const { page, errors } = await open('/');
  const s = await pageState(page);
  assert.equal(s.connection, 'live');
  assert.equal(s.status.backend, 'sim');
  const server = await status();
  // The view draws the joints it received; at rest they are the server's.
  for (let k = 0; k < 6; ++k) {
    assert.ok(Math.abs(s.drawn[k] - server.joints.position[k]) < 1e-3, `joint ${k + 1}: drawn ${s.drawn[k]}, status ${server.joints.position[k]}`);
  }
  assert.deepEqual(errors, []);
  await page.close();
});

test('a held jog button moves the joint in the live view and in /status; release stops it', { skip }, async () => {
  const { page, errors } = await open();
  await page.click('#enable');
  await until('enabled in /status', async () => (await status()).enabled);
  await page.waitForFunction(() => window.pendant.state().status.enabled, null, { timeout: 10000 });
  await page.fill('#jog-speed', '30');
  await page.dispatchEvent('#jog-speed', 'input');
  const axis = 0;  // A1: turns the arm about the vertical axis, clear of the shelf and the bin
  const before = await pageState(page);
  const q0 = before.drawn[axis];
  const s0 = (await status()).joints.position[axis];
  await page.screenshot({ path: join(dir, 'pendant-before.png') });

  const box = await page.locator(`#jog-${axis + 1}-plus`).boundingBox();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.down();
  // While held: the drawn joint grows (the live view follows the stream).
  const moving = await until('the drawn A1 to move while the button is held', async () => {
    const s = await pageState(page);
    return s.drawn[axis] > q0 + 0.01 ? s : null;
  }, 15000);
  await sleep(800);
  const held = await pageState(page);
  assert.ok(held.jogActive, 'the page still holds the jog');
  assert.ok(held.drawn[axis] > moving.drawn[axis], `still moving: ${moving.drawn[axis]} -> ${held.drawn[axis]}`);
  await page.screenshot({ path: join(dir, 'pendant-jogging.png') });
  await page.mouse.up();

  // After the release the joint comes to rest: unchanged over the next second.
  await sleep(600);
  const rest1 = (await status()).joints.position[axis];
  await sleep(1000);
  const rest2 = await status();
  const s = await pageState(page);
  assert.equal(s.jogActive, false);
  assert.ok(Math.abs(rest2.joints.position[axis] - rest1) < 2e-3,
    `A1 still moving after the release: ${rest1} -> ${rest2.joints.position[axis]}`);
  const moved = rest2.joints.position[axis] - s0;
  console.log(`pendant: A1 jogged +${moved.toFixed(4)} rad (${((moved * 180) / Math.PI).toFixed(2)} deg); ` +
    `${s.jogSent} jog requests, ${s.jogSkipped} renewals skipped`);
  assert.ok(moved > 0.02, `A1 moved only ${moved} rad in /status`);
  // Only A1 moved.
  for (let k = 1; k < 6; ++k) {
    assert.ok(Math.abs(rest2.joints.position[k] - before.status.joints.position[k]) < 2e-3, `joint ${k + 1} moved`);
  }
  // The view and the table show the server's value at rest.
  await page.waitForFunction((want) => Math.abs(window.pendant.state().drawn[0] - want) < 1e-3,
    rest2.joints.position[axis], { timeout: 5000 });
  const shown = (await pageState(page)).shownDeg[axis];
  assert.ok(Math.abs(shown - (rest2.joints.position[axis] * 180) / Math.PI) < 0.11, `table shows ${shown} deg`);
  await page.screenshot({ path: join(dir, 'pendant-after.png') });

  // The minus button goes back the other way.
  const back = await page.locator(`#jog-${axis + 1}-minus`).boundingBox();
  await page.mouse.move(back.x + back.width / 2, back.y + back.height / 2);
  await page.mouse.down();
  await until('A1 to move back', async () => (await status()).joints.position[axis] < rest2.joints.position[axis] - 0.01, 15000);
  await page.mouse.up();
  assert.deepEqual(errors, []);
  await page.close();
});

test('without renewal the server stops the jog by itself (the dead-man behind the page)', { skip }, async () => {
  // A client that sends one jog and then nothing, as a page whose tab froze would.
  await until('enabled', async () => (await status()).enabled || (await api('POST', 'enable')).status === 200);
  const r = await api('POST', 'jog', { mode: 'joint', axis: 5, speed: 30 });
  assert.equal(r.status, 200, JSON.stringify(r.json));
  await sleep(1200);
  const a = (await status()).joints.position[5];
  await sleep(800);
  const b = (await status()).joints.position[5];
  assert.ok(Math.abs(b - a) < 2e-3, `A6 still moving 1.2 s after the only jog: ${a} -> ${b}`);
});

test('a fault shows on the page with its reason, and Acknowledge on the page clears it', { skip }, async () => {
  const { page, errors } = await open();
  await until('enabled', async () => (await status()).enabled || (await api('POST', 'enable')).status === 200);
  await until('the arm at rest', async () => {
    const s = await status();
    return s.joints.velocity.every((v) => Math.abs(v) < 1e-6) && !s.jog?.active;
  });
  const injected = await api('POST', 'debug/fault');
  assert.equal(injected.status, 200, JSON.stringify(injected.json));
  const fault = await until('the fault in /status', async () => (await status()).fault);
  await page.waitForSelector('#fault-box:not([hidden])', { timeout: 10000 });
  const text = await page.locator('#fault').textContent();
  assert.ok(text.startsWith(fault.reason), `the page shows "${text}" for ${JSON.stringify(fault)}`);
  if (fault.message) assert.ok(text.includes(fault.message), `the page shows "${text}"`);
  assert.equal(await page.locator('#safety').textContent(), 'fault');
  await page.screenshot({ path: join(dir, 'pendant-fault-real.png') });
  // A jog is refused while the fault is latched, and the page says so.
  const box = await page.locator('#jog-1-plus').boundingBox();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.down();
  await page.waitForFunction(() => /409/.test(window.pendant.state().error), null, { timeout: 10000 });
  await page.mouse.up();
  await page.click('#acknowledge');
  await until('the fault cleared in /status', async () => (await status()).fault === null, 10000);
  await page.waitForSelector('#fault-box', { state: 'hidden', timeout: 10000 });
  errors.splice(0, errors.length, ...errors.filter((e) => !/409/.test(e)));  // the refused jog's console line
  assert.deepEqual(errors, []);
  await page.close();
});

test('a typed position and the Pick-place button place the cylinder (simulator ground truth)', { skip }, async () => {
  const { page } = await open();
  await until('enabled', async () => (await status()).enabled || (await api('POST', 'enable')).status === 200);
  const truth = (await status()).ground_truth;
  assert.ok(truth && truth.object, 'the simulator reports the cylinder');
  const xyz = truth.object.xyz;
  await page.fill('#pick-x', xyz[0].toFixed(4));
  await page.fill('#pick-y', xyz[1].toFixed(4));
  await page.fill('#pick-z', xyz[2].toFixed(4));
  await page.click('#pick');
  const id = await until('the page to start a job', () => page.evaluate(() => window.pendant.state().job), 10000);
  const job = await until('the pick-place job to end', async () => {
    const j = (await api('GET', `jobs/${id}`)).json;
    return ['done', 'failed', 'cancelled'].includes(j.state) ? j : null;
  }, 180000);
  assert.equal(job.kind, 'pick-place');
  assert.equal(job.state, 'done', JSON.stringify(job));
  assert.equal(job.result.placed, true, JSON.stringify(job.result));
  assert.deepEqual(job.result.target.map((v) => +v.toFixed(4)), xyz.map((v) => +v.toFixed(4)));
  assert.equal((await status()).ground_truth.in_bin, true);
  // The page reports the job's end in its event log.
  await page.waitForFunction((n) => window.pendant.state().log.some((t) => t.includes(`job ${n} (pick-place) done`)),
    id, { timeout: 10000 });
  await page.screenshot({ path: join(dir, 'pendant-placed.png') });
  await page.close();
});

test('serve stops cleanly on SIGINT with the pendant connected', { skip }, async () => {
  const { page } = await open();
  serve.child.kill('SIGINT');
  const e = await Promise.race([serve.exited, sleep(20000).then(() => null)]);
  assert.ok(e, 'serve did not exit within 20 s of SIGINT');
  assert.equal(e.code, 0, JSON.stringify(e));
  await page.waitForFunction(() => window.pendant.state().connection !== 'live', null, { timeout: 10000 });
  await page.close();
});
