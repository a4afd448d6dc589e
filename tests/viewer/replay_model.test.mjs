// Unit tests of the replay's time lookup and interpolation (tools/viewer/src/replay.js), in node
// without a browser.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { sampleIndex, slerp, stateAt } from '../../tools/viewer/src/replay.js';

const tel = {
  t: [0, 0.02, 0.04, 0.1],
  phase: [0, 1, 1, 9],
  safety: [0, 0, 2, 0],
  holding: [0, 1, 1, 0],
  opening: [0.14, 0.12, 0.1, 0.1],
  q: [0, 0, 0, 0, 0, 0, 1, 2, 3, 4, 5, 6, 2, 4, 6, 8, 10, 12, 2, 4, 6, 8, 10, 12],
  q_cmd: Array(24).fill(0.5),
  // Rotation about z by 0 then 90 degrees; the last sample has no object pose (zeros).
  obj: [1, 2, 3, 0, 0, 0, 1, 1, 2, 3, 0, 0, Math.SQRT1_2, Math.SQRT1_2, 3, 2, 1, 0, 0, Math.SQRT1_2,
    Math.SQRT1_2, 0, 0, 0, 0, 0, 0, 0],
};

test('sampleIndex finds the last sample at or before a time, clamped to the run', () => {
  assert.equal(sampleIndex(tel.t, -1), 0);
  assert.equal(sampleIndex(tel.t, 0), 0);
  assert.equal(sampleIndex(tel.t, 0.019), 0);
  assert.equal(sampleIndex(tel.t, 0.02), 1);
  assert.equal(sampleIndex(tel.t, 0.05), 2);
  assert.equal(sampleIndex(tel.t, 0.1), 3);
  assert.equal(sampleIndex(tel.t, 5), 3);
});

test('joints are interpolated linearly, discrete columns held from the earlier sample', () => {
  const s = stateAt(tel, 0.01);
  assert.deepEqual(s.q.map((v) => +v.toFixed(12)), [0.5, 1, 1.5, 2, 2.5, 3]);
  assert.equal(s.phase, 0);
  assert.equal(s.holding, 0);
  assert.ok(Math.abs(s.opening - 0.13) < 1e-12);
  const t = stateAt(tel, 0.03);
  assert.equal(t.phase, 1);
  assert.equal(t.safety, 0);
  assert.equal(stateAt(tel, 0.04).safety, 2);
});

test('the object pose is slerped, and a zero quaternion means no object', () => {
  const s = stateAt(tel, 0.01);
  assert.ok(s.hasObj);
  assert.deepEqual(s.objPos, [1, 2, 3]);
  const angle = 2 * Math.atan2(s.objQuat[2], s.objQuat[3]);
  assert.ok(Math.abs(angle - Math.PI / 4) < 1e-9, `half-way rotation ${angle}`);
  assert.ok(Math.abs(Math.hypot(...s.objQuat) - 1) < 1e-12);
  assert.equal(stateAt(tel, 0.1).hasObj, false);
});

test('slerp takes the short way and stays normalised', () => {
  const q = slerp([0, 0, 0, 1], [0, 0, 0, -1], 0.5);  // the same rotation, opposite sign
  assert.ok(Math.abs(Math.abs(q[3]) - 1) < 1e-12);
  const r = slerp([0, 0, 0, 1], [0, 0, 1, 0], 0.25);
  assert.ok(Math.abs(Math.hypot(...r) - 1) < 1e-12);
  assert.ok(Math.abs(2 * Math.atan2(r[2], r[3]) - Math.PI / 4) < 1e-9);
});
