// Unit tests of the pendant's dead-man and API client (tools/viewer/src/pendant/deadman.js,
// api.js), in node without a browser or a server: a fake clock drives the renewals.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { Deadman, RENEW_MS, cartesianJog, jointJog } from '../../tools/viewer/src/pendant/deadman.js';
import { Api, ApiError, describeFault, parseTarget, stateProblem, streamUrl } from '../../tools/viewer/src/pendant/api.js';

const settle = () => new Promise((r) => setImmediate(r));

/** A manual clock for setInterval: tick(ms) runs what falls due. */
function fakeClock() {
  let now = 0;
  let next = 1;
  const timers = new Map();
  return {
    setInterval: (f, ms) => {
      const id = next++;
      timers.set(id, { f, ms, due: now + ms });
      return id;
    },
    clearInterval: (id) => timers.delete(id),
    /** Runs the timers due within `ms`, letting the requests they start be answered in between. */
    async tick(ms) {
      const end = now + ms;
      for (;;) {
        let first = null;
        for (const [id, t] of timers) if (t.due <= end && (!first || t.due < first[1].due)) first = [id, t];
        if (!first) break;
        now = first[1].due;
        first[1].due += first[1].ms;
        first[1].f();
        await settle();
      }
      now = end;
    },
    get pending() {
      return timers.size;
    },
  };
}


test('a held jog is sent at once and renewed well inside the 200 ms dead-man', async () => {
  assert.ok(RENEW_MS < 200 && RENEW_MS >= 20, `renewal ${RENEW_MS} ms`);
  const clock = fakeClock();
  const sent = [];
  const d = new Deadman(async (b) => sent.push(b), clock);
  d.press(jointJog(2, +1, 30));
  await settle();
  assert.deepEqual(sent, [{ mode: 'joint', axis: 2, speed: 30 }]);
  await clock.tick(1000);
  await settle();
  // 1 s held: the first request plus one renewal every RENEW_MS.
  assert.equal(sent.length, 1 + Math.floor(1000 / RENEW_MS));
  assert.ok(d.active);
});

test('release stops the renewals and sends one stop; a second release sends nothing', async () => {
  const clock = fakeClock();
  const sent = [];
  const changes = [];
  const d = new Deadman(async (b) => sent.push(b), { ...clock, onChange: (a) => changes.push(a) });
  d.press(jointJog(0, -1, 50));
  await clock.tick(250);
  d.release();
  d.release();
  await settle();
  const n = sent.length;
  assert.deepEqual(sent[n - 1], { mode: 'stop' });
  assert.equal(sent.filter((b) => b.mode === 'stop').length, 1);
  await clock.tick(1000);
  await settle();
  assert.equal(sent.length, n, 'no renewal after the release');
  assert.equal(clock.pending, 0);
  assert.deepEqual(changes, [true, false]);
  assert.equal(d.active, false);
});

test('a refused jog (409) is released and reported, not renewed', async () => {
  const clock = fakeClock();
  const errors = [];
  let calls = 0;
  const d = new Deadman(async (b) => {
    calls += 1;
    if (b.mode !== 'stop') throw new ApiError(409, 'not enabled');
  }, { ...clock, onError: (e) => errors.push(e.message) });
  d.press(jointJog(1, 1, 10));
  await settle();
  await settle();
  assert.equal(d.active, false);
  assert.deepEqual(errors, ['not enabled']);
  await clock.tick(1000);
  await settle();
  assert.equal(calls, 2, 'the jog and one stop, nothing after');
});

test('pressing another button replaces the held jog with one timer', async () => {
  const clock = fakeClock();
  const sent = [];
  const d = new Deadman(async (b) => sent.push(b), clock);
  d.press(jointJog(0, 1, 10));
  d.press(jointJog(5, -1, 10));
  assert.equal(clock.pending, 1);
  await settle();
  await clock.tick(RENEW_MS);
  await settle();
  assert.deepEqual(sent.at(-1), { mode: 'joint', axis: 5, speed: -10 });
});

test('jog bodies follow the API contract and clamp the speed to 1..100 percent', () => {
  assert.deepEqual(jointJog(3, -1, 250), { mode: 'joint', axis: 3, speed: -100 });
  assert.deepEqual(jointJog(3, 1, 0), { mode: 'joint', axis: 3, speed: 1 });
  assert.deepEqual(cartesianJog('tool', 'angular', 2, -1, 40),
    { mode: 'cartesian', frame: 'tool', linear: [0, 0, 0], angular: [0, 0, -40] });
  assert.deepEqual(cartesianJog('base', 'linear', 0, 1, 15),
    { mode: 'cartesian', frame: 'base', linear: [15, 0, 0], angular: [0, 0, 0] });
});

test('the API client sends JSON with the bearer token and turns error answers into ApiError', async () => {
  const calls = [];
  const fake = async (url, init) => {
    calls.push({ url, init });
    if (url.endsWith('/enable')) return new Response('{"ok":true}', { status: 200 });
    return new Response('{"error":"fault active: acknowledge first"}', { status: 409 });
  };
  const api = new Api('http://10.0.0.5:8210', 'T0K', fake);
  assert.deepEqual(await api.post('enable'), { ok: true });
  assert.equal(calls[0].url, 'http://10.0.0.5:8210/api/v1/enable');
  assert.equal(calls[0].init.headers.Authorization, 'Bearer T0K');
  assert.equal(calls[0].init.headers['Content-Type'], 'application/json');
  assert.equal(calls[0].init.body, '{}');
  await assert.rejects(api.post('jog', { mode: 'stop' }), (e) => e instanceof ApiError && e.status === 409 &&
    /409 fault active: acknowledge first/.test(e.message));
  const local = new Api('http://127.0.0.1:8210', '', fake);
  await local.post('enable');
  assert.equal(calls[2].init.headers.Authorization, undefined);
});

test('stream address, fault text, state check and typed targets', () => {
  assert.equal(streamUrl({ protocol: 'http:', host: '127.0.0.1:8210' }, 30), 'ws://127.0.0.1:8210/api/v1/stream?rate=30');
  assert.equal(streamUrl({ protocol: 'https:', host: 'cell:1' }, 5, 'a b'), 'wss://cell:1/api/v1/stream?rate=5&token=a%20b');
  assert.equal(describeFault(null), null);
  assert.equal(describeFault({ reason: 'joint_limit', joint: 2, value: 2.5, limit: 2.4436, message: 'beyond the limit' }),
    'joint_limit, joint 3, value 2.500, limit 2.444: beyond the limit');
  assert.equal(describeFault({ reason: 'command_fault', joint: -1, value: 0, limit: 0, message: 'injected', part: '', obstacle: '' }),
    'command_fault: injected');
  assert.equal(stateProblem({ joints: { position: [0, 0, 0, 0, 0, 0] } }), null);
  assert.match(stateProblem({ joints: { position: [0, 0] } }), /position\[6\]/);
  assert.match(stateProblem({ joints: { position: [0, 0, 0, 0, 0, null] } }), /not a number/);
  assert.deepEqual(parseTarget(['1.2', ' 0.5', '0.9 ']), [1.2, 0.5, 0.9]);
  assert.throws(() => parseTarget(['1', '', '2']), /target y: "" is not a number/);
  assert.throws(() => parseTarget(['1200', '0', '0']), /target x: 1200 m is out of reach/);
});

test('one jog request at a time: renewals wait for the answer and the stop comes last', async () => {
  const clock = fakeClock();
  const order = [];
  const pending = [];
  const d = new Deadman((b) => new Promise((resolve) => {
    order.push(b.mode);
    pending.push(resolve);
  }), clock);
  d.press(jointJog(0, 1, 10));
  await settle();
  await clock.tick(3 * RENEW_MS);  // the first request is still unanswered: no second one goes out
  await settle();
  assert.equal(order.length, 1);
  assert.equal(d.skipped, 3);
  d.release();
  await settle();
  assert.equal(order.length, 1, 'the stop waits behind the jog in flight');
  pending.shift()();
  await settle();
  await settle();
  assert.deepEqual(order, ['joint', 'stop']);
});
