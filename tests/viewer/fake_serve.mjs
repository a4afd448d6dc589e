// A stand-in for `kr210ctl serve` in the pendant's page-level checks only (the dead-man's timing
// as the browser sends it, the buttons' requests, the fault box): it serves the built pendant,
// GET /api/v1/model from the given geometry, and a state stream whose joints it integrates from
// the jogs it receives, with the same 200 ms dead-man as the contract. It records every API
// request with its arrival time. The end-to-end test runs against the real server
// (pendant.test.mjs); nothing here stands in for it there.
import { createServer } from 'node:http';
import { createHash } from 'node:crypto';
import { readFileSync } from 'node:fs';

const GUID = '258EAFA5-E914-47DA-95CA-C5AB0DC85B11';

function frame(text) {
  const payload = Buffer.from(text);
  const n = payload.length;
  const head = n < 126 ? Buffer.from([0x81, n])
    : n < 65536 ? Buffer.from([0x81, 126, n >> 8, n & 255])
      : Buffer.concat([Buffer.from([0x81, 127]), (() => {
        const b = Buffer.alloc(8);
        b.writeBigUInt64BE(BigInt(n));
        return b;
      })()]);
  return Buffer.concat([head, payload]);
}

/** Starts the fake on 127.0.0.1 (a free port); resolves to { url, requests, state, close }. */
export function startFakeServe({ pagePath, model }) {
  const page = readFileSync(pagePath);
  const requests = [];
  const sockets = new Set();
  const state = {
    enabled: false,
    fault: null,
    q: [0, -Math.PI / 2, Math.PI / 2, 0, 0, 0],
    jog: null,
    jogUntil: 0,
    cycle: 0,
  };
  const status = () => ({
    api: 1, backend: 'fake', enabled: state.enabled, safety: state.fault ? 'fault' : 'ok',
    phase: state.jog ? 'jog' : 'idle', motion: state.jog ? 'jog' : 'idle',
    joints: { position: state.q.slice(), velocity: [0, 0, 0, 0, 0, 0] },
    tcp: { xyz: [1, 0, 1], rpy: [0, 0, 0] }, gripper: { width: 0.1, closed: false, holding: false },
    fault: state.fault, job: null, cycle: state.cycle, t_s: state.cycle * 0.004,
  });
  const tick = setInterval(() => {
    state.cycle += 5;
    const now = Date.now();
    if (state.jog && now > state.jogUntil) state.jog = null;  // the dead-man
    if (state.jog && state.jog.mode === 'joint') state.q[state.jog.axis] += 0.02 * 0.5 * (state.jog.speed / 100);
    const text = JSON.stringify({ type: 'state', ...status() });
    for (const s of sockets) s.write(frame(text));
  }, 20);

  const server = createServer((req, res) => {
    let body = '';
    req.on('data', (c) => {
      body += c;
    });
    req.on('end', () => {
      const url = new URL(req.url, 'http://x');
      const send = (code, obj) => {
        res.writeHead(code, { 'Content-Type': 'application/json' });
        res.end(JSON.stringify(obj));
      };
      if (req.method === 'GET' && (url.pathname === '/' || url.pathname === '/pendant/' ||
          url.pathname === '/pendant/index.html')) {
        res.writeHead(200, { 'Content-Type': 'text/html; charset=utf-8' });
        res.end(page);
        return;
      }
      if (!url.pathname.startsWith('/api/v1/')) return send(404, { error: 'not found' });
      const path = url.pathname.slice('/api/v1/'.length);
      let json = null;
      try {
        json = body ? JSON.parse(body) : null;
      } catch {
        return send(400, { error: 'bad JSON' });
      }
      requests.push({ t: performance.now(), method: req.method, path, body: json });
      if (req.method === 'GET' && path === 'model') return send(200, model);
      if (req.method === 'GET' && path === 'status') return send(200, status());
      if (req.method !== 'POST') return send(405, { error: 'method' });
      if (path === 'enable') {
        if (state.fault) return send(409, { error: 'fault active: acknowledge first' });
        state.enabled = true;
        return send(200, { ok: true });
      }
      if (path === 'disable') {
        state.enabled = false;
        state.jog = null;
        return send(200, { ok: true });
      }
      if (path === 'acknowledge') {
        state.fault = null;
        return send(200, { ok: true });
      }
      if (path === 'jog') {
        if (json.mode === 'stop') {
          state.jog = null;
          return send(200, { ok: true });
        }
        if (!state.enabled) return send(409, { error: 'not enabled' });
        state.jog = json;
        state.jogUntil = Date.now() + 200;
        return send(200, { ok: true });
      }
      if (path === 'pick-place') return send(202, { job: 7 });
      return send(200, { ok: true });
    });
  });
  server.on('upgrade', (req, socket) => {
    const url = new URL(req.url, 'http://x');
    if (url.pathname !== '/api/v1/stream') {
      socket.destroy();
      return;
    }
    const accept = createHash('sha1').update(req.headers['sec-websocket-key'] + GUID).digest('base64');
    socket.write('HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n' +
      `Sec-WebSocket-Accept: ${accept}\r\n\r\n`);
    sockets.add(socket);
    socket.on('close', () => sockets.delete(socket));
    socket.on('error', () => sockets.delete(socket));
    socket.on('data', () => {});  // the page sends nothing but a close
  });
  return new Promise((resolve) => {
    server.listen(0, '127.0.0.1', () => {
      resolve({
        url: `http://127.0.0.1:${server.address().port}/`,
        requests,
        state,
        /** Drops every stream connection (the page must see the stream go down). */
        dropStreams: () => {
          for (const s of sockets) s.destroy();
        },
        close: () => new Promise((r) => {
          clearInterval(tick);
          for (const s of sockets) s.destroy();
          server.close(r);
        }),
      });
    });
  });
}
