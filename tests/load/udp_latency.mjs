// Pose in → command out latency of a control-mode run over JSON UDP (goal: p99 <= 1 ms).
// Plays N vehicles (default the three of sim/scenarios/paper_json.json): each has its own UDP
// socket, sends its own pose (origin "self") at RATE Hz, integrates the unicycle model with the
// last cmd_vel it received (so the mission really progresses) and measures, for every pose it
// sends, the time until the next cmd_vel arrives on its socket. Dispatches the run itself.
//
// usage: node tests/load/udp_latency.mjs --http http://127.0.0.1:PORT --udp 127.0.0.1:UPORT
//          --token TOKEN [--scenario paper_json] [--rate 50] [--seconds 20]
// Prints one JSON line: samples, p50/p90/p99/max in ms, commands received, run id.
import dgram from 'node:dgram';
import { randomInt } from 'node:crypto';

const args = Object.fromEntries(process.argv.slice(2).reduce((acc, a, i, all) => {
  if (a.startsWith('--')) acc.push([a.slice(2), all[i + 1]]);
  return acc;
}, []));
const http = args.http ?? 'http://127.0.0.1:8080';
const [udpHost, udpPortText] = (args.udp ?? '127.0.0.1:14560').split(':');
const udpPort = Number(udpPortText);
const token = args.token ?? process.env.AGV_STATION_TOKEN ?? '';
const scenarioName = args.scenario ?? 'paper_json';
const rate = Number(args.rate ?? 50);
const seconds = Number(args.seconds ?? 20);

const now_ns = () => process.hrtime.bigint();
const stamp = () => {
  const ms = Date.now();
  return { sec: Math.floor(ms / 1000), nsec: (ms % 1000) * 1e6 };
};

async function json(method, path, body) {
  const res = await fetch(http + path, {
    method,
    headers: { 'content-type': 'application/json', authorization: `Bearer ${token}` },
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  const text = await res.text();
  if (!res.ok) throw new Error(`${method} ${path}: ${res.status} ${text}`);
  return text ? JSON.parse(text) : null;
}

const scenario = await json('GET', `/api/v1/scenarios/${scenarioName}`);
const doc = scenario.scenario ?? scenario;
const vehicles = doc.vehicles.filter((v) => (v.source ?? 'sim') === 'json').map((v) => ({
  id: v.id,
  body: v.body ?? v.id,
  x: v.pose[0], y: v.pose[1], th: v.pose[2],
  v: 0, w: 0, ttl_until: 0n,
  session: randomInt(1, 2 ** 47), seq: 0,
  pending: [],         // send times (ns) of poses not yet answered
  commands: 0,
  socket: dgram.createSocket('udp4'),
}));
if (vehicles.length === 0) throw new Error(`scenario ${scenarioName} has no json vehicles`);

const latencies = [];
let measuring = false;
for (const veh of vehicles) {
  veh.socket.on('message', (buf) => {
    const t = now_ns();
    let p;
    try { p = JSON.parse(buf.toString('utf8')); } catch { return; }
    if (p.type !== 'cmd_vel' || p.vehicle !== veh.body) return;
    veh.v = p.v;
    veh.w = p.omega;
    veh.ttl_until = t + BigInt(Math.round(p.ttl * 1e9));
    veh.commands++;
    // Every pose sent before this command is answered by it.
    if (measuring) for (const sent of veh.pending) latencies.push(Number(t - sent) / 1e6);
    veh.pending.length = 0;
  });
  await new Promise((r) => veh.socket.bind(0, '127.0.0.1', r));
}

function send(veh, packet) {
  const msg = Buffer.from(JSON.stringify({ proto: 'agv-udp', ver: '1.0', session: veh.session, seq: veh.seq++,
                                           stamp: stamp(), ...packet }));
  veh.socket.send(msg, udpPort, udpHost);
}
function sendPose(veh) {
  const h = veh.th / 2;
  send(veh, { type: 'pose', bodies: [{ name: veh.body, position: { x: veh.x, y: veh.y, z: 0 },
                                       orientation: { x: 0, y: 0, z: Math.sin(h), w: Math.cos(h) },
                                       velocity: { v: veh.v, omega: veh.w } }] });
  veh.pending.push(now_ns());
  if (veh.pending.length > 100) veh.pending.shift();
}

// Heartbeats at 1 Hz; poses at `rate`, each vehicle on its own phase.
const period_ms = 1000 / rate;
let last = now_ns();
const timers = vehicles.map((veh, k) => {
  send(veh, { type: 'heartbeat', vehicle: veh.body, status: 'ready' });
  const hb = setInterval(() => send(veh, { type: 'heartbeat', vehicle: veh.body, status: 'ready' }), 1000);
  const start = setTimeout(() => {
    veh.poseTimer = setInterval(() => {
      const t = now_ns();
      const dt = Number(t - (veh.lastStep ?? t)) / 1e9;
      veh.lastStep = t;
      const moving = t < veh.ttl_until;
      const v = moving ? veh.v : 0, w = moving ? veh.w : 0;
      veh.x += v * Math.cos(veh.th) * dt;
      veh.y += v * Math.sin(veh.th) * dt;
      veh.th += w * dt;
      sendPose(veh);
    }, period_ms);
  }, (k * period_ms) / vehicles.length);
  return [hb, start];
});
void last;

await new Promise((r) => setTimeout(r, 1000));  // the station hears every vehicle
const run = await json('POST', '/api/v1/runs', { mission: { scenario: scenarioName } });
const runId = run.id ?? run.run?.id;
await new Promise((r) => setTimeout(r, 1000));  // engagement done, commands flowing
measuring = true;
await new Promise((r) => setTimeout(r, seconds * 1000));
measuring = false;
try { await json('POST', `/api/v1/runs/${runId}/cancellation`, {}); } catch { /* finished already */ }

for (const veh of vehicles) { clearInterval(veh.poseTimer); veh.socket.close(); }
for (const [hb, start] of timers) { clearInterval(hb); clearTimeout(start); }
latencies.sort((a, b) => a - b);
const q = (f) => latencies.length ? latencies[Math.min(latencies.length - 1, Math.floor(f * latencies.length))] : null;
console.log(JSON.stringify({
  vehicles: vehicles.length, rate_hz: rate, seconds, samples: latencies.length,
  p50_ms: q(0.5), p90_ms: q(0.9), p99_ms: q(0.99), max_ms: latencies.at(-1) ?? null,
  commands: Object.fromEntries(vehicles.map((v) => [v.id, v.commands])), run_id: runId,
}));
