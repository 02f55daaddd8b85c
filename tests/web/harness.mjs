// What the browser tests of the live map share: `agv-station serve` on a loopback port (its
// address read from its output), Debian's headless Chromium through playwright-core, a REST
// client with the token, and the map's world ↔ screen helpers (window.__agv.live.map).
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

export const ROOT = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '../..');
export const BIN = process.env.AGV_BINARY || path.join(ROOT, 'build/agv-station');
export const CHROMIUM = process.env.AGV_CHROMIUM || '/usr/bin/chromium';
export const ART = process.env.AGV_WEB_ARTIFACTS || path.join(ROOT, 'build/web-artifacts');

// The station on 127.0.0.1 (ports chosen by the kernel) with its database in `tmp`; {proc, url}.
export async function startStation(tmp, token) {
  assert.ok(fs.existsSync(BIN), `agv-station binary not found at ${BIN} (set AGV_BINARY)`);
  const proc = spawn(BIN, ['serve', '--http', '127.0.0.1:0', '--db', path.join(tmp, 'runs.db'), '--token', token, '--speed', '8',
    '--web', path.join(ROOT, 'web'), '--mavlink-udp', '127.0.0.1:0', '--json-udp', '127.0.0.1:0'], { stdio: ['ignore', 'pipe', 'pipe'] });
  let err = '';
  proc.stderr.on('data', (d) => { err += d; });
  const url = await new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`server did not print its address in 10 s:\n${err}`)), 10000);
    let out = '';
    proc.stdout.on('data', (d) => { out += d; const m = /listening on (http:\/\/[\d.]+:\d+)/.exec(out); if (m) { clearTimeout(timer); resolve(m[1]); } });
    proc.on('exit', (code) => { clearTimeout(timer); reject(new Error(`server exited with ${code}:\n${err}`)); });
  });
  return { proc, url };
}

// Headless Chromium with a fresh profile in `tmp`; {context, page, consoleErrors, pageErrors}.
export async function launchBrowser(tmp) {
  assert.ok(fs.existsSync(CHROMIUM), `chromium not found at ${CHROMIUM} (apt-get install chromium)`);
  const context = await chromium.launchPersistentContext(fs.mkdtempSync(path.join(tmp, 'profile-')), {
    executablePath: CHROMIUM, headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--no-first-run', '--disable-background-networking',
      '--disable-component-update', '--disable-sync', '--disable-quic'],
    viewport: { width: 1400, height: 900 },
  });
  const page = context.pages()[0] || await context.newPage();
  const consoleErrors = [], pageErrors = [];
  page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
  page.on('pageerror', (e) => pageErrors.push(String(e)));
  return { context, page, consoleErrors, pageErrors };
}

// rest(method, path, body) → {status, body} against /api/v1 with the token.
export const restClient = (url, token) => async (method, p, body) => {
  const res = await fetch(`${url}/api/v1${p}`, {
    method, headers: { Authorization: `Bearer ${token}`, 'Content-Type': 'application/json' },
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  return { status: res.status, body: await res.json().catch(() => null) };
};

// Canvas pixels of colour c (within a tolerance) in a 24 px square around world point (x, y).
export const pixelsAt = (page, x, y, c) => page.evaluate(([x, y, c]) => {
  const map = window.__agv.live.map, [sx, sy] = map.toScreen(x, y), d = map.dpr, half = 12;
  const img = map.canvas.getContext('2d').getImageData(Math.round((sx - half) * d), Math.round((sy - half) * d), Math.round(2 * half * d), Math.round(2 * half * d)).data;
  let n = 0;
  for (let i = 0; i < img.length; i += 4) if (Math.abs(img[i] - c[0]) + Math.abs(img[i + 1] - c[1]) + Math.abs(img[i + 2] - c[2]) < 30) n++;
  return n;
}, [x, y, c]);

// A click on the live map at world point (x, y).
export async function clickWorld(page, x, y) {
  const [sx, sy] = await page.evaluate(([x, y]) => window.__agv.live.map.toScreen(x, y), [x, y]);
  const box = await page.locator('#live-map').boundingBox();
  await page.mouse.click(box.x + sx, box.y + sy);
}

// Both at once for a test's before(): {proc, url, rest, context, page, consoleErrors, pageErrors}.
export async function openStation(tmp, token) {
  const station = await startStation(tmp, token);
  return { ...station, rest: restClient(station.url, token), ...(await launchBrowser(tmp)) };
}

// A test's after(): the browser closed, the station killed, `tmp` removed.
export async function closeStation(s, tmp) {
  if (s && s.context) await s.context.close().catch(() => {});
  if (s && s.proc && s.proc.exitCode === null) s.proc.kill('SIGKILL');
  fs.rmSync(tmp, { recursive: true, force: true });
}
