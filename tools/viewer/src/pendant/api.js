// The pendant's client of the control-plane API v1 (docs/api/openapi.yaml; BRIEF contract), and
// the text it shows for the state. No DOM or three.js here, so node's tests run it.
//
// Loopback peers need no token. A page opened from another host takes the token from the URL
// (?token=T, kept in sessionStorage by the page and removed from the address bar) and sends it as
// "Authorization: Bearer T" on requests and as ?token=T on the WebSocket (browsers cannot set
// headers on a WebSocket).

export class ApiError extends Error {
  constructor(status, message) {
    super(message);
    this.status = status;
  }
}

export class Api {
  /** base: the origin, e.g. "http://127.0.0.1:8210"; fetchImpl for tests. */
  constructor(base, token = '', fetchImpl = globalThis.fetch.bind(globalThis)) {
    this.base = base;
    this.token = token;
    this.fetch = fetchImpl;
  }

  headers(json) {
    const h = {};
    if (json) h['Content-Type'] = 'application/json';
    if (this.token) h.Authorization = `Bearer ${this.token}`;
    return h;
  }

  async request(method, path, body) {
    const init = { method, headers: this.headers(body !== undefined), cache: 'no-store' };
    if (body !== undefined) init.body = JSON.stringify(body);
    const res = await this.fetch(`${this.base}/api/v1/${path}`, init);
    const text = await res.text();
    let data = null;
    try {
      data = text ? JSON.parse(text) : null;
    } catch {
      data = null;
    }
    if (!res.ok) {
      const why = data && typeof data.error === 'string' ? data.error : text || res.statusText;
      throw new ApiError(res.status, `${method} /api/v1/${path}: ${res.status} ${why}`);
    }
    return data;
  }

  get(path) {
    return this.request('GET', path);
  }

  post(path, body = {}) {
    return this.request('POST', path, body);
  }
}

/** The WebSocket address of the state stream at `rate` [Hz] for a page at `location`. */
export function streamUrl(location, rate, token = '') {
  const scheme = location.protocol === 'https:' ? 'wss:' : 'ws:';
  let url = `${scheme}//${location.host}/api/v1/stream?rate=${rate}`;
  if (token) url += `&token=${encodeURIComponent(token)}`;
  return url;
}

/** One line for a fault object of the status (null for none). */
/**
 * The status's "recovering" (after an acknowledged collision, until the arm is clear again) as one
 * line saying what is in contact and how to get out; null when not recovering.
 */
export function describeRecovering(r) {
  if (!r) return null;
  const mm = Number.isFinite(r.clearance_m) ? `${(r.clearance_m * 1000).toFixed(1)} mm` : '?';
  const need = Number.isFinite(r.required_m) ? `${(r.required_m * 1000).toFixed(0)} mm` : 'the clearance';
  return `${r.link} is ${mm} from ${r.object} (needs ${need}): jog or move away from it; ` +
    `only motions that increase the clearance run, at most at ${r.speed_pct ?? 10} %`;
}

export function describeFault(fault) {
  if (!fault) return null;
  const parts = [fault.reason || 'fault'];
  const joint = Number.isInteger(fault.joint) && fault.joint >= 0;
  if (joint) parts.push(`joint ${fault.joint + 1}`);
  // value and limit mean something for a joint's fault, or when the server filled them in.
  if (Number.isFinite(fault.value) && Number.isFinite(fault.limit) && (joint || fault.value !== 0 || fault.limit !== 0)) {
    parts.push(`value ${fmt(fault.value)}, limit ${fmt(fault.limit)}`);
  }
  if (fault.part) parts.push(`part ${fault.part}`);
  if (fault.obstacle) parts.push(`obstacle ${fault.obstacle}`);
  let text = parts.join(', ');
  if (fault.message) text += `: ${fault.message}`;
  return text;
}

function fmt(v) {
  return Math.abs(v) >= 100 ? v.toFixed(0) : v.toPrecision(4);
}

/** Degrees with one decimal for a joint angle [rad]; "-0.0" shows as "0.0". */
export function formatDeg(rad) {
  const text = ((rad * 180) / Math.PI).toFixed(1);
  return text === '-0.0' ? '0.0' : text;
}

/**
 * Checks a state message (type "state" of the stream, or GET /status) enough to draw it: six
 * finite joint positions. Returns an error text, or null when it is usable.
 */
export function stateProblem(s) {
  const q = s && s.joints && s.joints.position;
  if (!Array.isArray(q) || q.length !== 6) return 'no joints.position[6]';
  if (!q.every(Number.isFinite)) return 'a joint position is not a number';
  return null;
}

/**
 * Reads a pick-place target typed as three numbers [m]; returns [x, y, z] or throws an Error
 * that names the field.
 */
export function parseTarget(texts) {
  return ['x', 'y', 'z'].map((name, k) => {
    const t = String(texts[k] ?? '').trim();
    const v = Number(t);
    if (t === '' || !Number.isFinite(v)) throw new Error(`pick-place target ${name}: "${t}" is not a number [m]`);
    if (Math.abs(v) > 10) throw new Error(`pick-place target ${name}: ${v} m is out of reach (metres, not mm?)`);
    return v;
  });
}
