// The station as master control of VDA 5050 vehicles, end to end: a broker (broker.mjs), three
// npm vda-5050-lib AgvController + VirtualAgvAdapter vehicles at the start poses of
// sim/scenarios/paper_vda5050.json, and `agv-station serve --mqtt` driving them in the paper's
// triangle over orders (relay mode, docs/vda5050.md "Formation over orders"). The route is the
// scenario's first leg (6 m, before obstacle o1: over orders there is no VFH+ to go around it).
// Checks: the run succeeds with the goal reached, no collision, a formation error in the
// summary, and no vehicle reports an error but one: the run's final stop is our 2.0 instantActions
// (`actions`), which vda-5050-lib 1.4.0 refuses as it wants the 1.1 key (docs/vda5050.md
// "Readings"); that refusal is expected, and shows the vehicle's own words reach the station.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { createRequire } from 'node:module';
import { startBroker } from './broker.mjs';
import { api, dispatch, events, scenarioVehicles, startStation, stop, tmpdir, untilHeard, untilTerminal }
  from '../e2e/lib.mjs';

const require = createRequire(import.meta.url);
const { AgvController, VirtualAgvAdapter } = require('vda-5050-lib');

test('three vda-5050-lib vehicles in the paper triangle reach the goal over orders', { timeout: 60000 }, async () => {
  const broker = await startBroker();
  const dir = tmpdir('agv-vda5050-formation-');
  const station = await startStation({ scenario: 'paper_vda5050.json', dir, extra: ['--mqtt', broker.url] });
  const vs = await scenarioVehicles(station, 'paper_vda5050');
  const cars = [];
  try {
    for (const v of vs) {
      const c = new AgvController({ manufacturer: v.manufacturer, serialNumber: v.serial_number },
        { interfaceName: 'uagv', transport: { brokerUrl: broker.url }, vdaVersion: '2.0.0' },
        { agvAdapterType: VirtualAgvAdapter, publishVisualizationInterval: 100 },
        { initialPosition: { mapId: 'world', x: v.pose[0], y: v.pose[1], theta: v.pose[2], lastNodeId: 'start' },
          vehicleSpeed: 1.0 });
      await c.start();
      cars.push(c);
    }
    await untilHeard(station, vs.map((v) => v.id));
    const id = await dispatch(station, { scenario: 'paper_vda5050', waypoints: [[6.0, 0.0]] });
    const run = await untilTerminal(station, id, 40000);
    const evs = await events(station, id);
    assert.deepEqual(evs.filter((e) => e.kind.startsWith('collision')), [], 'no collision event');
    assert.equal(run.status, 'succeeded', `run ${id}: ${run.error} (summary ${JSON.stringify(run.summary)})`);
    assert.equal(run.summary.goal_reached, true);
    assert.equal(run.summary.collisions, 0);
    console.log(`formation summary: ${JSON.stringify(run.summary)}`);
    const veh = (await api(station, 'GET', '/vehicles')).body.vehicles;
    for (const v of vs) {
      const detail = (veh.find((x) => x.id === v.id).detail ?? '')
        .split('; ').filter((e) => !/validationError: invalid instant actions/.test(e)).join('; ');
      assert.ok(!/WARNING|FATAL/.test(detail), `${v.id} reported: ${detail}`);
    }
    assert.ok(typeof run.summary.final_formation_error_m === 'number', 'formation error reported');
  } finally {
    for (const c of cars) await c.stop();
    assert.equal(await stop(station.proc), 0, 'station exits 0 on SIGTERM');
    const figures = /vda5050: .*follower order updates.*/.exec(station.log());
    if (figures) console.log(figures[0]);
    await broker.close();
  }
});
