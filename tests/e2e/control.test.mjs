// End to end over loopback UDP : real `agv-station serve` with both
// UDP sources, real `agv-station vehicle` emulators as separate processes, the paper mission in
// control mode. Selected with E2E_CASE=mavlink|json|mixed (one CTest test each, so they run in
// parallel); without it every case runs.
import assert from 'node:assert/strict';
import { test } from 'node:test';

import { api, dispatch, events, scenarioVehicles, startStation, startVehicle, stop, tmpdir, untilHeard,
         untilTerminal } from './lib.mjs';

const only = process.env.E2E_CASE;
const cases = {
  // Three emulated ArduPilot rovers (sysids 1..3), each its own process and socket.
  mavlink: { scenario: 'paper_mavlink', vehicles: (vs) => vs.map((v) => ({ protocol: 'mavlink', ids: [v.id], poses: [v.pose] })) },
  // Three JSON robots whose poses come from one motion-capture stream of three bodies.
  json: { scenario: 'paper_json', vehicles: (vs) => [{ protocol: 'json', mocap: true, name: 'mocap', ids: vs.map((v) => v.id), poses: vs.map((v) => v.pose) }] },
  // One MAVLink leader, two simulated followers.
  mixed: { scenario: 'paper_mixed', vehicles: (vs) => vs.filter((v) => v.source === 'mavlink').map((v) => ({ protocol: 'mavlink', ids: [v.id], poses: [v.pose] })) },
};

for (const [name, c] of Object.entries(cases)) {
  test(`${name}: the paper mission in control mode completes with no collision`, { skip: only && only !== name, timeout: 150000 }, async () => {
    const dir = tmpdir(`agv-e2e-${name}-`);
    const station = await startStation({ scenario: `${c.scenario}.json`, dir });
    const vs = await scenarioVehicles(station, c.scenario);
    const external = vs.filter((v) => (v.source ?? 'sim') !== 'sim');
    const emus = c.vehicles(vs).map((spec) =>
      startVehicle({ ...spec, dir, port: spec.protocol === 'mavlink' ? station.mavlinkPort : station.jsonPort }));
    try {
      const heard = await untilHeard(station, external.map((v) => v.id));
      for (const v of external) assert.equal(heard.find((x) => x.id === v.id).source, v.source);
      const id = await dispatch(station, { scenario: c.scenario });
      const run = await untilTerminal(station, id, 140000);
      const evs = await events(station, id);
      const collisions = evs.filter((e) => e.kind.startsWith('collision'));
      assert.deepEqual(collisions, [], 'no collision event');
      assert.equal(run.status, 'succeeded', `run ${id}: ${run.error} (summary ${JSON.stringify(run.summary)})`);
      assert.equal(run.summary.collisions, 0);
      assert.equal(run.summary.goal_reached, true);
      // Sources are recorded per vehicle.
      for (const v of vs) assert.equal(run.vehicles.find((x) => x.vehicle_id === v.id).source, v.source ?? 'sim');
      // The vehicles really moved: where the emulators say they are is where the station says.
      for (const e of emus) await stop(e.proc, 'SIGTERM');
      const veh = (await api(station, 'GET', '/vehicles')).body.vehicles;
      for (const e of emus) {
        for (const r of e.report().vehicles) {
          assert.ok(r.final_pose.x > 20, `${r.id} drove the route (x = ${r.final_pose.x})`);
          const m = veh.find((x) => x.id === r.id).measured.pose;
          assert.ok(Math.hypot(m.x_m - r.final_pose.x, m.y_m - r.final_pose.y) < 0.1,
                    `${r.id}: station's measured pose ${JSON.stringify(m)} vs the vehicle's ${JSON.stringify(r.final_pose)}`);
        }
      }
      const diag = (await api(station, 'GET', '/diagnostics/udp')).body;
      assert.ok(diag.endpoints.length >= 1);
      for (const ep of diag.endpoints) assert.equal(ep.malformed, 0, `malformed datagrams from ${ep.endpoint}`);
      assert.deepEqual(diag.unregistered, []);
    } finally {
      for (const e of emus) await stop(e.proc, 'SIGKILL');
      assert.equal(await stop(station.proc), 0, 'station exits 0 on SIGTERM');
    }
  });
}
