// kr210ctl pendant: the page `kr210ctl serve` serves at /pendant/ (and /). The live 3D view is the
// replay viewer's scene (../scene.js), posed from the state stream (WebSocket /api/v1/stream);
// the buttons drive the control-plane API v1: enable, disable, stop, acknowledge, jog with a
// dead-man (deadman.js), gripper, pick-place at a typed or clicked position. The robot and scene
// geometry come from GET /api/v1/model (the "robot" and "scene" objects of tools/viewer/data.md).
//
// URL options: ?token=T (bearer token for a non-loopback server; kept for the session),
// ?rate=HZ (state stream rate, default 30), ?view=top.
import * as THREE from 'three';
import { buildRobot, buildScene, createStage, drawnJoints, poseRobot } from '../scene.js';
import { Api, describeFault, describeRecovering, formatDeg, parseTarget, stateProblem, streamUrl } from './api.js';
import { Deadman, cartesianJog, jointJog } from './deadman.js';

const params = new URLSearchParams(window.location.search);
const el = (id) => document.getElementById(id);
const STALE_MS = 1500;  // no state for this long: the stream is down, and any jog is released

function takeToken() {
  const fromUrl = params.get('token');
  if (fromUrl) {
    sessionStorage.setItem('kr210-token', fromUrl);
    // Keep the token out of the address bar (and out of screenshots, history and bookmarks).
    params.delete('token');
    const q = params.toString();
    history.replaceState(null, '', `${location.pathname}${q ? `?${q}` : ''}`);
  }
  return sessionStorage.getItem('kr210-token') || '';
}

const token = takeToken();
const api = new Api(location.origin, token);
const rate = Math.min(1000, Math.max(1, Number(params.get('rate')) || 30));

let status = null;  // the last state message
let connection = 'connecting';
let messages = 0;
let lastMessageAt = 0;

// ---------------------------------------------------------------- errors and events
function showError(e) {
  const text = e instanceof Error ? e.message : String(e);
  el('error').textContent = text;
  log(text, true);
}

function log(text, bad = false) {
  const li = document.createElement('li');
  li.textContent = `${new Date().toLocaleTimeString()} ${text}`;
  if (bad) li.className = 'bad';
  const list = el('log');
  list.prepend(li);
  while (list.children.length > 50) list.lastChild.remove();
}

async function command(path, body) {
  try {
    const answer = await api.post(path, body);
    el('error').textContent = '';
    return answer;
  } catch (e) {
    showError(e);
    return null;
  }
}

// ---------------------------------------------------------------- jog and dead-man
const deadman = new Deadman((body) => api.post('jog', body), {
  onError: showError,
  onChange: (active) => {
    el('jog-state').textContent = active ? 'jogging' : 'released';
    if (!active) for (const b of document.querySelectorAll('button.jog.held')) b.classList.remove('held');
  },
});
const speed = () => Number(el('jog-speed').value);
el('jog-speed').addEventListener('input', () => {
  el('jog-speed-text').textContent = el('jog-speed').value;
});

/** Makes `button` a hold-to-jog button for the jog body that `make()` returns when pressed. */
function holdToJog(button, make) {
  button.classList.add('jog');
  button.type = 'button';
  const release = () => {
    button.classList.remove('held');
    deadman.release();
  };
  button.addEventListener('pointerdown', (e) => {
    if (e.button !== 0) return;
    e.preventDefault();
    button.setPointerCapture?.(e.pointerId);
    button.classList.add('held');
    deadman.press(make());
  });
  for (const type of ['pointerup', 'pointercancel', 'lostpointercapture', 'pointerleave']) {
    button.addEventListener(type, release);
  }
  button.addEventListener('contextmenu', (e) => e.preventDefault());
  // Keyboard: held Space or Enter jogs; the key's auto-repeat does not restart the jog.
  button.addEventListener('keydown', (e) => {
    if ((e.key === ' ' || e.key === 'Enter') && !e.repeat) {
      e.preventDefault();
      button.classList.add('held');
      deadman.press(make());
    } else if (e.key === ' ' || e.key === 'Enter') {
      e.preventDefault();
    }
  });
  button.addEventListener('keyup', release);
  button.addEventListener('blur', release);
}
window.addEventListener('blur', () => deadman.release());
document.addEventListener('visibilitychange', () => {
  if (document.visibilityState !== 'visible') deadman.release();
});
window.addEventListener('pagehide', () => deadman.release());

const jointCells = [];
for (let k = 0; k < 6; ++k) {
  const tr = document.createElement('tr');
  tr.innerHTML = `<td>A${k + 1}</td><td id="q-${k + 1}">-</td><td></td><td></td>`;
  const minus = document.createElement('button');
  minus.id = `jog-${k + 1}-minus`;
  minus.textContent = `A${k + 1} -`;
  const plus = document.createElement('button');
  plus.id = `jog-${k + 1}-plus`;
  plus.textContent = `A${k + 1} +`;
  holdToJog(minus, () => jointJog(k, -1, speed()));
  holdToJog(plus, () => jointJog(k, +1, speed()));
  tr.children[2].appendChild(minus);
  tr.children[3].appendChild(plus);
  el('joints').appendChild(tr);
  jointCells.push(tr.children[1]);
}
const cartesian = [['X', 'linear', 0], ['Y', 'linear', 1], ['Z', 'linear', 2],
  ['RX', 'angular', 0], ['RY', 'angular', 1], ['RZ', 'angular', 2]];
for (let r = 0; r < 2; ++r) {
  const tr = document.createElement('tr');
  for (const [name, kind, axis] of cartesian.slice(3 * r, 3 * r + 3)) {
    for (const dir of [-1, 1]) {
      const td = document.createElement('td');
      const b = document.createElement('button');
      b.id = `jog-${name.toLowerCase()}-${dir < 0 ? 'minus' : 'plus'}`;
      b.textContent = `${name} ${dir < 0 ? '-' : '+'}`;
      holdToJog(b, () => cartesianJog(el('jog-frame').value, kind, axis, dir, speed()));
      td.appendChild(b);
      tr.appendChild(td);
    }
  }
  el('cartesian').appendChild(tr);
}

// ---------------------------------------------------------------- buttons
el('enable').addEventListener('click', () => command('enable'));
el('disable').addEventListener('click', () => {
  deadman.release();
  command('disable');
});
el('stop').addEventListener('click', () => {
  deadman.release();
  command('stop');
});
el('acknowledge').addEventListener('click', () => command('acknowledge'));
el('grip-open').addEventListener('click', () => command('gripper', { action: 'open' }));
el('grip-close').addEventListener('click', () => command('gripper', { action: 'close' }));

let watchedJob = null;
el('pick').addEventListener('click', async () => {
  let target;
  try {
    target = parseTarget(['pick-x', 'pick-y', 'pick-z'].map((id) => el(id).value));
  } catch (e) {
    showError(e);
    return;
  }
  showPickMarker(target);
  const answer = await command('pick-place', { target });
  if (answer && answer.job !== undefined) {
    log(`pick-place at [${target.map((v) => v.toFixed(3)).join(', ')}]: job ${answer.job}`);
    watchJob(answer.job);
  }
});

/** Polls GET /jobs/ID until the job ends and logs its result. */
async function watchJob(id) {
  watchedJob = id;
  for (;;) {
    await new Promise((r) => setTimeout(r, 500));
    if (watchedJob !== id) return;
    let job;
    try {
      job = await api.get(`jobs/${id}`);
    } catch (e) {
      showError(e);
      return;
    }
    el('job').textContent = `${id} ${job.state}`;
    if (['done', 'failed', 'cancelled'].includes(job.state)) {
      const result = job.result !== undefined && job.result !== null ? ` ${JSON.stringify(job.result)}` : '';
      log(`job ${id} (${job.kind}) ${job.state}${job.error ? `: ${job.error}` : ''}${result}`,
        job.state !== 'done');
      return;
    }
  }
}

// ---------------------------------------------------------------- 3D view
const view = el('view');
// No antialiasing and at most one pixel per CSS pixel: a live view must stay cheap to draw, since
// the page's timers (the dead-man's renewals) wait while a frame is drawn.
const stage = createStage(view, params.get('view') || 'front', { antialias: false, maxPixelRatio: 1 });
const { renderer, scene, camera } = stage;
// Drawn only when something changed (see frame()).
let dirty = true;
let lastSize = '';
const MIN_FRAME_MS = 40;
let lastDraw = 0;
let drawn = 0;
let renderMs = 0;  // a decaying maximum of the time one frame takes on this thread
let model = null;
let robot = null;
let world = null;
const pickMarker = new THREE.Mesh(new THREE.SphereGeometry(0.04, 16, 12),
  new THREE.MeshBasicMaterial({ color: 0xff3d7f }));
pickMarker.visible = false;
scene.add(pickMarker);

function showPickMarker(p) {
  pickMarker.position.set(p[0], p[1], p[2]);
  pickMarker.visible = true;
  dirty = true;
}

async function loadModel() {
  try {
    model = await api.get('model');
  } catch (e) {
    el('message').textContent = `no 3D view: ${e.message}`;
    return;
  }
  robot = buildRobot(model.robot);
  scene.add(robot.root);
  world = buildScene(model.scene);
  world.cylinder.visible = false;  // shown when the state carries the object's pose
  scene.add(world.group);
  if (status) applyState(status);
}

// A click (not a drag) in the view takes the point under the mouse as the pick-place target.
const raycaster = new THREE.Raycaster();
const floor = new THREE.Plane(new THREE.Vector3(0, 0, 1), 0);
let downAt = null;
renderer.domElement.addEventListener('pointerdown', (e) => {
  downAt = [e.clientX, e.clientY];
});
renderer.domElement.addEventListener('pointerup', (e) => {
  if (!downAt || Math.hypot(e.clientX - downAt[0], e.clientY - downAt[1]) > 4) return;
  downAt = null;
  const p = pickAt(e.clientX, e.clientY);
  if (!p) return;
  ['pick-x', 'pick-y', 'pick-z'].forEach((id, k) => {
    el(id).value = p[k].toFixed(3);
  });
  showPickMarker(p);
});

/** The world point [m] under page position (x, y): the scene's objects, else the floor. */
function pickAt(x, y) {
  const r = renderer.domElement.getBoundingClientRect();
  const ndc = new THREE.Vector2(((x - r.left) / r.width) * 2 - 1, -(((y - r.top) / r.height) * 2 - 1));
  raycaster.setFromCamera(ndc, camera);
  if (world) {
    const hits = raycaster.intersectObjects(world.group.children, true);
    if (hits.length > 0) return hits[0].point.toArray();
  }
  const p = new THREE.Vector3();
  return raycaster.ray.intersectPlane(floor, p) ? p.toArray() : null;
}

let posedKey = '';
function applyState(s) {
  if (!robot) return;
  // Unchanged joints, gripper and object: nothing to draw again.
  const key = JSON.stringify([s.joints.position, s.gripper?.width, s.ground_truth?.object]);
  if (key === posedKey) return;
  posedKey = key;
  poseRobot(robot, model.robot, s.joints.position, s.gripper?.width ?? model.robot.gripper.gap_at_zero);
  // The simulator's cylinder, when the backend knows it: ground_truth.object {xyz, quat_xyzw}.
  const obj = s.ground_truth?.object;
  const known = Boolean(obj && Array.isArray(obj.xyz) && Array.isArray(obj.quat_xyzw));
  world.cylinder.visible = known;
  if (known) {
    world.cylinder.position.fromArray(obj.xyz);
    world.cylinder.quaternion.fromArray(obj.quat_xyzw);
  }
  scene.updateMatrixWorld(true);
  dirty = true;
}

// ---------------------------------------------------------------- state display
function setConnection(state) {
  if (state === connection) return;
  connection = state;
  const c = el('conn');
  c.textContent = state;
  c.className = state === 'live' ? 'live' : state === 'connecting' ? 'connecting' : 'down';
  if (state !== 'live') deadman.release();
  for (const id of ['enable', 'disable', 'stop', 'acknowledge', 'pick', 'grip-open', 'grip-close']) {
    el(id).disabled = state !== 'live';
  }
  for (const b of document.querySelectorAll('button.jog')) b.disabled = state !== 'live';
}

function showState(s) {
  el('backend').textContent = s.backend ?? '-';
  el('cycle').textContent = String(s.cycle ?? '-');
  el('t').textContent = Number.isFinite(s.t_s) ? s.t_s.toFixed(2) : '-';
  const enabled = el('enabled');
  enabled.textContent = s.enabled ? 'ENABLED' : 'disabled';
  enabled.className = `big ${s.enabled ? 'good' : 'muted'}`;
  const safety = el('safety');
  safety.textContent = s.safety ?? '-';
  safety.className = s.safety === 'ok' ? '' : 'bad';
  el('phase').textContent = s.phase ?? '-';
  el('motion').textContent = typeof s.motion === 'object' ? JSON.stringify(s.motion) : String(s.motion ?? '-');
  if (watchedJob === null || s.job !== null) el('job').textContent = s.job === null || s.job === undefined ? '-' : String(s.job);
  const fault = describeFault(s.fault);
  el('fault-box').hidden = fault === null;
  el('fault').textContent = fault ?? '';
  const recovering = describeRecovering(s.recovering);
  el('recovering-box').hidden = recovering === null;
  el('recovering').textContent = recovering ?? '';
  for (let k = 0; k < 6; ++k) jointCells[k].textContent = formatDeg(s.joints.position[k]);
  const tcp = s.tcp;
  el('tcp-xyz').textContent = tcp?.xyz ? tcp.xyz.map((v) => v.toFixed(3)).join(' ') : '-';
  el('tcp-rpy').textContent = tcp?.rpy ? tcp.rpy.map(formatDeg).join(' ') : '-';
  const g = s.gripper;
  el('gripper').textContent = g
    ? `${g.holding ? 'holding' : g.closed ? 'closed' : 'open'}, ${Number.isFinite(g.width) ? (g.width * 1000).toFixed(0) : '-'} mm`
    : '-';
}

function onState(s) {
  const problem = stateProblem(s);
  if (problem) {
    showError(`bad state message: ${problem}`);
    return;
  }
  const faultBefore = status?.fault ?? null;
  status = s;
  messages += 1;
  lastMessageAt = performance.now();
  setConnection('live');
  if (!faultBefore && s.fault) log(`fault: ${describeFault(s.fault)}`, true);
  showState(s);
  applyState(s);
}

// ---------------------------------------------------------------- state stream
let socket = null;
let retryMs = 250;
function connect() {
  setConnection(connection === 'live' ? 'reconnecting' : connection);
  socket = new WebSocket(streamUrl(location, rate, token));
  socket.addEventListener('open', () => {
    retryMs = 250;
    log('stream connected');
  });
  socket.addEventListener('message', (e) => {
    let m;
    try {
      m = JSON.parse(e.data);
    } catch {
      showError('stream: a message is not JSON');
      return;
    }
    if (m.type === 'state') onState(m);
    else if (m.type === 'event') log(`event ${m.kind}${m.message ? `: ${m.message}` : ''}`, m.kind === 'fault');
  });
  socket.addEventListener('close', () => {
    socket = null;
    setConnection('disconnected');
    setTimeout(connect, retryMs);
    retryMs = Math.min(4000, retryMs * 2);
  });
}
// A stream that goes quiet counts as down (a half-open connection sends no close).
setInterval(() => {
  if (connection === 'live' && performance.now() - lastMessageAt > STALE_MS) {
    setConnection('stale');
    if (socket) socket.close();
  }
}, 250);

// Drawing only when something changed: software GL in a loaded machine takes tens of ms per
// frame, and the page's timers (the dead-man's renewals) share the thread with it.
stage.controls.addEventListener('change', () => {
  dirty = true;
});
function frame(now) {
  const size = `${view.clientWidth}x${view.clientHeight}`;
  if (size !== lastSize) {
    lastSize = size;
    stage.resize();
    dirty = true;
  }
  // A slow machine draws less often: at most a quarter of the thread's time goes to drawing.
  if (dirty && now - lastDraw >= Math.max(MIN_FRAME_MS, 4 * renderMs)) {
    dirty = false;
    lastDraw = now;
    const t = performance.now();
    renderer.render(scene, camera);
    renderMs = Math.max(renderMs * 0.9, performance.now() - t);
    drawn += 1;
  }
  requestAnimationFrame(frame);
}

function worldPosition(obj) {
  const v = new THREE.Vector3();
  obj.getWorldPosition(v);
  return v.toArray();
}

setConnection('disconnected');
setConnection('connecting');
loadModel();
connect();
requestAnimationFrame(frame);

// What the tests (and a curious user in the console) read back: the joints as drawn (from the
// scene graph) and as shown in the table, next to the last state received.
window.pendant = {
  get ready() {
    return robot !== null && connection === 'live';
  },
  state: () => ({
    connection,
    messages,
    status,
    drawn: robot ? drawnJoints(robot) : null,
    shownDeg: jointCells.map((c) => Number(c.textContent)),
    gripper: robot ? worldPosition(robot.gripper) : null,
    jogActive: deadman.active,
    jogSent: deadman.sent,
    jogSkipped: deadman.skipped,
    frames: drawn,
    renderMs,
    fault: el('fault-box').hidden ? null : el('fault').textContent,
    recovering: el('recovering-box').hidden ? null : el('recovering').textContent,
    obstacles: world ? world.group.children.filter((o) => o.name.startsWith('obstacle.')).map((o) => o.name) : [],
    error: el('error').textContent,
    pickTarget: ['pick-x', 'pick-y', 'pick-z'].map((id) => el(id).value),
    job: watchedJob,
    log: [...el('log').children].map((li) => li.textContent),
  }),
  project: stage.project,
};
