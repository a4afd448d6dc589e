// The pendant's dead-man for jogging, without DOM or three.js so that it runs in node's tests.
// A jog runs only while its button is held: press() sends the jog command at once and renews it
// every RENEW_MS (the server stops a jog that is not renewed within 200 ms, API contract v1);
// release() stops the renewals and sends {"mode":"stop"} so the arm stops at once instead of
// 200 ms later. The page calls release() on pointer up, on leaving the button, on losing focus or
// visibility, and when the state stream drops. A failed jog request (409: not enabled, a fault)
// releases too and reports the error: the pendant never keeps renewing a refused jog. Requests go
// one at a time and in order, so the stop is always the last thing the server hears.

/** Interval between jog renewals [ms]; the server's dead-man allows 200 ms. */
export const RENEW_MS = 100;

export class Deadman {
  /**
   * @param send     async (body) => any: POSTs body to /api/v1/jog; rejects on an error answer
   * @param options  { onError(error), onChange(active), setInterval, clearInterval, renewMs }
   */
  constructor(send, options = {}) {
    this.send = send;
    this.onError = options.onError ?? (() => {});
    this.onChange = options.onChange ?? (() => {});
    this.setInterval = options.setInterval ?? ((f, ms) => setInterval(f, ms));
    this.clearInterval = options.clearInterval ?? ((id) => clearInterval(id));
    this.renewMs = options.renewMs ?? RENEW_MS;
    this.command = null;
    this.timer = null;
    this.sent = 0;  // jog requests sent (renewals included), for the page's readout and tests
    this.skipped = 0;  // renewals left out because the previous request had not been answered
    // One request at a time, in order: a renewal still on its way must never reach the server
    // after the stop (it would restart the jog for another 200 ms).
    this.inFlight = false;
    this.chain = Promise.resolve();
  }

  /** Queues `body` behind the request in flight; resolves or rejects with its answer. */
  queue(body) {
    const p = this.chain.then(() => this.send(body));
    this.chain = p.catch(() => {});
    return p;
  }

  get active() {
    return this.command !== null;
  }

  /** Starts jogging with `command` (a jog body), replacing the one held before. */
  press(command) {
    if (this.timer !== null) this.clearInterval(this.timer);
    this.command = command;
    this.timer = this.setInterval(() => this.renew(), this.renewMs);
    this.onChange(true);
    this.renew();
  }

  /** Stops jogging; sends the stop command when a jog was held. Idempotent. */
  release() {
    if (this.command === null) return;
    this.clearInterval(this.timer);
    this.timer = null;
    this.command = null;
    this.onChange(false);
    this.queue({ mode: 'stop' }).catch((e) => this.onError(e));
  }

  renew() {
    const command = this.command;
    if (command === null) return;
    if (this.inFlight) {
      // The last renewal is not answered yet: sending more would only queue up behind it.
      this.skipped += 1;
      return;
    }
    this.sent += 1;
    this.inFlight = true;
    this.queue(command)
      .catch((e) => {
        // Only the jog that failed is released: a newer press keeps running.
        if (this.command === command) this.release();
        this.onError(e);
      })
      .finally(() => {
        this.inFlight = false;
      });
  }
}

/** The jog body for joint `axis` (0..5) at `speed` percent of the jog limit, with its sign. */
export function jointJog(axis, direction, speedPercent) {
  return { mode: 'joint', axis, speed: direction * clampSpeed(speedPercent) };
}

/**
 * The jog body for a Cartesian jog along (linear) or about (angular) axis 0..2 of `frame`
 * ('base' or 'tool') at `speed` percent, with its sign.
 */
export function cartesianJog(frame, kind, axis, direction, speedPercent) {
  const linear = [0, 0, 0];
  const angular = [0, 0, 0];
  (kind === 'angular' ? angular : linear)[axis] = direction * clampSpeed(speedPercent);
  return { mode: 'cartesian', frame, linear, angular };
}

function clampSpeed(p) {
  const v = Number(p);
  if (!Number.isFinite(v)) return 10;
  return Math.min(100, Math.max(1, v));
}
