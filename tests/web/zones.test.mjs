// Browser test of the zones on the dashboard (web/js/zones.js) in Debian's headless Chromium driven
// by playwright-core: a keep-out polygon drawn by clicking its vertices and a slow circle by its
// centre and rim, both saved (PUT /zones) and listed, the polygon drawn with its red hatch; a
// vertex dragged and saved again; a refused zone's errors shown at their JSON Pointers; a run
// dispatched with the zones, whose stream (runs[].zones) carries them; the polygon deleted
// (DELETE /zones). Screenshots go to $AGV_WEB_ARTIFACTS (default build/web-artifacts).
//
//   node --test tests/web/zones.test.mjs           (binary from $AGV_BINARY or build/agv-station)
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { ART, openStation, closeStation, pixelsAt as pixelsOn, clickWorld as clickOn } from './harness.mjs';

const TOKEN = 'web-zones-token-0123456789';
const TMP = fs.mkdtempSync(path.join(os.tmpdir(), 'agv-web-zones-'));
fs.mkdirSync(ART, { recursive: true });

let proc, url, rest, context, page, consoleErrors, pageErrors;
const shot = (name) => page.screenshot({ path: path.join(ART, `${name}.png`) });
const pixelsAt = (x, y, c) => pixelsOn(page, x, y, c);
const clickWorld = (x, y) => clickOn(page, x, y);

let station;
before(async () => {
  station = await openStation(TMP, TOKEN);
  ({ proc, url, rest, context, page, consoleErrors, pageErrors } = station);
});
after(() => closeStation(station, TMP));

const SCENARIO = {
  description: 'Two vehicles beside the zones', world: { bounds: { min_x_m: 0, min_y_m: 0, max_x_m: 20, max_y_m: 12 } },
  vehicles: [{ id: 'z1', pose: [2, 2, 0] }, { id: 'z2', pose: [1, 2, 0] }],
  mission: { leader: 'z1', followers: ['z2'], formation: { shape: 'column', spacing_m: 1.0 }, waypoints: [[4, 2]], speed_mps: 0.5 },
};
const near = (a, b, tol) => Math.abs(a - b) <= tol;

test('zones drawn, saved, listed, edited, streamed and deleted from the live map', async () => {
  const r = await rest('PUT', '/scenarios/web_zones', SCENARIO);
  assert.equal(r.status, 201, JSON.stringify(r.body));
  await page.goto(`${url}/#/live`);
  await page.evaluate((t) => localStorage.setItem('agv-station.token', t), TOKEN);
  await page.reload();
  await page.waitForSelector('body[data-conn="live"]');
  await page.waitForFunction(() => [...document.querySelectorAll('#f-scenario option')].some((o) => o.value === 'web_zones'));
  await page.selectOption('#f-scenario', 'web_zones');
  await page.waitForFunction(() => window.__agv.live.zones.loadedFor === 'web_zones');
  await page.waitForFunction(() => { const w = window.__agv.live.map.world; return w && w.bounds.max_x_m === 20 && w.bounds.max_y_m === 12; });
  assert.equal(await page.isVisible('#zone-empty'), true);
  const tol = await page.evaluate(() => 1.5 / window.__agv.live.map.view.s);  // a pixel and a half in metres

  // A keep-out polygon: four vertices clicked, the first clicked again to close it.
  await page.click('#zone-new-polygon');
  for (const [x, y] of [[8, 4], [12, 4], [12, 8], [8, 8]]) await clickWorld(x, y);
  await clickWorld(8, 4);
  await page.waitForFunction(() => window.__agv.live.zones.draft.closed);
  await page.fill('#zone-name', 'bay');
  await page.click('#zone-save');
  await page.waitForSelector('#zone-list li[data-name="bay"]');
  let z = (await rest('GET', '/zones/bay')).body;
  assert.equal(z.scenario, 'web_zones');
  assert.equal(z.kind, 'keep_out');
  assert.equal(z.shape.type, 'polygon');
  assert.equal(z.shape.vertices.length, 4);
  [[8, 4], [12, 4], [12, 8], [8, 8]].forEach(([x, y], i) => assert.ok(near(z.shape.vertices[i][0], x, tol) && near(z.shape.vertices[i][1], y, tol),
    `vertex ${i} at (${x}, ${y}): ${z.shape.vertices[i]}`));
  await page.waitForTimeout(200);
  // The hatch: rgba(248, 81, 73, .55) lines over the zone's faint red tint on the world's floor.
  const HATCH = [154, 57, 55];
  assert.ok(await pixelsAt(9, 5, HATCH) > 10, 'the keep-out zone is drawn with its red hatch');
  assert.equal(await pixelsAt(5, 10, HATCH), 0, 'and nothing red outside it');

  // A slow circle: centre, then a point on the rim; a speed limit of 0.2 m/s.
  await page.click('#zone-new-circle');
  await clickWorld(16, 6);
  await clickWorld(18, 6);
  await page.fill('#zone-name', 'aisle');
  await page.selectOption('#zone-kind', 'slow');
  await page.fill('#zone-speed', '0.2');
  await page.click('#zone-save');
  await page.waitForSelector('#zone-list li[data-name="aisle"]');
  z = (await rest('GET', '/zones/aisle')).body;
  assert.equal(z.kind, 'slow');
  assert.equal(z.speed_limit_mps, 0.2);
  assert.ok(near(z.shape.center[0], 16, tol) && near(z.shape.center[1], 6, tol), `centre ${z.shape.center}`);
  assert.ok(near(z.shape.radius_m, 2, 2 * tol), `radius ${z.shape.radius_m}`);
  assert.match(await page.textContent('#zone-list li[data-name="aisle"]'), /slow ≤ 0\.20 m\/s · circle/);
  await page.waitForTimeout(200);
  await shot('zones-01-saved');

  // Edit the polygon: its vertex (12, 8) dragged to (14, 9), saved.
  await page.click('#zone-list li[data-name="bay"]');
  const [sx, sy] = await page.evaluate(() => window.__agv.live.map.toScreen(12, 8));
  const [tx, ty] = await page.evaluate(() => window.__agv.live.map.toScreen(14, 9));
  const box = await page.locator('#live-map').boundingBox();
  await page.mouse.move(box.x + sx, box.y + sy);
  await page.mouse.down();
  await page.mouse.move(box.x + (sx + tx) / 2, box.y + (sy + ty) / 2, { steps: 4 });
  await page.mouse.move(box.x + tx, box.y + ty, { steps: 4 });
  await page.mouse.up();
  await shot('zones-02-dragged');
  await page.click('#zone-save');
  await page.waitForFunction(() => document.getElementById('zone-form').hidden);
  z = (await rest('GET', '/zones/bay')).body;
  assert.ok(near(z.shape.vertices[2][0], 14, tol) && near(z.shape.vertices[2][1], 9, tol), `dragged vertex: ${z.shape.vertices[2]}`);
  assert.ok(near(z.shape.vertices[1][0], 12, tol) && near(z.shape.vertices[1][1], 4, tol), 'the other vertices stay');

  // A polygon of two vertices is refused by the server: the error is shown at its pointer.
  await page.click('#zone-new-polygon');
  await clickWorld(3, 9);
  await clickWorld(5, 9);
  await page.fill('#zone-name', 'thin');
  await page.click('#zone-save');
  await page.waitForSelector('#zone-error:not([hidden])');
  assert.match(await page.textContent('#zone-error'), /\/shape\/vertices/);
  assert.equal((await rest('GET', '/zones/thin')).status, 404, 'nothing stored');
  await page.click('#zone-cancel');

  // Dispatched, the run drives with the stored zones, and the stream carries them.
  await page.click('#dispatch-btn');
  await page.waitForSelector('#dispatch-ok:not([hidden]) a');
  const streamed = await page.waitForFunction(() => {
    const names = window.__agv.live.zones.streamed.map((q) => q.name).sort();
    return names.length === 2 && names;
  }).then((h) => h.jsonValue());
  assert.deepEqual(streamed, ['aisle', 'bay']);

  // Deleted: gone from the list, the store and the map's stored zones.
  await page.click('#zone-list li[data-name="bay"]');
  await page.click('#zone-delete');
  await page.waitForFunction(() => !document.querySelector('#zone-list li[data-name="bay"]'));
  assert.equal((await rest('GET', '/zones/bay')).status, 404);
  assert.equal(await page.evaluate(() => window.__agv.live.zones.stored.length), 1);
  await shot('zones-03-deleted');
  assert.deepEqual(pageErrors, []);
  assert.deepEqual(consoleErrors.filter((e) => !/status of 422/.test(e)), []);
});
