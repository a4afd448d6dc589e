// Telemetry replay model: time lookup and interpolation over the samples that kr210ctl view
// embeds (see data.md in this folder for the JSON layout). No three.js here, so it stays testable
// and independent of the drawing.

/** Index i of the last sample with t[i] <= time (0 before the start). */
export function sampleIndex(t, time) {
  let lo = 0;
  let hi = t.length - 1;
  if (hi < 0 || time <= t[0]) return 0;
  if (time >= t[hi]) return hi;
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if (t[mid] <= time) lo = mid;
    else hi = mid;
  }
  return lo;
}

function lerp(a, b, f) {
  return a + (b - a) * f;
}

/** Normalised quaternion slerp of [x, y, z, w] arrays. */
export function slerp(a, b, f) {
  let [bx, by, bz, bw] = b;
  let dot = a[0] * bx + a[1] * by + a[2] * bz + a[3] * bw;
  if (dot < 0) {
    dot = -dot;
    bx = -bx;
    by = -by;
    bz = -bz;
    bw = -bw;
  }
  let wa;
  let wb;
  if (dot > 0.9995) {
    wa = 1 - f;
    wb = f;
  } else {
    const theta = Math.acos(Math.min(1, dot));
    const s = Math.sin(theta);
    wa = Math.sin((1 - f) * theta) / s;
    wb = Math.sin(f * theta) / s;
  }
  const q = [wa * a[0] + wb * bx, wa * a[1] + wb * by, wa * a[2] + wb * bz, wa * a[3] + wb * bw];
  const n = Math.hypot(q[0], q[1], q[2], q[3]) || 1;
  return q.map((v) => v / n);
}

/** The state of the run at `time` [s]: joints and cylinder interpolated, discrete values held. */
export function stateAt(tel, time) {
  const n = tel.t.length;
  const i = sampleIndex(tel.t, time);
  const j = Math.min(i + 1, n - 1);
  const span = tel.t[j] - tel.t[i];
  const f = span > 0 ? Math.min(1, Math.max(0, (time - tel.t[i]) / span)) : 0;
  const q = [];
  const qCmd = [];
  for (let k = 0; k < 6; ++k) {
    q.push(lerp(tel.q[6 * i + k], tel.q[6 * j + k], f));
    qCmd.push(lerp(tel.q_cmd[6 * i + k], tel.q_cmd[6 * j + k], f));
  }
  const o = (s, k) => tel.obj[7 * s + k];
  const objPos = [0, 1, 2].map((k) => lerp(o(i, k), o(j, k), f));
  const qa = [3, 4, 5, 6].map((k) => o(i, k));
  const qb = [3, 4, 5, 6].map((k) => o(j, k));
  // A zero quaternion means the backend has no object pose (see the telemetry contract).
  const hasObj = Math.hypot(...qa) > 0.5;
  const objQuat = hasObj ? slerp(qa, qb, f) : [0, 0, 0, 1];
  return {
    time: Math.min(Math.max(time, tel.t[0]), tel.t[n - 1]),
    index: i,
    phase: tel.phase[i],
    safety: tel.safety[i],
    holding: tel.holding[i],
    opening: lerp(tel.opening[i], tel.opening[j], f),
    q,
    qCmd,
    hasObj,
    objPos,
    objQuat,
  };
}
