// kr210ctl replay page: draws the KR210 from the robot config's URDF joint origins and axes, the
// shelf, the bin and the cylinder, and replays the embedded telemetry. The page loads nothing from
// the network: three.js is bundled into it and the data is embedded by `kr210ctl view`.
//
// View options (URL query, documented in the README under "Look at the run the demo made"):
//   ?view=front (default: from the front, above the shelf and the bin) | top (from above)
//   ?t=SECONDS starts there (default: the end, where the outcome is), ?run=N the end of run N,
//   ?hideArm=1 hides the robot (for the tests' negative control).
// The bin's walls are see-through, so the cylinder in the bin shows from every side.
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { stateAt } from './replay.js';

const ARM_COLOR = 0xf07800;  // KUKA orange: nothing else in the scene uses this hue
const DARK_COLOR = 0x3c4248;
const SHELF_COLOR = 0x8896a6;
const BIN_COLOR = 0x2f8f5a;
const CYLINDER_COLOR = 0x2f6cf0;

const params = new URLSearchParams(window.location.search);
const message = document.getElementById('message');

function readData() {
  const node = document.getElementById('kr210-data');
  if (!node) return null;
  return JSON.parse(node.textContent);
}

function v3(a) {
  return new THREE.Vector3(a[0], a[1], a[2]);
}

function material(color) {
  return new THREE.MeshLambertMaterial({ color });
}

/** A cylinder of `radius` from point a to point b (THREE cylinders run along their y axis). */
function rod(a, b, radius, mat) {
  const dir = new THREE.Vector3().subVectors(b, a);
  const length = dir.length();
  const mesh = new THREE.Mesh(new THREE.CylinderGeometry(radius, radius, Math.max(length, 1e-3), 24), mat);
  mesh.position.copy(a).addScaledVector(dir, 0.5);
  if (length > 1e-9) {
    mesh.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), dir.clone().normalize());
  }
  return mesh;
}

/** A short cylinder along `axis` at the joint: the motor housing. */
function housing(axis, radius, length, mat) {
  const mesh = new THREE.Mesh(new THREE.CylinderGeometry(radius, radius, length, 24), mat);
  mesh.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), v3(axis).normalize());
  return mesh;
}

function box(size, center, mat) {
  const mesh = new THREE.Mesh(new THREE.BoxGeometry(size[0], size[1], size[2]), mat);
  mesh.position.set(center[0], center[1], center[2]);
  return mesh;
}

/**
 * The arm as a chain of groups: joint i's group sits at its URDF origin in its parent link and
 * holds a child group rotated by q_i about the joint axis; link i's shapes hang from that child.
 * The scene graph is therefore the forward kinematics of the URDF.
 */
function buildRobot(robot) {
  const armMat = material(ARM_COLOR);
  const darkMat = material(DARK_COLOR);
  const root = new THREE.Group();
  root.name = 'robot';
  // Link radii for drawing only, tapering from the base to the wrist.
  const radii = [0.26, 0.2, 0.16, 0.11, 0.08, 0.06];
  // base_link: a pedestal from the floor to joint_1.
  const j1 = robot.joints[0].origin;
  root.add(rod(new THREE.Vector3(0, 0, 0), v3(j1), 0.32, armMat));
  const rotors = [];
  let parent = root;
  for (let i = 0; i < robot.joints.length; ++i) {
    const joint = robot.joints[i];
    const frame = new THREE.Group();
    frame.position.copy(v3(joint.origin));
    parent.add(frame);
    const rotor = new THREE.Group();
    rotor.name = joint.name;
    frame.add(rotor);
    rotors.push({ rotor, axis: v3(joint.axis).normalize() });
    rotor.add(housing(joint.axis, radii[i] * 1.15, radii[i] * 1.6, darkMat));
    const next = i + 1 < robot.joints.length ? robot.joints[i + 1].origin : robot.gripper_joint.origin;
    // Link i drawn as a bent rod: along the link's z first, then along its x, which matches the
    // KR210's links (link_1 rises then reaches forward, link_3 drops a little then reaches out).
    const end = v3(next);
    const corner = new THREE.Vector3(0, 0, end.z);
    if (corner.length() > 1e-6 && corner.distanceTo(end) > 1e-6) {
      rotor.add(rod(new THREE.Vector3(), corner, radii[i], armMat));
      rotor.add(rod(corner, end, radii[i], armMat));
    } else {
      rotor.add(rod(new THREE.Vector3(), end, radii[i], armMat));
    }
    parent = rotor;
  }
  // gripper_link: the gripper base and the two fingers (dark grey, not part of the orange count).
  const gripper = new THREE.Group();
  gripper.name = 'gripper_link';
  gripper.position.copy(v3(robot.gripper_joint.origin));
  parent.add(gripper);
  const g = robot.gripper;
  gripper.add(box(g.base_box, [0, 0, 0], darkMat));
  const fingerMat = material(0x9aa0a6);
  const right = box(g.finger_box, g.right_finger_origin, fingerMat);
  const left = box(g.finger_box, g.left_finger_origin, fingerMat);
  gripper.add(right, left);
  return { root, rotors, gripper, right, left };
}

function buildScene(sceneData) {
  const group = new THREE.Group();
  const shelfMat = material(SHELF_COLOR);
  for (const b of sceneData.shelf.boxes) group.add(box(b.size, b.center, shelfMat));
  const bin = sceneData.bin;
  const binGroup = new THREE.Group();
  binGroup.position.set(bin.center[0], bin.center[1], bin.center[2]);
  // See-through walls: a cylinder lying in the 1 m deep bin is visible from any camera.
  const binMat = new THREE.MeshLambertMaterial({ color: BIN_COLOR, side: THREE.DoubleSide,
    transparent: true, opacity: 0.28, depthWrite: false });
  const wallHeight = bin.height;
  const wall = new THREE.Mesh(
    new THREE.CylinderGeometry(bin.outer_radius, bin.outer_radius, wallHeight, 48, 1, true), binMat);
  wall.rotation.x = Math.PI / 2;
  wall.position.z = bin.z_min + wallHeight / 2;
  const inner = new THREE.Mesh(
    new THREE.CylinderGeometry(bin.inner_radius, bin.inner_radius, wallHeight, 48, 1, true),
    new THREE.MeshLambertMaterial({ color: 0x1f6a40, side: THREE.DoubleSide, transparent: true,
      opacity: 0.28, depthWrite: false }));
  inner.rotation.x = Math.PI / 2;
  inner.position.z = wall.position.z;
  const floor = new THREE.Mesh(new THREE.CylinderGeometry(bin.inner_radius, bin.inner_radius, bin.floor, 48),
    material(BIN_COLOR));
  floor.rotation.x = Math.PI / 2;
  floor.position.z = bin.z_min + bin.floor / 2;
  binGroup.add(wall, inner, floor);
  group.add(binGroup);
  const c = sceneData.cylinder;
  const cylGeom = new THREE.CylinderGeometry(c.radius, c.radius, c.length, 32);
  cylGeom.rotateX(Math.PI / 2);  // the target's axis is its local z
  const cylinder = new THREE.Mesh(cylGeom, material(CYLINDER_COLOR));
  cylinder.name = 'cylinder';
  group.add(cylinder);
  return { group, cylinder };
}

function formatDeg(rad) {
  const text = ((rad * 180) / Math.PI).toFixed(1);
  return text === '-0.0' ? '0.0' : text;
}

function main() {
  let data;
  try {
    data = readData();
  } catch (e) {
    message.textContent = `bad embedded data: ${e.message}`;
    return;
  }
  if (!data) {
    message.textContent = 'No telemetry embedded: open the page that `kr210ctl view` writes or serves.';
    return;
  }
  const tel = data.telemetry;
  const phases = data.phases;
  const safetyNames = ['ok', 'stopping', 'fault'];
  document.getElementById('source').textContent = data.source || '';
  const t0 = tel.t[0];
  const t1 = tel.t[tel.t.length - 1];
  document.getElementById('duration').textContent = (t1 - t0).toFixed(2);

  const view = document.getElementById('view');
  const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  renderer.setClearColor(0x1c2024);
  view.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  scene.add(new THREE.HemisphereLight(0xffffff, 0x404040, 1.6));
  const sun = new THREE.DirectionalLight(0xffffff, 1.6);
  sun.position.set(3, -4, 6);
  scene.add(sun);
  const grid = new THREE.GridHelper(8, 16, 0x556068, 0x394046);
  grid.rotation.x = Math.PI / 2;  // the grid lies in the floor plane z = 0
  scene.add(grid);
  scene.add(new THREE.AxesHelper(0.5));

  const robot = buildRobot(data.robot);
  robot.root.visible = params.get('hideArm') !== '1';
  scene.add(robot.root);
  const world = buildScene(data.scene);
  scene.add(world.group);

  const camera = new THREE.PerspectiveCamera(45, 1, 0.05, 100);
  camera.up.set(0, 0, 1);  // base_link is z-up
  const viewName = params.get('view') || 'front';
  const target = new THREE.Vector3(1.2, 0.7, 1.1);
  if (viewName === 'top') target.set(1.2, 0.7, 0.0);
  if (viewName === 'top') camera.position.set(1.2, 0.6, 9.0);
  else camera.position.set(-2.2, -3.9, 3.3);  // near enough that the cylinder in the bin shows
  const controls = new OrbitControls(camera, renderer.domElement);
  controls.target.copy(target);
  controls.update();

  const jointRows = [];
  const tbody = document.getElementById('joints');
  for (let k = 0; k < 6; ++k) {
    const tr = document.createElement('tr');
    tr.innerHTML = `<td>${k + 1}</td><td id="q-${k + 1}">-</td><td id="qcmd-${k + 1}">-</td>`;
    tbody.appendChild(tr);
    jointRows.push([tr.children[1], tr.children[2]]);
  }
  const el = (id) => document.getElementById(id);
  // Runs of a pick-and-place file: marks on the time bar and each run's result.
  const runs = data.runs || [];
  const runbar = el('runbar');
  const runList = el('runs');
  for (const r of runs) {
    const good = r.result === 'placed';
    const mark = document.createElement('div');
    mark.className = `run ${good ? 'good' : 'bad'}`;
    const span = Math.max(t1 - t0, 1e-9);
    mark.style.left = `${((r.t_start - t0) / span) * 100}%`;
    mark.style.width = `${Math.max(0.2, ((r.t_end - r.t_start) / span) * 100)}%`;
    mark.textContent = String(r.run);
    mark.title = `run ${r.run}: ${r.summary}`;
    mark.addEventListener('click', () => seek(r.t_end));
    runbar.appendChild(mark);
    const li = document.createElement('li');
    li.className = good ? 'good' : 'bad';
    li.textContent = `run ${r.run}${r.spawn ? ` (spawn ${r.spawn})` : ''}: ${r.summary}`;
    li.addEventListener('click', () => seek(r.t_end));
    runList.appendChild(li);
  }
  el('runs-box').hidden = runs.length === 0;
  runbar.hidden = runs.length === 0;
  // When each run first leaves idle: an idle after that is the arm stopped after the run ended.
  for (const r of runs) {
    r.firstActive = Infinity;
    for (let i = 0; i < tel.t.length; ++i) {
      if (tel.t[i] >= r.t_start - 1e-9 && tel.t[i] <= r.t_end + 1e-9 && phases[tel.phase[i]] !== 'idle') {
        r.firstActive = tel.t[i];
        break;
      }
    }
  }
  function runAt(time) {
    let found = null;
    for (const r of runs) if (time >= r.t_start - 1e-9) found = r;
    return found;
  }
  const scrub = el('scrub');
  const playButton = el('play');
  const speedSelect = el('speed');

  let time = t0;
  let playing = false;
  let scrubbing = false;  // the slider is the source of the time: do not write it back
  let lastFrame = null;
  let current = null;
  const tmp = new THREE.Vector3();

  function resize() {
    const w = Math.max(1, view.clientWidth);
    const h = Math.max(1, view.clientHeight);
    renderer.setSize(w, h, false);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
  }

  function apply(s) {
    for (let k = 0; k < robot.rotors.length; ++k) {
      const { rotor, axis } = robot.rotors[k];
      rotor.quaternion.setFromAxisAngle(axis, s.q[k]);
    }
    // Finger joint q from the inner gap: gap = gap_at_zero - 2 q; positive q closes.
    const g = data.robot.gripper;
    const fq = (g.gap_at_zero - s.opening) / 2;
    robot.right.position.y = g.right_finger_origin[1] + fq;
    robot.left.position.y = g.left_finger_origin[1] - fq;
    world.cylinder.visible = s.hasObj;
    world.cylinder.position.set(s.objPos[0], s.objPos[1], s.objPos[2]);
    world.cylinder.quaternion.set(s.objQuat[0], s.objQuat[1], s.objQuat[2], s.objQuat[3]);
    scene.updateMatrixWorld(true);
  }

  function show(s) {
    el('time').textContent = (s.time - t0).toFixed(3);
    const name = phases[s.phase] ?? `phase ${s.phase}`;
    const phaseEl = el('phase');
    phaseEl.textContent = name;
    phaseEl.dataset.phaseId = String(s.phase);
    phaseEl.classList.toggle('bad', name === 'failed' || name === 'stopping');
    const ended = runAt(s.time);
    if (ended && name === 'idle' && s.time > ended.firstActive && ended.result !== 'placed') {
      phaseEl.textContent = `idle: ${ended.result === 'refused' ? 'refused' : 'stopped after the failure'}`;
      phaseEl.classList.add('bad');
    }
    const safety = el('safety');
    safety.textContent = safetyNames[s.safety] ?? String(s.safety);
    safety.classList.toggle('bad', s.safety !== 0);
    el('gripper').textContent = `${s.holding ? 'holding' : 'empty'}, ${(s.opening * 1000).toFixed(0)} mm`;
    for (let k = 0; k < 6; ++k) {
      jointRows[k][0].textContent = formatDeg(s.q[k]);
      jointRows[k][1].textContent = formatDeg(s.qCmd[k]);
    }
    ['x', 'y', 'z'].forEach((c, k) => {
      el(`obj-${c}`).textContent = s.hasObj ? s.objPos[k].toFixed(3) : '-';
    });
    const run = runAt(s.time);
    const banner = el('result');
    banner.hidden = run === null;
    if (run) {
      banner.textContent = `run ${run.run} of ${runs.length}: ${run.summary}`;
      banner.className = run.result === 'placed' ? 'good' : 'bad';
      banner.dataset.run = String(run.run);
      banner.dataset.result = run.result;
      for (const [k, li] of [...runList.children].entries()) li.classList.toggle('current', k === runs.indexOf(run));
    }
    if (!scrubbing) scrub.value = String(Math.round(((s.time - t0) / Math.max(t1 - t0, 1e-9)) * 1000));
  }

  function seek(newTime) {
    time = Math.min(Math.max(newTime, t0), t1);
    current = stateAt(tel, time);
    apply(current);
    show(current);
    renderer.render(scene, camera);
  }

  function setPlaying(on) {
    playing = on;
    if (playing && time >= t1) seek(t0);
    playButton.textContent = playing ? 'Pause' : 'Play';
    lastFrame = null;
  }

  scrub.addEventListener('input', () => {
    scrubbing = true;
    seek(t0 + (Number(scrub.value) / 1000) * (t1 - t0));
    scrubbing = false;
  });
  playButton.addEventListener('click', () => setPlaying(!playing));
  window.addEventListener('keydown', (e) => {
    if (e.code === 'Space' && e.target === document.body) {
      e.preventDefault();
      setPlaying(!playing);
    }
  });
  window.addEventListener('resize', () => {
    resize();
    renderer.render(scene, camera);
  });

  function frame(now) {
    if (playing) {
      if (lastFrame !== null) {
        const dt = ((now - lastFrame) / 1000) * Number(speedSelect.value);
        seek(time + dt);
        if (time >= t1) setPlaying(false);
      }
      lastFrame = now;
    } else {
      renderer.render(scene, camera);
    }
    requestAnimationFrame(frame);
  }

  resize();
  // Opens on the outcome: the end of the file (or of ?run=N), unless ?t= says otherwise.
  const start = params.has('t') ? Number(params.get('t')) : NaN;
  const runParam = runs.find((r) => String(r.run) === params.get('run'));
  if (Number.isFinite(start)) seek(t0 + start);
  else if (runParam) seek(runParam.t_end);
  else seek(t1);
  requestAnimationFrame(frame);

  function worldPosition(obj) {
    obj.getWorldPosition(tmp);
    return [tmp.x, tmp.y, tmp.z];
  }

  // What the tests (and a curious user in the console) read back: the state shown, with the
  // positions taken from the drawn objects themselves, not from the data.
  window.kr210 = {
    ready: true,
    duration: t1 - t0,
    runs,
    samples: tel.t.length,
    seek: (seconds) => seek(t0 + seconds),
    play: () => setPlaying(true),
    pause: () => setPlaying(false),
    state: () => ({
      time: current.time - t0,
      phase: current.phase,
      phaseName: phases[current.phase] ?? null,
      run: runAt(current.time)?.run ?? null,
      result: el('result').hidden ? null : el('result').textContent,
      holding: current.holding,
      q: current.q.slice(),
      playing,
      armVisible: robot.root.visible,
      cylinder: worldPosition(world.cylinder),
      cylinderVisible: world.cylinder.visible,
      gripper: worldPosition(robot.gripper),
      bin: data.scene.bin,
    }),
    /** Page position [x, y] in CSS pixels where a world point [m] is drawn. */
    project: (p) => {
      const v = new THREE.Vector3(p[0], p[1], p[2]).project(camera);
      const r = renderer.domElement.getBoundingClientRect();
      return [r.left + ((v.x + 1) / 2) * r.width, r.top + ((1 - v.y) / 2) * r.height];
    },
  };
}

main();
