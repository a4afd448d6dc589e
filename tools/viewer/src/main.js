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
import { stateAt } from './replay.js';
import { buildRobot, buildScene, createStage, poseRobot } from './scene.js';

const params = new URLSearchParams(window.location.search);
const message = document.getElementById('message');

function readData() {
  const node = document.getElementById('kr210-data');
  if (!node) return null;
  return JSON.parse(node.textContent);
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
  const stage = createStage(view, params.get('view') || 'front');
  const { renderer, scene, camera } = stage;
  const robot = buildRobot(data.robot);
  robot.root.visible = params.get('hideArm') !== '1';
  scene.add(robot.root);
  const world = buildScene(data.scene);
  scene.add(world.group);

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

  const resize = stage.resize;

  function apply(s) {
    poseRobot(robot, data.robot, s.q, s.opening);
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
      obstacles: world.group.children.filter((o) => o.name.startsWith('obstacle.')).map((o) => o.name),
    }),
    /** Page position [x, y] in CSS pixels where a world point [m] is drawn. */
    project: stage.project,
  };
}

main();
