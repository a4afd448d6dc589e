// Browser test of the scene's obstacles (issue 26): the replay (`kr210ctl view --scene
// config/scene_obstacles.yaml`) and the pendant (`kr210ctl serve --scene ...`, GET /api/v1/model)
// draw every obstacle of scene.yaml `obstacles:`. The check reads what a person would see: the
// obstacles' purple in the screenshot where the pillar stands, and none with the default scene
// (negative control: that scene has no obstacles).
//
// Run by tools/browser-test (KR210_BROWSER_TESTS=tests/viewer/scene_obstacles.test.mjs for this
// file alone). Environment: KR210CTL, KR210_VIEWER_PAGE, KR210_TEST_DIR (syn.csv), CHROMIUM.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn, spawnSync } from 'node:child_process';
import { mkdtempSync, rmSync } from 'node:fs';
import { createServer } from 'node:net';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { createRequire } from 'node:module';
import { countPixels, decodePng } from './png.mjs';

const require = createRequire(import.meta.url);
const here = new URL('.', import.meta.url).pathname;
const root = join(here, '..', '..');
const { chromium } = require(join(root, 'tools', 'viewer', 'node_modules', 'playwright-core'));

const kr210ctl = process.env.KR210CTL;
const pagePath = process.env.KR210_VIEWER_PAGE;
const dir = process.env.KR210_TEST_DIR;
const browserPath = process.env.CHROMIUM || '/usr/bin/chromium';
assert.ok(kr210ctl && pagePath && dir, 'set KR210CTL, KR210_VIEWER_PAGE and KR210_TEST_DIR');
const obstaclesScene = join(root, 'config', 'scene_obstacles.yaml');
const defaultScene = join(root, 'config', 'scene.yaml');
const hasServe = /^\s*serve\b/m.test(spawnSync(kr210ctl, ['--help'], { encoding: 'utf8' }).stdout);

// The obstacles' purple (scene.js OBSTACLE_COLOR, hue about 280 deg): nothing else is purple.
const isObstacle = (h, s, v) => h >= 260 && h <= 300 && s > 0.45 && v > 0.25;
// The pillar of scene_obstacles.yaml: a 0.3 x 0.3 x 2 m box centred at (0.9, 1.5, 1.0).
const pillarCorners = [];
for (const dx of [-0.15, 0.15]) for (const dy of [-0.15, 0.15]) for (const z of [0, 2]) {
  pillarCorners.push([0.9 + dx, 1.5 + dy, z]);
}

let browser;
let userDataDir;
const children = [];
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

before(async () => {
  userDataDir = mkdtempSync(join(tmpdir(), 'kr210-obstacles-'));
  browser = await chromium.launch({
    executablePath: browserPath,
    headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
});

after(async () => {
  if (browser) await browser.close();
  for (const c of children) if (c.exitCode === null) c.kill('SIGINT');
  await sleep(500);
  for (const c of children) if (c.exitCode === null) c.kill('SIGKILL');
  if (userDataDir) rmSync(userDataDir, { recursive: true, force: true });
});

/** `kr210ctl view syn.csv --scene SCENE`: the URL it serves the replay at. */
function startView(scene) {
  const child = spawn(kr210ctl, ['view', join(dir, 'syn.csv'), '--port', '0', '--page', pagePath,
    '--scene', scene], { stdio: ['ignore', 'pipe', 'pipe'] });
  children.push(child);
  return new Promise((resolve, reject) => {
    let out = '';
    child.stdout.on('data', (chunk) => {
      out += chunk;
      const m = out.match(/http:\/\/127\.0\.0\.1:(\d+)\//);
      if (m) resolve(m[0]);
    });
    child.stderr.on('data', (chunk) => process.stderr.write(chunk));
    child.on('exit', (code) => reject(new Error(`kr210ctl view exited ${code}: ${out}`)));
    setTimeout(() => reject(new Error('kr210ctl view printed no URL within 20 s')), 20000);
  });
}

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

/** Purple pixels inside the pillar's projected bounding box, and the obstacles drawn. */
async function pillarPixels(page, project, name) {
  const xy = await page.evaluate(({ ps, fn }) => ps.map((p) => window[fn].project(p)),
    { ps: pillarCorners, fn: project });
  const xs = xy.map((p) => p[0]);
  const ys = xy.map((p) => p[1]);
  const rect = [Math.min(...xs), Math.min(...ys), Math.max(...xs), Math.max(...ys)];
  const image = decodePng(await page.screenshot({ path: join(dir, `${name}.png`) }));
  return countPixels(image, rect, isObstacle).count;
}

test('the replay draws the pillar of scene_obstacles.yaml, and no obstacle of the default scene', async () => {
  const counts = {};
  for (const [label, scene] of [['obstacles', obstaclesScene], ['default', defaultScene]]) {
    const url = await startView(scene);
    const page = await browser.newPage({ viewport: { width: 1200, height: 760 }, deviceScaleFactor: 1 });
    await page.goto(url);
    await page.waitForFunction(() => window.kr210 && window.kr210.ready, null, { timeout: 20000 });
    await sleep(300);
    const drawn = (await page.evaluate(() => window.kr210.state())).obstacles;
    counts[label] = { drawn, pixels: await pillarPixels(page, 'kr210', `replay-${label}`) };
    await page.close();
  }
  console.log(`replay: ${JSON.stringify(counts)}`);
  assert.deepEqual(counts.obstacles.drawn.slice().sort(),
    ['obstacle.box_on_board', 'obstacle.pillar', 'obstacle.post']);
  assert.ok(counts.obstacles.pixels > 500, `too few pillar pixels: ${counts.obstacles.pixels}`);
  assert.deepEqual(counts.default.drawn, []);
  assert.equal(counts.default.pixels, 0);
});

test('the pendant draws the pillar from GET /api/v1/model', { skip: hasServe ? false : 'no serve' }, async () => {
  const port = await freePort();
  const base = `http://127.0.0.1:${port}`;
  const child = spawn(kr210ctl, ['serve', '--backend', 'sim', '--listen', `127.0.0.1:${port}`,
    '--scene', obstaclesScene], { stdio: ['ignore', 'ignore', 'pipe'] });
  children.push(child);
  let model = null;
  for (let i = 0; i < 600 && !model; ++i) {
    try {
      const r = await fetch(`${base}/api/v1/model`);
      if (r.status === 200) model = await r.json();
    } catch {
      await sleep(100);
    }
  }
  assert.ok(model, 'serve did not answer GET /api/v1/model');
  const pillar = model.scene.obstacles.find((o) => o.name === 'pillar');
  assert.deepEqual(pillar.center, [0.9, 1.5, 1.0]);
  assert.deepEqual(pillar.size, [0.3, 0.3, 2.0]);
  assert.equal(pillar.shape, 'box');
  const post = model.scene.obstacles.find((o) => o.name === 'post');
  assert.equal(post.shape, 'cylinder');
  assert.equal(post.radius, 0.15);
  await fetch(`${base}/api/v1/enable`, { method: 'POST' });
  const page = await browser.newPage({ viewport: { width: 1200, height: 800 }, deviceScaleFactor: 1 });
  await page.goto(`${base}/pendant/`);
  await page.waitForFunction(() => window.pendant && window.pendant.ready, null, { timeout: 60000 });
  await sleep(500);
  const state = await page.evaluate(() => window.pendant.state());
  const pixels = await pillarPixels(page, 'pendant', 'pendant-obstacles');
  console.log(`pendant: ${JSON.stringify(state.obstacles)}, ${pixels} pillar pixels`);
  assert.ok(state.obstacles.includes('obstacle.pillar'));
  assert.ok(pixels > 300, `too few pillar pixels in the pendant: ${pixels}`);
  await page.close();
});
