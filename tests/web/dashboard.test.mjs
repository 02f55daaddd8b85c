// Browser test of the dashboard (web/) in Debian's headless Chromium driven by playwright-core:
// starts the built agv-station (`serve` on a free port, a fresh database, --speed 4), then walks
// through what an operator does, checking canvas pixels and data points rather than mere
// elements. Screenshots of every step go to $AGV_WEB_ARTIFACTS (default build/web-artifacts).
//
//   node --test tests/web/dashboard.test.mjs            (binary from $AGV_BINARY or build/agv-station)
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync, spawn } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

const ROOT = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '../..');
const BIN = process.env.AGV_BINARY || path.join(ROOT, 'build/agv-station');
const CHROMIUM = process.env.AGV_CHROMIUM || '/usr/bin/chromium';
const ART = process.env.AGV_WEB_ARTIFACTS || path.join(ROOT, 'build/web-artifacts');
const TOKEN = 'web-test-token-0123456789';
const TMP = fs.mkdtempSync(path.join(os.tmpdir(), 'agv-web-'));
fs.mkdirSync(ART, { recursive: true });

const servers = new Set();
function startServer({ port = 0, db = path.join(TMP, 'runs.db'), scenario, speed = 4 } = {}) {
  const args = ['serve', '--http', `127.0.0.1:${port}`, '--db', db, '--token', TOKEN, '--speed', String(speed), '--web', path.join(ROOT, 'web'),
    '--mavlink-udp', '127.0.0.1:0', '--json-udp', '127.0.0.1:0'];
  if (scenario) args.push('--scenario', path.join(ROOT, 'sim/scenarios', scenario));
  const proc = spawn(BIN, args, { stdio: ['ignore', 'pipe', 'pipe'] });
  servers.add(proc);
  let err = '';
  proc.stderr.on('data', (d) => { err += d; });
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`server did not print its address in 10 s:\n${err}`)), 10000);
    let out = '';
    proc.stdout.on('data', (d) => {
      out += d;
      const m = /listening on (http:\/\/[\d.]+:(\d+))/.exec(out);
      if (m) { clearTimeout(timer); resolve({ proc, url: m[1], port: Number(m[2]), stderr: () => err }); }
    });
    proc.on('exit', (code) => { servers.delete(proc); clearTimeout(timer); reject(new Error(`server exited with ${code}:\n${err}`)); });
  });
}

function stopServer(s) {
  return new Promise((resolve) => {
    if (s.proc.exitCode !== null) { resolve(s.proc.exitCode); return; }
    s.proc.once('exit', (code) => resolve(code));
    s.proc.kill('SIGTERM');
  });
}

async function rest(s, method, p, body) {
  const res = await fetch(`${s.url}/api/v1${p}`, {
    method, headers: { Authorization: `Bearer ${TOKEN}`, 'Content-Type': 'application/json' },
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  return { status: res.status, body: await res.json().catch(() => null) };
}

async function waitFor(fn, ms, what) {
  const end = Date.now() + ms;
  for (;;) {
    const v = await fn();
    if (v) return v;
    if (Date.now() > end) throw new Error(`timed out after ${ms} ms waiting for ${what}`);
    await new Promise((r) => setTimeout(r, 100));
  }
}

let server, context, page;
const consoleErrors = [], pageErrors = [];
const shot = (name) => page.screenshot({ path: path.join(ART, `${name}.png`) });

before(async () => {
  assert.ok(fs.existsSync(BIN), `agv-station binary not found at ${BIN} (set AGV_BINARY)`);
  assert.ok(fs.existsSync(CHROMIUM), `chromium not found at ${CHROMIUM} (apt-get install chromium)`);
  server = await startServer();
  context = await chromium.launchPersistentContext(fs.mkdtempSync(path.join(TMP, 'profile-')), {
    executablePath: CHROMIUM,
    headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--no-first-run', '--disable-background-networking',
      '--disable-component-update', '--disable-sync', '--disable-quic'],
    viewport: { width: 1600, height: 900 },
  });
  page = context.pages()[0] || await context.newPage();
  page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
  page.on('pageerror', (e) => pageErrors.push(String(e)));
});

after(async () => {
  if (context) await context.close().catch(() => {});
  for (const p of servers) p.kill('SIGKILL');
  fs.rmSync(TMP, { recursive: true, force: true });
});

// Counts canvas pixels near each vehicle whose colour is the vehicle's role colour: proves the
// vehicles are drawn, where the map's own transform says they are.
const vehiclePixels = (which) => page.evaluate((which) => {
  const view = which === 'replay' ? window.__agv.run : window.__agv.live;
  const map = view.map, ctx = map.canvas.getContext('2d'), dpr = map.dpr;
  const colors = { leader: [255, 179, 71], follower: [74, 163, 255], idle: [154, 165, 180] };
  return map.scene.vehicles.map((v) => {
    const [sx, sy] = map.toScreen(v.x, v.y), half = 12;
    const img = ctx.getImageData(Math.round((sx - half) * dpr), Math.round((sy - half) * dpr), Math.round(2 * half * dpr), Math.round(2 * half * dpr)).data;
    const c = colors[v.role] || colors.idle;
    let n = 0;
    for (let i = 0; i < img.length; i += 4) if (Math.abs(img[i] - c[0]) + Math.abs(img[i + 1] - c[1]) + Math.abs(img[i + 2] - c[2]) < 40) n++;
    return { id: v.id, role: v.role, x: v.x, y: v.y, pixels: n };
  });
}, which);

const clickWorld = async (canvasSel, x, y) => {
  const [sx, sy] = await page.evaluate(([x, y]) => window.__agv.live.map.toScreen(x, y), [x, y]);
  const box = await page.locator(canvasSel).boundingBox();
  await page.mouse.click(box.x + sx, box.y + sy);
};

test('the page loads with no console errors and draws the vehicles on the live map', async () => {
  const t0 = Date.now();
  await page.goto(server.url + '/');
  await page.waitForSelector('body[data-conn="live"]');
  await page.waitForFunction(() => document.querySelectorAll('#veh-table tbody tr').length === 3);
  await page.waitForFunction(() => window.__agv.live.map.world && window.__agv.live.map.scene.vehicles.length === 3);
  await page.waitForTimeout(200);
  const firstLoadMs = Date.now() - t0;
  const px = await vehiclePixels('live');
  for (const v of px) assert.ok(v.pixels >= 15, `vehicle ${v.id} (${v.role}) is drawn: ${v.pixels} role-coloured pixels at its position`);
  // Idle until a mission is dispatched: the server reports every vehicle's role as idle.
  assert.deepEqual(px.map((v) => v.id), ['agv1', 'agv2', 'agv3']);
  assert.deepEqual(consoleErrors, []);
  assert.deepEqual(pageErrors, []);
  const inPage = await page.evaluate(() => window.__agv.firstVehiclesMs);
  await page.reload();
  await page.waitForFunction(() => window.__agv.firstVehiclesMs != null && window.__agv.live.map.frameCount > 0);
  const warm = await page.evaluate(() => window.__agv.firstVehiclesMs);
  console.log(`first load: vehicles received ${inPage.toFixed(0)} ms after navigation start (fresh profile), ${warm.toFixed(0)} ms on a reload; the test saw them drawn after ${firstLoadMs} ms`);
  await page.waitForSelector('body[data-conn="live"]');
  await page.waitForFunction(() => window.__agv.live.map.world && window.__agv.live.map.scene.vehicles.length === 3);
  await shot('01-live');
});

let runId;
test('a mission dispatched by clicking waypoints on the canvas runs to completion', async () => {
  await page.click('#wp-clear');
  await page.click('#wp-edit');
  await clickWorld('#live-map', 3, 0.5);
  await clickWorld('#live-map', 6, 1);
  await clickWorld('#live-map', 9, 4);
  await page.waitForFunction(() => document.querySelectorAll('#wp-list li[data-pointer]').length === 3);
  // Clicking the third waypoint again removes it.
  await clickWorld('#live-map', 9, 4);
  await page.waitForFunction(() => document.querySelectorAll('#wp-list li[data-pointer]').length === 2);
  const wps = await page.evaluate(() => window.__agv.live.map.waypoints);
  assert.equal(wps.length, 2);
  assert.ok(Math.abs(wps[0][0] - 3) < 0.1 && Math.abs(wps[0][1] - 0.5) < 0.1, `first waypoint at (3, 0.5): ${wps[0]}`);
  assert.ok(Math.abs(wps[1][0] - 6) < 0.1 && Math.abs(wps[1][1] - 1) < 0.1, `second waypoint at (6, 1): ${wps[1]}`);
  await shot('02-waypoints');
  const before = (await vehiclePixels('live')).find((v) => v.id === 'agv1');
  // No token yet: the server answers 401 and the dashboard asks for it once, then retries.
  await page.click('#dispatch-btn');
  await page.waitForSelector('#token-dialog[open]');
  await page.fill('#token-input', TOKEN);
  await page.click('#token-ok');
  const ok = await page.waitForSelector('#dispatch-ok:not([hidden]) a');
  runId = await ok.textContent();
  assert.match(runId, /^r-/);
  await page.waitForFunction(() => { const v = window.__agv.live.vehicles.get('agv1'); return v && v.pose.x_m > 1.5; });
  const moving = (await vehiclePixels('live')).find((v) => v.id === 'agv1');
  assert.ok(moving.x - before.x > 1, `the leader moved on the live map: x ${before.x} -> ${moving.x}`);
  assert.ok(moving.pixels >= 15, `the moving leader is drawn (${moving.pixels} px)`);
  await shot('03-running');
  // The selected vehicle's (agv1's) lidar beams: returns end in dots of the beam colour
  // (#f0883e), drawn once o1 (x = 8 m) or the followers are within the 4 m range.
  // More than the followers alone can give (their bodies cover the dots of returns on them).
  await page.waitForFunction(() => window.__agv.live.map.beamsDrawn > 20, null, { timeout: 30000 });
  const beams = await page.evaluate(() => {
    const map = window.__agv.live.map, d = map.canvas.getContext('2d').getImageData(0, 0, map.canvas.width, map.canvas.height).data;
    let n = 0;
    for (let i = 0; i < d.length; i += 4) if (Math.abs(d[i] - 240) + Math.abs(d[i + 1] - 136) + Math.abs(d[i + 2] - 62) < 25) n++;
    const scan = window.__agv.live.vfh.scan;
    return { px: n, drawn: map.beamsDrawn, returns: scan.ranges_cm.filter((r) => r != null).length, beams: scan.ranges_cm.length };
  });
  assert.equal(beams.beams, 360, 'the scan has the lidar\'s 360 beams');
  assert.equal(beams.drawn, beams.returns, 'every return of the scan is drawn');
  // Dots are 3 × 3 px, but the followers' bodies are drawn over the returns that hit them.
  assert.ok(beams.px >= 20, `the beam ends are on the canvas (${beams.px} px for ${beams.drawn} returns)`);
  // The live VFH+ angle (target vs chosen) and repulsion plots draw the stream's values.
  await page.waitForFunction(() => ['live-vfh', 'live-repulsion'].every((id) => Number(document.querySelector(`canvas[data-plot="${id}"]`).dataset.points) > 40));
  const live = await page.evaluate(() => ['live-vfh', 'live-repulsion', 'live-speeds'].map((id) => {
    const c = document.querySelector(`canvas[data-plot="${id}"]`), d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    let coloured = 0;
    for (let i = 0; i < d.length; i += 4) if (d[i + 3] > 0 && Math.max(d[i], d[i + 1], d[i + 2]) - Math.min(d[i], d[i + 1], d[i + 2]) > 80) coloured++;
    const h = window.__agv.live.history;
    return { id, coloured, points: Number(c.dataset.points), tgt: h.m.tgt.get('agv1').filter(Number.isFinite).length, rep: h.m.rep.get('agv2').filter(Number.isFinite).length };
  }));
  for (const p of live) assert.ok(p.coloured > 100, `live plot ${p.id} drew its series (${p.coloured} coloured px)`);
  assert.ok(live[0].tgt > 20 && live[0].rep > 20, `the stream's VFH+ angles and repulsion were recorded (${live[0].tgt}, ${live[0].rep})`);
  // Not limited to the first vehicles: the scope selector narrows the plots to the selected one.
  await page.selectOption('#plot-scope', 'selected');
  await page.waitForFunction(() => document.querySelector('canvas[data-plot="live-speeds"]').closest('.plot').querySelectorAll('.legend span').length === 1);
  await page.selectOption('#plot-scope', 'all');
  await page.locator('#live-plots').scrollIntoViewIfNeeded();
  await shot('03b-beams-and-live-plots');
  await page.evaluate(() => window.scrollTo(0, 0));
  const final = await waitFor(async () => {
    const r = await rest(server, 'GET', `/runs/${runId}`);
    return ['succeeded', 'failed', 'canceled', 'aborted'].includes(r.body.status) && r.body;
  }, 30000, `run ${runId} to end`);
  assert.equal(final.status, 'succeeded', `run ended ${final.status}: ${final.error}`);
  assert.deepEqual(final.config.mission.waypoints, wps);
  await page.waitForFunction(() => document.getElementById('run-badge').textContent.startsWith('succeeded'));
  await shot('04-succeeded');
});

test('the run appears in the runs list', async () => {
  await page.click('nav a[data-nav="runs"]');
  await page.waitForSelector(`#runs-table tr[data-id="${runId}"][data-status="succeeded"]`);
  const cells = await page.$$eval(`#runs-table tr[data-id="${runId}"] td`, (tds) => tds.map((t) => t.textContent));
  assert.equal(cells[2], 'paper');
  assert.match(cells[5], /^\d+\.\d s$/, 'sim time shown');
  assert.equal(cells[6], '0', 'no collisions');
  await shot('05-runs');
});

test('its replay plays and the paper plots draw real data', async () => {
  await page.click(`#runs-table tr[data-id="${runId}"] td:nth-child(3)`);
  await page.waitForFunction(() => Number((document.querySelector('canvas[data-plot="trajectories"]') || {}).dataset?.points) > 0);
  const plots = await page.evaluate(() => [...document.querySelectorAll('#plots canvas[data-plot]')].map((c) => {
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    let coloured = 0;  // pixels of a series colour (saturated), not the grey axes or text
    for (let i = 0; i < d.length; i += 4) if (d[i + 3] > 0 && Math.max(d[i], d[i + 1], d[i + 2]) - Math.min(d[i], d[i + 1], d[i + 2]) > 80) coloured++;
    return { id: c.dataset.plot, points: Number(c.dataset.points), coloured };
  }));
  const ids = plots.map((p) => p.id);
  for (const id of ['trajectories', 'distance', 'vfh', 'speeds', 'repulsion', 'x', 'y']) assert.ok(ids.includes(id), `plot ${id} exists`);
  for (const p of plots) {
    assert.ok(p.points > 100, `plot ${p.id} has data points (${p.points})`);
    assert.ok(p.coloured > 200, `plot ${p.id} drew its series (${p.coloured} coloured px)`);
  }
  // Data check: the leader's last x is near the last waypoint (6 m), distances are real numbers.
  const check = await page.evaluate(() => {
    const g = window.__agv.run.groups; const L = g.find((x) => x.role === 'leader');
    return { n: g.length, lastX: L.x_m[L.x_m.length - 1], t1: window.__agv.run.t1 };
  });
  assert.equal(check.n, 3);
  assert.ok(Math.abs(check.lastX - 6) < 0.5, `leader ends near x = 6 m (${check.lastX})`);
  await shot('06-run-page');
  // Play from the start: the replay time advances and the leader moves on the replay map.
  await page.click('#play-btn');
  await page.waitForFunction(() => window.__agv.run.t > 1.5);
  await page.click('#play-btn');
  const t = await page.evaluate(() => window.__agv.run.t);
  assert.ok(t > 1.5 && t < check.t1, `replay paused mid-run at ${t} s`);
  const px = await vehiclePixels('replay');
  assert.equal(px.length, 3);
  for (const v of px) assert.ok(v.pixels >= 15, `replay draws ${v.id} (${v.pixels} px)`);
  const leader = px.find((v) => v.role === 'leader');
  assert.ok(leader.x > 0.2 && leader.x < check.lastX - 0.5, `replayed leader mid-way (x = ${leader.x})`);
  await shot('07-replay');
});

test('run again re-simulates the same run, and compare overlays the two', async () => {
  await page.click('#rerun-btn');
  await page.waitForSelector('body[data-conn="live"] #view-live:not([hidden])');
  const again = await waitFor(async () => {
    const r = await rest(server, 'GET', '/runs?page_size=1');
    const x = r.body.runs[0];
    return x && x.id !== runId && ['succeeded', 'failed', 'canceled', 'aborted'].includes(x.status) && x;
  }, 30000, 'the rerun to end');
  assert.equal(again.rerun_of, runId);
  assert.equal(again.status, 'succeeded');
  const first = (await rest(server, 'GET', `/runs/${runId}`)).body;
  assert.equal(again.state_hash, first.state_hash, 'a rerun reproduces the state hash');
  // The live plots followed the rerun while it was active.
  assert.ok(await page.evaluate(() => Number(document.querySelector('canvas[data-plot="live-speeds"]').dataset.points) > 20));
  await shot('08-live-after-rerun');
  await page.goto(`${server.url}/#/run/${again.id}`);
  await page.waitForFunction(() => Number(document.querySelector('canvas[data-plot="trajectories"]')?.dataset.points) > 0);
  const alone = Number(await page.getAttribute('canvas[data-plot="trajectories"]', 'data-points'));
  await page.waitForSelector(`#compare-sel option[value="${runId}"]`, { state: 'attached' });
  await page.selectOption('#compare-sel', runId);
  await page.waitForFunction((n) => Number(document.querySelector('canvas[data-plot="trajectories"]').dataset.points) === 2 * n, alone);
  await shot('09-compare');
});

test('an invalid mission shows the server error at the right field', async () => {
  await page.click('nav a[data-nav="live"]');
  await page.fill('#f-speed', '5');
  await page.click('#params-body summary, details.params summary');
  await page.fill('[data-pointer="/mission/params/smc/k1"] input', '-1');
  await page.click('#dispatch-btn');
  const speedErr = await page.waitForSelector('.field.invalid[data-pointer="/mission/speed_mps"] > .err');
  assert.match(await speedErr.textContent(), /max_speed/);
  const k1Err = await page.textContent('[data-pointer="/mission/params/smc/k1"] > .err');
  assert.ok(k1Err.length > 0, 'k1 error shown at the k1 field');
  assert.equal(await page.textContent('[data-pointer="/mission/leader"] > .err'), '', 'no error at an unrelated field');
  await page.locator('[data-pointer="/mission/speed_mps"]').scrollIntoViewIfNeeded();
  await shot('10-invalid');
  await page.fill('#f-speed', '0.6');
  await page.fill('[data-pointer="/mission/params/smc/k1"] input', '2');
});

test('save a mission, load it back, dispatch it and cancel it; filter the runs list by status', async () => {
  await page.click('#wp-edit');
  await clickWorld('#live-map', 20, 0);
  await page.click('#wp-edit');
  await page.click('#save-btn');
  await page.waitForSelector('#dispatch-ok:not([hidden])');
  assert.match(await page.textContent('#dispatch-ok'), /Saved mission/);
  const saved = await rest(server, 'GET', '/missions');
  assert.equal(saved.body.missions.length, 1);
  assert.equal(saved.body.missions[0].definition.waypoints.length, 3);
  await page.click('#wp-clear');
  await page.selectOption('#saved-missions', saved.body.missions[0].id);
  await page.waitForFunction(() => document.querySelectorAll('#wp-list li[data-pointer]').length === 3);
  // Loaded and not edited: dispatched by its id, not inline.
  const [req] = await Promise.all([
    page.waitForRequest((r) => r.url().endsWith('/api/v1/runs') && r.method() === 'POST'),
    page.click('#dispatch-btn')]);
  assert.deepEqual(JSON.parse(req.postData()), { mission_id: saved.body.missions[0].id });
  const id = await (await page.waitForSelector('#dispatch-ok:not([hidden]) a')).textContent();
  assert.deepEqual((await rest(server, 'GET', `/runs/${id}`)).body.config.mission, saved.body.missions[0].definition);
  await page.waitForSelector('#cancel-btn:not([hidden])');
  await page.click('#cancel-btn');
  await waitFor(async () => (await rest(server, 'GET', `/runs/${id}`)).body.status === 'canceled', 10000, 'the run to be canceled');
  await page.click('nav a[data-nav="runs"]');
  await page.selectOption('#runs-status', 'canceled');
  await page.waitForFunction((id) => {
    const rows = [...document.querySelectorAll('#runs-table tbody tr')];
    return rows.length === 1 && rows[0].dataset.id === id;
  }, id);
  await shot('11-runs-canceled');
  await page.selectOption('#runs-status', '');
  await page.click('nav a[data-nav="live"]');
});

test('two runs at once on disjoint vehicles: both on the map, the other one as a chip with its own cancel', async () => {
  await page.click('nav a[data-nav="live"]');
  await page.waitForFunction(() => !['running', 'queued'].includes(window.__agv.live.runStatus));
  const paper = (await rest(server, 'GET', '/scenarios/paper')).body;
  const b = JSON.parse(JSON.stringify(paper.definition || paper));
  delete b.name;
  for (const v of b.vehicles) v.id = `b${v.id.slice(3)}`;
  b.mission.leader = 'b1';
  b.mission.followers = ['b2', 'b3'];
  const put = await rest(server, 'PUT', '/scenarios/paper_b', b);
  assert.ok(put.status === 201 || put.status === 200, JSON.stringify(put.body));
  // paper_b first: the run that ends last (paper) is the world the page shows afterwards.
  const first = await rest(server, 'POST', '/runs', { mission: { scenario: 'paper_b' } });
  const second = await rest(server, 'POST', '/runs', { mission: { scenario: 'paper' } });
  assert.equal(first.status, 202, JSON.stringify(first.body));
  assert.equal(second.status, 202, JSON.stringify(second.body));
  // The newest run is the badge's; the first is a chip; all six vehicles are drawn.
  const chip = await page.waitForSelector(`#other-runs [data-run="${first.body.id}"]`, { timeout: 10000 });
  assert.match(await page.textContent('#run-badge'), new RegExp(second.body.id));
  await page.waitForFunction(() => window.__agv.live.map.scene.vehicles.length === 6);
  const drawn = (await vehiclePixels('live')).filter((v) => v.pixels > 0).map((v) => v.id).sort();
  assert.deepEqual(drawn, ['agv1', 'agv2', 'agv3', 'b1', 'b2', 'b3']);
  await shot('11c-two-runs');
  await (await chip.$('button')).click();
  await waitFor(async () => (await rest(server, 'GET', `/runs/${first.body.id}`)).body.status === 'canceled', 10000, 'the first run to be canceled');
  assert.equal((await rest(server, 'GET', `/runs/${second.body.id}`)).body.status, 'running');
  await page.waitForFunction(() => document.querySelectorAll('#other-runs [data-run]').length === 0);
  await page.click('#cancel-btn');
  await waitFor(async () => (await rest(server, 'GET', `/runs/${second.body.id}`)).body.status === 'canceled', 10000, 'the second run to be canceled');
});

test('a custom formation: slots dragged on the map become the mission\'s offsets', async () => {
  await page.click('nav a[data-nav="live"]');
  await page.waitForFunction(() => !['running', 'queued'].includes(window.__agv.live.runStatus));
  const leader = await page.evaluate(() => { const v = window.__agv.live.vehicles.get(document.getElementById('f-leader').value); return [v.pose.x_m, v.pose.y_m, v.pose.theta_rad]; });
  await page.selectOption('#f-shape', 'custom');
  const slots0 = await page.evaluate(() => window.__agv.live.map.scene.slots.map((s) => [s.x, s.y]));
  assert.equal(slots0.length, 2, 'one slot per follower (the triangle\'s, as a start)');
  // Drag slot 1 to 2 m left of the leader (world), in steps like a hand would.
  const box = await page.locator('#live-map').boundingBox();
  const [ax, ay] = await page.evaluate(([x, y]) => window.__agv.live.map.toScreen(x, y), slots0[0]);
  const tx = leader[0] - 2 * Math.sin(leader[2]), ty = leader[1] + 2 * Math.cos(leader[2]);
  const [bx, by] = await page.evaluate(([x, y]) => window.__agv.live.map.toScreen(x, y), [tx, ty]);
  await page.mouse.move(box.x + ax, box.y + ay);
  await page.mouse.down();
  await page.mouse.move(box.x + bx, box.y + by, { steps: 8 });
  await page.mouse.up();
  const after = await page.evaluate(() => ({ offsets: window.__agv.live.customOffsets, slots: window.__agv.live.map.scene.slots.map((s) => [s.x, s.y]),
    mission: window.__agv.live.buildMission() }));
  // In the leader's frame that is (0, 2) m, within a pixel of the drag (map scale ≥ 20 px/m).
  assert.ok(Math.abs(after.offsets[0][0]) < 0.06 && Math.abs(after.offsets[0][1] - 2) < 0.06, `offset 1 = (0, 2): ${after.offsets[0]}`);
  assert.ok(Math.hypot(after.slots[0][0] - tx, after.slots[0][1] - ty) < 0.06, 'the slot preview follows the drag');
  assert.deepEqual(after.slots[1], slots0[1], 'the other slot stays');
  assert.deepEqual(after.mission.formation, { shape: 'custom', offsets: after.offsets, assignment: 'fixed' });
  await shot('11b-custom-formation');
  // The server accepts it as a mission definition (validated against the scenario).
  const saved = await rest(server, 'POST', '/missions', { ...after.mission, name: 'custom' });
  assert.equal(saved.status, 201, JSON.stringify(saved.body));
  // (x + 0 turns a -0 from the drag's rounding into 0: JSON has no negative zero.)
  const plain = (a) => a.map((p) => p.map((x) => x + 0));
  assert.deepEqual(plain(saved.body.definition.formation.offsets), plain(after.offsets));
  await page.selectOption('#f-shape', 'triangle');
});

test('the alarm counter, the Stop-all button (and Shift+S) and Acknowledge work on every view', async () => {
  await page.goto(server.url + '/#/runs');
  await page.waitForSelector('body[data-conn="live"]');
  assert.ok(await page.isVisible('#stop-all'), 'Stop-all shown on the runs view');
  assert.ok(await page.isVisible('#alarm-count'), 'the counter shown on the runs view');
  const count = () => page.evaluate(() => Number(document.getElementById('alarm-count').dataset.count));
  const before = await count();
  const r = await rest(server, 'POST', '/runs', { mission: { scenario: 'paper' } });
  assert.equal(r.status, 202);
  const id = r.body.id;
  await waitFor(async () => (await rest(server, 'GET', `/runs/${id}`)).body.status === 'running', 10000, 'running');
  // The button, no confirmation: the run pauses, its stop_all alarm shows in the counter.
  await page.click('#stop-all');
  await waitFor(async () => (await rest(server, 'GET', `/runs/${id}`)).body.paused, 5000, 'paused by the button');
  await page.waitForFunction((n) => Number(document.getElementById('alarm-count').dataset.count) > n, before);
  assert.match(await page.textContent('#alarm-count'), /alarm/);
  await page.click('#alarm-count');
  await page.waitForSelector('#alarm-list li.sev-critical[data-state="active"] button[data-ack]');
  await shot('14a-alarms');
  const alarm = Number(await page.getAttribute('#alarm-list li.sev-critical[data-state="active"]', 'data-alarm'));
  assert.equal((await rest(server, 'POST', `/runs/${id}/resumption`)).status, 409, 'refused until acknowledged');
  await page.click(`#alarm-list li[data-alarm="${alarm}"] button[data-ack]`);
  await waitFor(async () => (await rest(server, 'GET', `/alarms/${alarm}`)).body.state === 'acknowledged', 5000, 'acknowledged');
  await page.waitForSelector(`#alarm-list li[data-alarm="${alarm}"][data-state="acknowledged"]`);
  assert.equal((await rest(server, 'POST', `/runs/${id}/resumption`)).status, 202);
  // Resumed: the alarm is over and acknowledged, it leaves the list and the counter.
  await page.waitForFunction((a) => !document.querySelector(`#alarm-list li[data-alarm="${a}"]`), alarm);
  await page.waitForFunction((n) => Number(document.getElementById('alarm-count').dataset.count) === n, before);
  // The keyboard shortcut on the live view.
  await page.click('#alarm-close');
  await page.goto(server.url + '/#/live');
  await page.waitForSelector('body[data-conn="live"]');
  assert.ok(await page.isVisible('#stop-all'), 'Stop-all shown on the live view');
  await page.keyboard.press('Shift+S');
  await waitFor(async () => (await rest(server, 'GET', `/runs/${id}`)).body.paused, 5000, 'paused by Shift+S');
  await page.waitForFunction((n) => Number(document.getElementById('alarm-count').dataset.count) > n, before);
  await shot('14b-stopped-by-shortcut');
  assert.equal((await rest(server, 'POST', `/runs/${id}/cancellation`)).status, 202);
  await waitFor(async () => (await rest(server, 'GET', `/runs/${id}`)).body.status === 'canceled', 10000, 'canceled');
});

test('the Token button names the role held; a viewer\'s token hides what a viewer may not do', async () => {
  const display = (sel) => page.$eval(sel, (e) => getComputedStyle(e).display);
  const hold = (t) => page.evaluate((t) => { localStorage.setItem('agv-station.token', t); return window.__agv.showRole(); }, t);
  if (!page.url().startsWith(server.url)) await page.goto(`${server.url}/#/live`);  // run alone
  await page.waitForFunction(() => window.__agv && document.body.dataset.role);
  await hold(TOKEN);
  assert.equal(await page.textContent('#token-btn'), 'operator · admin', 'the station\'s own token: admin, named --token-name');
  const viewer = execFileSync(BIN, ['token', 'add', '--role', 'viewer', '--name', 'vera', '--db', path.join(TMP, 'runs.db')], { stdio: ['ignore', 'pipe', 'ignore'] }).toString().trim();
  await hold(viewer);
  assert.equal(await page.textContent('#token-btn'), 'vera · viewer');
  for (const sel of ['#stop-all', '#dispatch-btn', '#save-btn']) assert.equal(await display(sel), 'none', `${sel} hidden from a viewer`);
  await shot('12b-viewer');
  await hold('not-a-token');
  assert.equal(await page.textContent('#token-btn'), 'Token (refused)');
  assert.notEqual(await display('#stop-all'), 'none', 'a refused token hides nothing: an action asks for a token');
  await hold(TOKEN);
  assert.notEqual(await display('#stop-all'), 'none');
});

test('the page reconnects after a server restart and notices the new session', async () => {
  const oldSession = await page.evaluate(() => document.body.dataset.sessionId);
  assert.ok(oldSession);
  const port = server.port;
  assert.equal(await stopServer(server), 0);
  await page.waitForSelector('body[data-conn="down"]');
  await page.waitForFunction(() => document.querySelector('#veh-table tbody tr.lost'));
  await shot('12-offline');
  server = await startServer({ port });
  await page.waitForFunction((old) => document.body.dataset.sessionId && document.body.dataset.sessionId !== old
    && document.body.dataset.conn === 'live', oldSession, { timeout: 15000 });
  await page.waitForSelector('#notice:not([hidden])');
  await page.waitForFunction(() => document.querySelectorAll('#veh-table tbody tr').length === 3 && !document.querySelector('#veh-table tbody tr.lost'));
  assert.equal(await page.evaluate(() => window.__agv.restarts), 1);
  await shot('13-reconnected');
  // Only expected errors: the 401/422 answers and the socket failing while the server was down.
  const unexpected = consoleErrors.filter((e) => !/status of (401|422)|WebSocket connection .* failed|ERR_CONNECTION_REFUSED/.test(e));
  assert.deepEqual(unexpected, []);
  assert.deepEqual(pageErrors, []);
});

test('100 vehicles at 20 Hz: frame times (measured, not asserted)', async () => {
  const big = await startServer({ scenario: 'hundred_vehicles.json', db: path.join(TMP, 'big.db'), speed: 1 });
  const p2 = await context.newPage();
  const errs = [];
  p2.on('pageerror', (e) => errs.push(String(e)));
  await p2.goto(big.url + '/');
  await p2.waitForFunction(() => window.__agv.live.map.scene.vehicles.length === 100, null, { timeout: 15000 });
  // The scenario's optimal slot assignment shows in the dispatch form.
  await p2.waitForFunction(() => document.getElementById('f-assignment').value === 'optimal', null, { timeout: 5000 });
  const r = await rest(big, 'POST', '/runs', { mission: { scenario: 'hundred_vehicles' } });
  assert.equal(r.status, 202, JSON.stringify(r.body));
  await p2.waitForFunction(() => window.__agv.live.runStatus === 'running', null, { timeout: 10000 });
  const m = await p2.evaluate(() => new Promise((resolve) => {
    const map = window.__agv.live.map, drawn0 = map.frameCount;
    let updates = 0;
    const orig = window.__agv.live.onVehicles.bind(window.__agv.live);
    window.__agv.live.onVehicles = (d) => { updates++; orig(d); };
    performance.mark('perf-start');
    const stamps = [];
    const tick = (t) => { stamps.push(t); if (t - stamps[0] < 3000) requestAnimationFrame(tick); else done(); };
    requestAnimationFrame(tick);
    function done() {
      performance.mark('perf-end');
      const span = performance.measure('perf', 'perf-start', 'perf-end').duration;
      const draws = map.frameTimes.slice(-Math.min(map.frameTimes.length, map.frameCount - drawn0));
      const iv = stamps.slice(1).map((t, i) => t - stamps[i]).sort((a, b) => a - b);
      const d = draws.slice().sort((a, b) => a - b);
      const q = (a, f) => a[Math.min(a.length - 1, Math.floor(a.length * f))];
      resolve({ span_ms: span, vehicles: map.scene.vehicles.length, updates, updates_hz: updates / (span / 1000),
        raf_frames: stamps.length, fps: (stamps.length - 1) / ((stamps[stamps.length - 1] - stamps[0]) / 1000),
        frame_interval_p50_ms: q(iv, 0.5), frame_interval_p95_ms: q(iv, 0.95),
        draw_ms_mean: d.reduce((a, b) => a + b, 0) / d.length, draw_ms_p95: q(d, 0.95), draws: d.length });
    }
  }));
  console.log('100 vehicles from the server:', JSON.stringify(m));
  await p2.screenshot({ path: path.join(ART, '14-hundred-vehicles.png') });
  await rest(big, 'POST', `/runs/${r.body.id}/cancellation`);  // the page alone for the next measurement
  // The simulator may step 100 vehicles slower than 20 Hz on this machine; so also feed the view
  // exactly 20 Hz of 100-vehicle updates (the server's own last frame, moved a little each time).
  const synth = await p2.evaluate(() => new Promise((resolve) => {
    const live = window.__agv.live, map = live.map;
    window.__agv.stream.ws && window.__agv.stream.ws.close();  // nothing else feeds the view now
    window.__agv.stream.connect = () => {};
    const base = [...live.vehicles.values()].map((v) => JSON.parse(JSON.stringify(v)));
    live.connected = true;
    const c0 = map.frameCount, stamps = [];
    let k = 0;
    const feed = setInterval(() => {
      k++;
      live.onVehicles({ run_id: live.runId, run_status: 'running', scenario: live.scenarioName, sim_time_s: k * 0.05,
        vehicles: base.map((v) => ({ ...v, pose: { x_m: v.pose.x_m + 0.02 * k, y_m: v.pose.y_m + 0.3 * Math.sin(k / 10), theta_rad: v.pose.theta_rad + 0.01 * k } })) });
    }, 50);
    const tick = (t) => { stamps.push(t); if (t - stamps[0] < 3000) requestAnimationFrame(tick); else done(); };
    requestAnimationFrame(tick);
    function done() {
      clearInterval(feed);
      const n = map.frameCount - c0, d = map.frameTimes.slice(-Math.min(n, map.frameTimes.length)).sort((a, b) => a - b);
      const iv = stamps.slice(1).map((t, i) => t - stamps[i]).sort((a, b) => a - b);
      const q = (a, f) => a[Math.min(a.length - 1, Math.floor(a.length * f))];
      const span = (stamps[stamps.length - 1] - stamps[0]) / 1000;
      resolve({ updates: k, updates_hz: k / span, map_draws: n, fps: (stamps.length - 1) / span,
        frame_interval_p50_ms: q(iv, 0.5), frame_interval_p95_ms: q(iv, 0.95), frame_interval_max_ms: iv[iv.length - 1],
        draw_ms_mean: d.reduce((a, b) => a + b, 0) / d.length, draw_ms_p95: q(d, 0.95) });
    }
  }));
  m.synthetic_20hz = synth;
  console.log('100 vehicles at a synthetic 20 Hz:', JSON.stringify(synth));
  fs.writeFileSync(path.join(ART, 'perf-100-vehicles.json'), JSON.stringify(m, null, 2));
  assert.equal(m.vehicles, 100);
  // The run page of that (canceled) 100-vehicle run plots the first 8 by default, all 100 or the
  // leader and the picked vehicle on request (legend entries of the speeds plot).
  await waitFor(async () => (await rest(big, 'GET', `/runs/${r.body.id}`)).body.status === 'canceled', 10000, 'the big run to end');
  await p2.goto(`${big.url}/#/run/${r.body.id}`);
  const legend = () => p2.evaluate(() => document.querySelector('canvas[data-plot="speeds"]')?.closest('.plot').querySelectorAll('.legend span').length || 0);
  await p2.waitForFunction(() => Number(document.querySelector('canvas[data-plot="speeds"]')?.dataset.points) > 0, null, { timeout: 20000 });
  assert.equal(await legend(), 8);
  await p2.selectOption('#plot-vehicles', 'all');
  await waitFor(async () => (await legend()) === 100, 10000, '100 vehicles plotted');
  await p2.selectOption('#plot-vehicles', 'selected');
  const want = await p2.evaluate(() => { const run = window.__agv.run; return new Set([run.selected, run.groups.find((g) => g.role === 'leader').id]).size; });
  await waitFor(async () => (await legend()) === want, 10000, `the leader and the selected vehicle plotted (${want} series)`);
  await p2.screenshot({ path: path.join(ART, '15-hundred-vehicles-run-page.png') });
  assert.deepEqual(errs, []);
  await p2.close();
  await stopServer(big);
});
