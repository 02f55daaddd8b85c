// Soak of the whole station (not a CI step; tests/load/soak.sh builds and runs it):
//   node --experimental-websocket tests/load/soak.mjs
//   [--seconds 3600] [--sample 10] [--speed 1] [--clients 20] [--stalled 2] [--no-kill]
// For --seconds: simulated formations dispatched back to back (every fourth canceled after 2 s),
// and a formation of three emulated JSON-UDP vehicles (`agv-station vehicle`) in control mode,
// one of whose links is dropped in every other run (SIGKILL of its emulator: stale, lost, the run
// pauses) and restored where it stood (alarm acknowledged, run resumed); --clients WebSocket
// clients subscribed to vehicles, events and alarms, of which --stalled never read; REST polling
// of the runs, each finished run's telemetry and events; at half time a kill -9 of the station
// and a restart on the same database. Every --sample s: RSS, open descriptors, threads, database
// and WAL size, stream lag (receive time − the newest vehicle's last_seen_ms). At the end: the
// slope of RSS and descriptors after warm-up per station process, every finished run stored
// with its full telemetry (rows = vehicles × (steps + 1)), PRAGMA integrity_check, and the count
// of 5xx answers. Prints the samples as they come and one JSON line (the report) last; exits 1
// when a check fails.
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import net from 'node:net';
import path from 'node:path';
import { SCENARIOS, TOKEN, startStation, startVehicle, stop, sleep, tmpdir } from '../e2e/lib.mjs';

const args = process.argv.slice(2);
const opt = (name, def) => { const i = args.indexOf(`--${name}`); return i >= 0 ? Number(args[i + 1]) : def; };
const SECONDS = opt('seconds', 3600), SAMPLE_S = opt('sample', 10), SPEED = opt('speed', 1);
const CLIENTS = opt('clients', 20), STALLED = opt('stalled', 2), KILL = !args.includes('--no-kill');
if (typeof WebSocket === 'undefined') throw new Error('run with node --experimental-websocket (Node 20)');

const dir = tmpdir('agv-soak-');
const counts = { requests: 0, status5xx: 0, dispatched: 0, canceled: 0, dropped_links: 0, restored_links: 0,
                 ws_frames: 0, ws_reconnects: 0, restarts: 0, errors: [] };
let station = null;
const finished = new Set();  // run ids seen in a final state

async function rest(method, route, body) {
  counts.requests++;
  try {
    const res = await fetch(station.url + '/api/v1' + route, {
      method, headers: { 'content-type': 'application/json', authorization: `Bearer ${TOKEN}` },
      body: body === undefined ? undefined : JSON.stringify(body) });
    if (res.status >= 500) counts.status5xx++;
    const text = await res.text();
    const json = res.headers.get('content-type')?.includes('json') && text ? JSON.parse(text) : text;
    return { status: res.status, body: json };
  } catch (e) {
    return { status: 0, body: String(e) };  // the station is down (the kill): not a 5xx
  }
}

// ---- the station's processes ------------------------------------------------------------------
async function startGeneration() {
  station = await startStation({ scenario: 'paper_json.json', dir, extra: ['--speed', String(SPEED), '--max-runs', '4'] });
  // The simulated formation on its own vehicles (the emulated one holds agv1..agv3).
  const paper = JSON.parse(fs.readFileSync(path.join(SCENARIOS, 'paper.json'), 'utf8'));
  paper.name = 'soak_sim';
  const rename = (id) => id.replace('agv', 'sim');
  for (const v of paper.vehicles) v.id = rename(v.id);
  if (paper.mission) {
    paper.mission.leader = rename(paper.mission.leader);
    if (paper.mission.followers) paper.mission.followers = paper.mission.followers.map(rename);
  }
  const put = await rest('PUT', '/scenarios/soak_sim', paper);
  if (put.status !== 200 && put.status !== 201) throw new Error(`PUT soak_sim: ${put.status} ${JSON.stringify(put.body)}`);
}

function procStats(pid) {
  try {
    const status = fs.readFileSync(`/proc/${pid}/status`, 'utf8');
    return { rss_mb: Number(/VmRSS:\s+(\d+)/.exec(status)[1]) / 1024, threads: Number(/Threads:\s+(\d+)/.exec(status)[1]),
             fds: fs.readdirSync(`/proc/${pid}/fd`).length };
  } catch { return null; }
}
const fileMb = (f) => { try { return fs.statSync(f).size / 1048576; } catch { return 0; } };

// ---- WebSocket clients --------------------------------------------------------------------------
const lags = [];
const streamPoses = {};  // id → [x, y, θ], the newest pose the measuring client saw
function readingClient(k) {
  let closed = false;
  const connect = () => {
    if (closed || !station) return setTimeout(connect, 1000);
    const ws = new WebSocket(station.url.replace('http', 'ws') + '/api/v1/stream');
    ws.onopen = () => { for (const topic of ['vehicles', 'events', 'alarms']) ws.send(JSON.stringify({ type: 'subscribe', topic, max_rate_hz: 10 })); };
    ws.onmessage = (m) => {
      counts.ws_frames++;
      if (k !== 0) return;  // one client measures the lag; parsing 20 streams would load the machine
      const msg = JSON.parse(m.data);
      if (msg.topic !== 'vehicles' || !msg.data?.vehicles?.length) return;
      for (const v of msg.data.vehicles) if (v.pose) streamPoses[v.id] = [v.pose.x_m, v.pose.y_m, v.pose.theta_rad];
      const seen = Math.max(...msg.data.vehicles.map((v) => v.last_seen_ms ?? 0));
      if (seen > 0) lags.push(Date.now() - seen);
    };
    ws.onclose = () => { if (!closed) { counts.ws_reconnects++; setTimeout(connect, 1000); } };
    ws.onerror = () => {};
  };
  connect();
  return () => { closed = true; };
}

// A client that upgrades, subscribes, and never reads again: the station must bound what it
// queues for it (it closes slow clients) without slowing the others.
function stalledClient() {
  const u = new URL(station.url);
  const s = net.connect({ host: u.hostname, port: Number(u.port) });
  s.on('error', () => {});
  s.on('connect', () => {
    s.write(`GET /api/v1/stream HTTP/1.1\r\nHost: ${u.host}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n` +
      'Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n');
    const text = JSON.stringify({ type: 'subscribe', topic: 'vehicles', max_rate_hz: 50 });
    const payload = Buffer.from(text), mask = Buffer.from([1, 2, 3, 4]);
    const masked = Buffer.from(payload.map((b, i) => b ^ mask[i & 3]));
    s.write(Buffer.concat([Buffer.from([0x81, 0x80 | payload.length]), mask, masked]));
    s.pause();  // never read
  });
  return s;
}

// ---- missions -----------------------------------------------------------------------------------
async function waitFinal(id, ms) {
  const end = Date.now() + ms;
  while (Date.now() < end) {
    const r = await rest('GET', `/runs/${id}`);
    if (['succeeded', 'failed', 'canceled', 'aborted'].includes(r.body?.status)) return r.body;
    await sleep(500);
  }
  return null;
}

async function simLoop(until) {
  for (let n = 0; Date.now() < until; ++n) {
    const d = await rest('POST', '/runs', { mission: { scenario: 'soak_sim' } });
    if (d.status !== 202) { await sleep(1000); continue; }
    counts.dispatched++;
    const id = d.body.id ?? d.body.run?.id;
    if (n % 4 === 3) {
      await sleep(2000);
      if ((await rest('POST', `/runs/${id}/cancellation`, {})).status < 300) counts.canceled++;
    }
    const end = await waitFinal(id, 600_000);
    if (end && end.status !== 'aborted') finished.add(id);
  }
}

async function emulators(poses) {
  const emus = {};
  for (const [id, pose] of Object.entries(poses))
    emus[id] = startVehicle({ protocol: 'json', ids: [id], poses: [pose], dir, port: station.jsonPort, name: `${id}-${Date.now()}` });
  return emus;
}

/// Where vehicle `id` was last measured (GET /vehicles), else last streamed, else `fallback`.
async function poseOf(id, fallback) {
  const vs = (await rest('GET', '/vehicles')).body?.vehicles ?? [];
  const p = vs.find((v) => v.id === id)?.measured?.pose;
  if (p) return [p.x_m, p.y_m, p.theta_rad];
  return streamPoses[id] ?? fallback;
}

async function udpLoop(until) {
  const start = JSON.parse(fs.readFileSync(path.join(SCENARIOS, 'paper_json.json'), 'utf8')).vehicles;
  let emus = await emulators(Object.fromEntries(start.map((v) => [v.id, v.pose])));
  for (let n = 0; Date.now() < until; ++n) {
    await sleep(1500);  // heard
    const d = await rest('POST', '/runs', { mission: { scenario: 'paper_json' } });
    if (d.status !== 202) { await sleep(2000); continue; }
    counts.dispatched++;
    const id = d.body.id ?? d.body.run?.id;
    if (n % 2 === 1) await dropAndRestore(id, emus, start.find((v) => v.id === 'agv3').pose);
    const end = await waitFinal(id, 600_000);
    if (end && end.status !== 'aborted') finished.add(id);
    // Back to the start for the next run: new emulators at the scenario's poses.
    for (const e of Object.values(emus)) await stop(e.proc, 'SIGKILL');
    emus = await emulators(Object.fromEntries(start.map((v) => [v.id, v.pose])));
  }
  for (const e of Object.values(emus)) await stop(e.proc, 'SIGKILL');
}

async function dropAndRestore(id, emus, startPose) {
  await sleep(3000);
  await stop(emus.agv3.proc, 'SIGKILL');
  counts.dropped_links++;
  const end = Date.now() + 10_000;
  while (Date.now() < end && !(await rest('GET', `/runs/${id}`)).body?.paused) await sleep(200);
  const pose = await poseOf('agv3', startPose);
  emus.agv3 = startVehicle({ protocol: 'json', ids: ['agv3'], poses: [pose], dir, port: station.jsonPort, name: `agv3-back-${Date.now()}` });
  await sleep(1500);
  const open = (await rest('GET', '/alarms?state=open')).body?.alarms ?? [];
  for (const a of open.filter((x) => x.source?.run_id === id)) await rest('POST', `/alarms/${a.id}/acknowledgement`, {});
  if ((await rest('POST', `/runs/${id}/resumption`, {})).status === 202) counts.restored_links++;
  else await rest('POST', `/runs/${id}/cancellation`, {});
}

async function pollLoop(until) {
  while (Date.now() < until) {
    await rest('GET', '/runs?page_size=20');
    await rest('GET', '/health');
    await rest('GET', '/vehicles');
    await sleep(500);
  }
}

// ---- checks -------------------------------------------------------------------------------------
function slope(points) {  // least squares, per hour
  if (points.length < 3) return null;
  const n = points.length, mt = points.reduce((s, p) => s + p[0], 0) / n, mv = points.reduce((s, p) => s + p[1], 0) / n;
  const num = points.reduce((s, p) => s + (p[0] - mt) * (p[1] - mv), 0), den = points.reduce((s, p) => s + (p[0] - mt) ** 2, 0);
  return den > 0 ? (num / den) * 3600 : null;
}

async function telemetryWhole(id) {
  const run = (await rest('GET', `/runs/${id}`)).body;
  const steps = run?.summary?.steps;
  // A run refused at its start (no pose in time: the emulators of a restarted station were still
  // starting) never stepped: it has no summary and no telemetry, which is whole.
  if (run?.status === 'failed' && run.summary == null) return { id, ok: true, never_started: run.error };
  if (typeof steps !== 'number') return { id, ok: false, why: `no summary steps (status ${run?.status})` };
  const csv = (await rest('GET', `/runs/${id}/telemetry?format=csv`)).body;
  const rows = typeof csv === 'string' ? csv.split('\n').filter((l) => l.length).length - 1 : -1;
  const want = run.vehicles.length * (steps + 1);
  return { id, ok: rows === want, rows, want, status: run.status, scenario: run.config?.scenario?.name ?? run.config?.mission?.scenario };
}

async function main() {
  await startGeneration();
  const t0 = Date.now(), until = t0 + SECONDS * 1000;
  const closers = Array.from({ length: CLIENTS - STALLED }, (_, k) => readingClient(k));
  let stalled = Array.from({ length: STALLED }, () => stalledClient());
  const samples = [];
  let generation = 0, killed = !KILL;
  const sampler = setInterval(() => {
    const s = procStats(station.proc.pid);
    const row = { t_s: Math.round((Date.now() - t0) / 1000), generation, ...s,
                  db_mb: fileMb(path.join(dir, 'runs.db')), wal_mb: fileMb(path.join(dir, 'runs.db-wal')),
                  lag_ms_p50: lags.length ? lags.sort((a, b) => a - b)[lags.length >> 1] : null,
                  lag_ms_max: lags.length ? Math.max(...lags) : null, runs_finished: finished.size, ...counts, errors: undefined };
    lags.length = 0;
    samples.push(row);
    console.log(JSON.stringify(row));
  }, SAMPLE_S * 1000);

  const work = [simLoop(until), udpLoop(until), pollLoop(until)];
  const killer = (async () => {
    if (killed) return;
    await sleep(SECONDS * 500);
    await stop(station.proc, 'SIGKILL');
    for (const s of stalled) s.destroy();
    counts.restarts++;
    generation++;
    await startGeneration();
    stalled = Array.from({ length: STALLED }, () => stalledClient());
    killed = true;
  })();
  await Promise.all([...work, killer]);
  clearInterval(sampler);
  for (const c of closers) c();
  for (const s of stalled) s.destroy();

  const whole = [];
  for (const id of finished) whole.push(await telemetryWhole(id));
  const exitCode = await stop(station.proc);
  const integrity = execFileSync('python3', ['-c', 'import sqlite3,sys; print(sqlite3.connect(sys.argv[1]).execute("PRAGMA integrity_check").fetchone()[0])',
                                             path.join(dir, 'runs.db')]).toString().trim();
  const perGeneration = [0, 1].map((g) => {
    const pts = samples.filter((s) => s.generation === g && s.rss_mb);
    const warm = pts.slice(Math.floor(pts.length / 5));  // the first fifth is warm-up
    return { generation: g, samples: pts.length, rss_mb_per_h: slope(warm.map((s) => [s.t_s, s.rss_mb])),
             fds_per_h: slope(warm.map((s) => [s.t_s, s.fds])), rss_mb_last: pts.at(-1)?.rss_mb, fds_last: pts.at(-1)?.fds };
  });
  const report = { seconds: SECONDS, speed: SPEED, clients: CLIENTS, stalled: STALLED, ...counts,
                   runs_finished: finished.size, never_started: whole.filter((w) => w.never_started).length,
                   telemetry_whole: whole.filter((w) => w.ok && !w.never_started).length,
                   telemetry_broken: whole.filter((w) => !w.ok), integrity, exit_code: exitCode, per_generation: perGeneration };
  console.log(JSON.stringify(report));
  const ok = counts.status5xx === 0 && integrity === 'ok' && report.telemetry_broken.length === 0 && exitCode === 0;
  if (ok) fs.rmSync(dir, { recursive: true, force: true });
  else console.error(`kept ${dir} (the database and the emulators' reports)`);
  process.exit(ok ? 0 : 1);
}

main().catch((e) => { console.error(e); process.exit(1); });
