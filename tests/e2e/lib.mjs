// Shared helpers of the end-to-end UDP tests: start `agv-station serve` with both UDP
// sources on free ports, start `agv-station vehicle` emulators, talk REST, read reports.
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

export const ROOT = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '../..');
export const BIN = process.env.AGV_BINARY ?? path.join(ROOT, 'build/agv-station');
export const TOKEN = 'e2e-test-token-0123456789';
export const SCENARIOS = path.join(ROOT, 'sim/scenarios');

const children = new Set();
process.on('exit', () => { for (const c of children) try { c.kill('SIGKILL'); } catch { /* gone */ } });

export function tmpdir(prefix) {
  return fs.mkdtempSync(path.join(os.tmpdir(), prefix));
}

/// Starts the station; resolves with {url, mavlinkPort, jsonPort, proc, log()}. `extra`: more
/// `serve` options (e.g. ['--speed', 'max']).
export function startStation({ scenario, dir, extra = [] }) {
  const args = ['serve', '--http', '127.0.0.1:0', '--db', path.join(dir, 'runs.db'), '--token', TOKEN,
                '--scenario', path.join(SCENARIOS, scenario), '--mavlink-udp', '127.0.0.1:0', '--json-udp', '127.0.0.1:0',
                ...extra];
  const proc = spawn(BIN, args, { stdio: ['ignore', 'pipe', 'pipe'] });
  children.add(proc);
  let out = '', err = '';
  proc.stderr.on('data', (d) => { err += d; });
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`station did not start in 15 s:\n${err}`)), 15000);
    const check = () => {
      const m = /listening on (http:\/\/[\d.]+:\d+)/.exec(out);
      const u = /MAVLink UDP \S+ \(port (\d+)\), JSON UDP \S+ \(port (\d+)\)/.exec(err);
      if (m && u) {
        clearTimeout(timer);
        resolve({ proc, url: m[1], mavlinkPort: Number(u[1]), jsonPort: Number(u[2]), log: () => err });
      }
    };
    proc.stdout.on('data', (d) => { out += d; check(); });
    proc.stderr.on('data', check);
    proc.on('exit', (code) => { children.delete(proc); clearTimeout(timer); reject(new Error(`station exited ${code}:\n${err}`)); });
  });
}

export function stop(proc, signal = 'SIGTERM') {
  return new Promise((resolve) => {
    if (proc.exitCode !== null || proc.signalCode !== null) { resolve(proc.exitCode); return; }
    proc.once('exit', (code) => { children.delete(proc); resolve(code); });
    proc.kill(signal);
  });
}

/// Starts `agv-station vehicle ...`; resolves at once with {proc, report()} (report read after exit).
export function startVehicle({ protocol, ids, poses, port, dir, mocap = false, name }) {
  const report = path.join(dir, `${name ?? ids.join('-')}.report.json`);
  const args = ['vehicle', '--protocol', protocol, '--gcs', `127.0.0.1:${port}`, '--report', report];
  for (const id of ids) args.push('--id', id);
  for (const p of poses) args.push('--pose', p.join(','));
  if (mocap) args.push('--mocap');
  const proc = spawn(BIN, args, { stdio: ['ignore', 'ignore', 'pipe'] });
  children.add(proc);
  let err = '';
  proc.stderr.on('data', (d) => { err += d; });
  proc.on('exit', () => children.delete(proc));
  return { proc, stderr: () => err, report: () => JSON.parse(fs.readFileSync(report, 'utf8')) };
}

export async function api(station, method, route, body) {
  const res = await fetch(station.url + '/api/v1' + route, {
    method,
    headers: { 'content-type': 'application/json', authorization: `Bearer ${TOKEN}` },
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  const text = await res.text();
  return { status: res.status, body: text ? JSON.parse(text) : null };
}

export const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

/// Polls `fn` every 100 ms until it returns a truthy value or `ms` pass (then throws `what`).
export async function until(fn, ms, what) {
  const end = Date.now() + ms;
  for (;;) {
    const v = await fn();
    if (v) return v;
    if (Date.now() > end) throw new Error(`timed out after ${ms} ms waiting for ${what}`);
    await sleep(100);
  }
}

/// The scenario's vehicles (id, pose, source) as the station has them.
export async function scenarioVehicles(station, name) {
  const r = await api(station, 'GET', `/scenarios/${name}`);
  const doc = r.body.scenario ?? r.body;
  return doc.vehicles;
}

/// Waits until every listed vehicle has link state ok in GET /vehicles.
export async function untilHeard(station, ids, ms = 10000) {
  return until(async () => {
    const r = await api(station, 'GET', '/vehicles');
    const vs = r.body.vehicles ?? r.body;
    return ids.every((id) => vs.find((v) => v.id === id)?.link?.state === 'ok') && vs;
  }, ms, `link ok for ${ids.join(', ')}`);
}

export async function dispatch(station, mission) {
  const r = await api(station, 'POST', '/runs', { mission });
  if (r.status !== 202) throw new Error(`dispatch: ${r.status} ${JSON.stringify(r.body)}`);
  return r.body.id ?? r.body.run?.id;
}

export async function untilTerminal(station, id, ms) {
  return until(async () => {
    const r = await api(station, 'GET', `/runs/${id}`);
    return ['succeeded', 'failed', 'canceled', 'aborted'].includes(r.body.status) && r.body;
  }, ms, `run ${id} to end`);
}

export async function events(station, id) {
  const out = [];
  let token = '';
  for (let i = 0; i < 50; ++i) {
    const r = await api(station, 'GET', `/runs/${id}/events?page_size=500${token ? `&page_token=${token}` : ''}`);
    out.push(...(r.body.events ?? r.body.items ?? []));
    token = r.body.next_page_token;
    if (!token) break;
  }
  return out;
}
