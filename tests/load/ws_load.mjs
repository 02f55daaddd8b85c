// WebSocket load client for /api/v1/stream (Node 20 has no WebSocket client; no npm package):
//   node tests/load/ws_load.mjs ws://127.0.0.1:PORT/api/v1/stream [--clients 50] [--duration 20]
//        [--rate 20] [--warmup 2]
// Opens C connections (RFC 6455 over node:net: HTTP upgrade, masked client frames, fragmented
// server messages reassembled), each subscribing to `vehicles` at --rate Hz. After --warmup s it
// counts, per client, every `vehicles` update: how many, the gaps in `snapshot_seq` (snapshots the
// server published but this client never got: coalesced into a later frame by the rate limit or
// the latest-value slot), and the age of each frame at receipt = receive time − the snapshot's
// publish time (`last_seen_ms` of its vehicles, unix ms; same machine, same clock). Also the sim's
// pace: simulated seconds per wall second seen in the frames. Prints one JSON line. WS_TRACE=1
// also prints "receive-ms snapshot_seq" per frame on stderr (how the frames bunch up).
import net from 'node:net';
import crypto from 'node:crypto';

const args = process.argv.slice(2);
const opt = (name, def) => { const i = args.indexOf(`--${name}`); return i >= 0 ? Number(args[i + 1]) : def; };
const url = new URL(args.find((a) => a.startsWith('ws')));
const C = opt('clients', 50), duration = opt('duration', 20) * 1000, rate = opt('rate', 20), warmup = opt('warmup', 2) * 1000;

function frame(text) {  // one masked text frame (client → server frames must be masked)
  const payload = Buffer.from(text);
  const mask = crypto.randomBytes(4);
  const len = payload.length;
  const head = len < 126 ? Buffer.from([0x81, 0x80 | len]) : Buffer.from([0x81, 0x80 | 126, len >> 8, len & 255]);
  const body = Buffer.alloc(len);
  for (let i = 0; i < len; i++) body[i] = payload[i] ^ mask[i & 3];
  return Buffer.concat([head, mask, body]);
}

const start = Date.now();
const measureFrom = start + warmup, measureTo = start + warmup + duration;
const ages = [];
const clients = [];

function client(k) {
  return new Promise((resolve) => {
    const st = { frames: 0, gaps: 0, lastSnap: null, bytes: 0, first: null, last: null, closed: null };
    clients.push(st);
    const s = net.connect({ host: url.hostname, port: Number(url.port) });
    let buf = Buffer.alloc(0), upgraded = false, parts = [];
    s.on('connect', () => {
      const key = crypto.randomBytes(16).toString('base64');
      s.write(`GET ${url.pathname} HTTP/1.1\r\nHost: ${url.host}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n` +
        `Sec-WebSocket-Key: ${key}\r\nSec-WebSocket-Version: 13\r\n\r\n`);
    });
    // Cheap parsing, so that the client is not what limits the rate: a vehicles frame is
    // {"seq":N,"data":{"run_id":..,"run_status":..,"scenario":..,"sim_time_s":..,"snapshot_seq":..,
    // "vehicles":[{...,"last_seen_ms":..}, ...]},"topic":"vehicles","type":"update"} (keys sorted),
    // so its first 600 and last 40 bytes carry everything measured; small messages are parsed.
    const onMessage = (raw) => {
      const now = Date.now();
      if (raw.length < 4096) {
        const m = JSON.parse(raw.toString());
        if (m.type === 'hello') s.write(frame(JSON.stringify({ type: 'subscribe', topic: 'vehicles', max_rate_hz: rate })));
        if (m.topic !== 'vehicles' || !m.data || !m.data.vehicles) return;
      }
      const tail = raw.subarray(raw.length - 40).toString();
      if (!tail.includes('"topic":"vehicles"')) return;
      const head = raw.subarray(0, 600).toString();
      const snap = Number(/"snapshot_seq":(\d+)/.exec(head)[1]);
      if (now < measureFrom) { st.lastSnap = snap; return; }
      if (now > measureTo) { s.end(); return; }
      st.frames++;
      st.bytes += raw.length;
      if (st.lastSnap != null && snap > st.lastSnap + 1) st.gaps += snap - st.lastSnap - 1;
      st.lastSnap = snap;
      if (process.env.WS_TRACE) console.error(now % 100000, snap);
      const seen = /"last_seen_ms":(\d+)/.exec(head);
      if (seen) ages.push(now - Number(seen[1]));
      const p = { wall: now, sim: Number(/"sim_time_s":([-0-9.e+]+)/.exec(head)[1]) };
      if (!st.first) st.first = p;
      st.last = p;
    };
    s.on('data', (d) => {
      buf = buf.length ? Buffer.concat([buf, d]) : d;
      if (!upgraded) {
        const h = buf.indexOf('\r\n\r\n');
        if (h < 0) return;
        if (!/^HTTP\/1\.1 101/.test(buf.subarray(0, h).toString())) { st.closed = 'upgrade refused'; s.destroy(); return; }
        upgraded = true;
        buf = buf.subarray(h + 4);
      }
      for (;;) {
        if (buf.length < 2) return;
        const fin = buf[0] & 0x80, op = buf[0] & 0x0f;
        let len = buf[1] & 0x7f, off = 2;
        if (len === 126) { if (buf.length < 4) return; len = buf.readUInt16BE(2); off = 4; }
        else if (len === 127) { if (buf.length < 10) return; len = Number(buf.readBigUInt64BE(2)); off = 10; }
        if (buf.length < off + len) return;
        const payload = buf.subarray(off, off + len);
        buf = buf.subarray(off + len);
        if (op === 8) { st.closed = `close ${len >= 2 ? payload.readUInt16BE(0) : ''}`; s.end(); return; }
        if (op === 9 || op === 10) continue;  // ping / pong
        parts.push(Buffer.from(payload));
        if (fin) { const msg = parts.length === 1 ? parts[0] : Buffer.concat(parts); parts = []; onMessage(msg); }
      }
    });
    s.on('error', (e) => { st.closed = String(e.code || e.message); resolve(); });
    s.on('close', () => resolve());
    setTimeout(() => s.destroy(), warmup + duration + 3000);
  });
}

const cpu0 = process.cpuUsage();
await Promise.all(Array.from({ length: C }, (_, k) => client(k)));
const cpu = process.cpuUsage(cpu0);
ages.sort((a, b) => a - b);
const q = (p) => (ages.length ? ages[Math.min(ages.length - 1, Math.floor(p * ages.length))] : NaN);
const frames = clients.reduce((a, c) => a + c.frames, 0), gaps = clients.reduce((a, c) => a + c.gaps, 0);
const paces = clients.filter((c) => c.first && c.last && c.last.wall > c.first.wall)
  .map((c) => (c.last.sim - c.first.sim) / ((c.last.wall - c.first.wall) / 1000));
const perClient = clients.map((c) => c.frames / (duration / 1000));
console.log(JSON.stringify({
  clients: C, duration_s: duration / 1000, subscribed_hz: rate,
  frames, frames_per_client_per_s: { min: +Math.min(...perClient).toFixed(2), mean: +(frames / C / (duration / 1000)).toFixed(2) },
  snapshots_missed: gaps, missed_fraction: +(gaps / Math.max(1, frames + gaps)).toFixed(4),
  mean_frame_bytes: Math.round(clients.reduce((a, c) => a + c.bytes, 0) / Math.max(1, frames)),
  age_ms: { p50: q(0.5), p90: q(0.9), p99: q(0.99), max: ages[ages.length - 1] },
  sim_pace: paces.length ? +(paces.reduce((a, b) => a + b, 0) / paces.length).toFixed(3) : null,
  client_cpu_pct: +(((cpu.user + cpu.system) / 1000) / (Date.now() - start) * 100).toFixed(1),
  closed: clients.filter((c) => c.closed).map((c) => c.closed),
}));
