// Browser test of the site on the dashboard (web/js/site.js) in Debian's headless Chromium driven
// by playwright-core: a site map uploaded over REST and a scenario on it, chosen in the dispatch
// form; the map drawn under the live grid and the leader's route previewed; two waypoints clicked
// (the scenario's route replaced, not extended) and the new route previewed round a wall; the
// mission dispatched and the leader seen driving that route to success; its replay over the map. Screenshots go to
// $AGV_WEB_ARTIFACTS (default build/web-artifacts).
//
//   node --test tests/web/site.test.mjs            (binary from $AGV_BINARY or build/agv-station)
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { ART, openStation, closeStation, pixelsAt as pixelsOn, clickWorld as clickOn } from './harness.mjs';

const TOKEN = 'web-site-token-0123456789';
const TMP = fs.mkdtempSync(path.join(os.tmpdir(), 'agv-web-site-'));
fs.mkdirSync(ART, { recursive: true });

// The site: 24 m × 12 m at 0.1 m, walls 0.3 m thick round it and a wall across the middle
// (x 11.9 .. 12.2) from the south wall up to y = 8, so the way east is over its end.
const RES = 0.1, W = 240, H = 120;
function sitePgm() {
  const px = Buffer.alloc(W * H, 254);
  const wall = (x0, y0, x1, y1) => {
    for (let iy = Math.round(y0 / RES); iy < Math.round(y1 / RES); iy++)
      for (let ix = Math.round(x0 / RES); ix < Math.round(x1 / RES); ix++) px[(H - 1 - iy) * W + ix] = 0;
  };
  wall(0, 0, 24, 0.3); wall(0, 11.7, 24, 12); wall(0, 0, 0.3, 12); wall(23.7, 0, 24, 12);
  wall(11.9, 0, 12.2, 8);
  return Buffer.concat([Buffer.from(`P5\n${W} ${H}\n255\n`), px]);
}
const YAML = 'image: site.pgm\nresolution: 0.1\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n';
const SCENARIO = {
  description: 'A column of three on an uploaded site map', world: { map: 'web_site' },
  vehicles: [{ id: 's1', pose: [3, 3, 0] }, { id: 's2', pose: [1.8, 3, 0] }, { id: 's3', pose: [0.6, 3, 0] }],
  mission: { leader: 's1', followers: ['s2', 's3'], formation: { shape: 'column', spacing_m: 1.2 }, waypoints: [[6, 3]], speed_mps: 0.6 },
};

let proc, url, rest, context, page, consoleErrors, pageErrors;
const shot = (name) => page.screenshot({ path: path.join(ART, `${name}.png`) });
const pixelsAt = (x, y, c) => pixelsOn(page, x, y, c);
const clickWorld = (x, y) => clickOn(page, x, y);

// Distance from p to the polyline pts.
function toPolyline(p, pts) {
  let best = Infinity;
  for (let i = 0; i + 1 < pts.length; i++) {
    const [ax, ay] = pts[i], [bx, by] = pts[i + 1], dx = bx - ax, dy = by - ay, l2 = dx * dx + dy * dy;
    const t = l2 > 0 ? Math.max(0, Math.min(1, ((p[0] - ax) * dx + (p[1] - ay) * dy) / l2)) : 0;
    best = Math.min(best, Math.hypot(p[0] - ax - t * dx, p[1] - ay - t * dy));
  }
  return best;
}

let station;
before(async () => {
  station = await openStation(TMP, TOKEN);
  ({ proc, url, rest, context, page, consoleErrors, pageErrors } = station);
});
after(() => closeStation(station, TMP));

test('an uploaded site map: route previewed, waypoints clicked anew, the run drives the route', async () => {
  let r = await rest('PUT', '/maps/web_site', { yaml: YAML, image_base64: sitePgm().toString('base64') });
  assert.equal(r.status, 201, JSON.stringify(r.body));
  r = await rest('PUT', '/scenarios/web_site', SCENARIO);
  assert.equal(r.status, 201, JSON.stringify(r.body));

  await page.goto(`${url}/#/live`);
  await page.waitForSelector('body[data-conn="live"]');
  await page.selectOption('#f-scenario', 'web_site');
  // The site map under the grid and the scenario's own route, previewed by the server.
  await page.waitForFunction(() => { const m = window.__agv.live.map; return m.site && m.site.name === 'web_site' && m.route; });
  assert.match(await page.textContent('#route-status'), /planned route: 3\.0 m/);
  await page.waitForTimeout(200);  // the next frame draws them
  await shot('site-01-preview');
  assert.ok(await pixelsAt(12.05, 4, [107, 118, 134]) > 20, 'the middle wall of the site map is drawn');
  assert.ok(await pixelsAt(4.5, 3, [63, 185, 80]) > 10, 'the previewed route is drawn');

  // The first click replaces the scenario's waypoint; the second extends the new route.
  await page.click('#wp-edit');
  await clickWorld(18, 3);
  await clickWorld(21, 6);
  await page.waitForFunction(() => document.querySelectorAll('#wp-list li[data-pointer]').length === 2);
  const wps = await page.evaluate(() => window.__agv.live.map.waypoints);
  assert.ok(Math.abs(wps[0][0] - 18) < 0.1 && Math.abs(wps[0][1] - 3) < 0.1, `first waypoint at (18, 3): ${wps[0]}`);
  // The preview goes round the wall's end (y > 8), not through it.
  const route = await page.waitForFunction(() => {
    const m = window.__agv.live.map;
    return m.route && m.route.length > 3 && Math.abs(m.route[m.route.length - 1][0] - m.waypoints[1][0]) < 1e-9 && m.route;
  }).then((h) => h.jsonValue());
  assert.ok(Math.max(...route.map((p) => p[1])) > 8.4, 'the route passes the wall\'s end');
  await shot('site-02-clicked-route');

  // A waypoint the column cannot reach (inside the wall's clearance): the 422's detail is shown.
  await clickWorld(12.05, 8.3);
  await page.waitForFunction(() => document.getElementById('route-status').classList.contains('bad'));
  assert.match(await page.textContent('#route-status'), /no route to waypoint 3/);
  await clickWorld(12.05, 8.3);  // removed again
  await page.waitForFunction(() => !document.getElementById('route-status').classList.contains('bad') && window.__agv.live.map.route);

  await page.evaluate((t) => localStorage.setItem('agv-station.token', t), TOKEN);
  await page.click('#dispatch-btn');
  const runId = await (await page.waitForSelector('#dispatch-ok:not([hidden]) a')).textContent();
  const run = (await rest('GET', `/runs/${runId}`)).body;
  assert.deepEqual(run.config.leader_route, route, 'the run drives the previewed route');
  // While it runs: the map shows the run's route and the leader stays on it.
  const seen = [];
  await page.waitForFunction(() => window.__agv.live.activeRun());
  for (let i = 0; i < 200; i++) {
    const s = await page.evaluate(() => { const v = window.__agv.live.vehicles.get('s1'), l = window.__agv.live;
      return { p: v ? [v.pose.x_m, v.pose.y_m] : null, active: l.activeRun(), route: l.map.route }; });
    if (!s.active) break;
    assert.deepEqual(s.route, route);
    if (s.p) seen.push(s.p);
    if (i === 20) await shot('site-03-running');
    await page.waitForTimeout(50);
  }
  const off = Math.max(...seen.map((p) => toPolyline(p, route)));
  assert.ok(seen.length > 20, `the leader was seen moving (${seen.length} samples)`);
  assert.ok(off < 0.5, `the leader stayed within 0.5 m of its route (worst ${off.toFixed(2)} m)`);
  assert.ok(seen.some((p) => p[0] > 12.5), 'the leader got past the wall');
  let final;
  for (let i = 0; i < 300 && !final; i++) {
    const b = (await rest('GET', `/runs/${runId}`)).body;
    if (['succeeded', 'failed', 'canceled', 'aborted'].includes(b.status)) final = b;
    else await new Promise((res) => setTimeout(res, 100));
  }
  assert.equal(final && final.status, 'succeeded', `run ended ${final && final.status}: ${final && final.error}`);
  await shot('site-04-succeeded');
  // The run's page replays it over the same site map and route.
  await page.goto(`${url}/#/run/${runId}`);
  await page.waitForFunction((route) => { const m = window.__agv.run.map;
    return m.site && m.site.name === 'web_site' && JSON.stringify(m.route) === JSON.stringify(route); }, route);
  await shot('site-05-replay');
  assert.deepEqual(pageErrors, []);
  assert.deepEqual(consoleErrors.filter((e) => !/status of 422/.test(e)), []);
});
