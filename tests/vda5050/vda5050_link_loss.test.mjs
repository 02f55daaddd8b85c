// A VDA 5050 vehicle's broker connection lost in a formation run, end to end: a broker
// (broker.mjs), `agv-station serve --mqtt` with sim/scenarios/paper_vda5050.json and three npm
// vda-5050-lib AgvController + VirtualAgvAdapter vehicles, made to follow 2.0 where the library
// departs from it (conform.mjs: our `actions` key, ONLINE after a reconnection). Mid-run one
// follower's connection is ended without a DISCONNECT, so the broker sends its last will
// (CONNECTIONBROKEN). Checks, in order: the station marks it stale, then lost; the run pauses
// with a link_lost alarm and the two others are paused by `startPause` (2.0: pause mode on);
// the follower comes back (its library reconnects), the resumption is refused until the alarm
// is acknowledged over REST, then the run resumes (`stopPause`) and succeeds, and no vehicle
// reported an error or refused an order (the follower's order was not extended while it was
// away, so its next update stitches on the base it has).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { createRequire } from 'node:module';
import { startBroker } from './broker.mjs';
import { breakConnection, conform } from './conform.mjs';
import { api, dispatch, events, scenarioVehicles, startStation, stop, tmpdir, until, untilHeard, untilTerminal }
  from '../e2e/lib.mjs';

const require = createRequire(import.meta.url);
const { AgvController, VirtualAgvAdapter } = require('vda-5050-lib');

const RECONNECT_MS = 5000;  // the lost follower's library reconnects after this: > lost (2 s)

async function startVehicle(v, brokerUrl, reconnectPeriod) {
  const c = new AgvController({ manufacturer: v.manufacturer, serialNumber: v.serial_number },
    { interfaceName: 'uagv', transport: { brokerUrl, reconnectPeriod }, vdaVersion: '2.0.0' },
    { agvAdapterType: VirtualAgvAdapter, publishVisualizationInterval: 100 },
    { initialPosition: { mapId: 'world', x: v.pose[0], y: v.pose[1], theta: v.pose[2], lastNodeId: 'start' },
      vehicleSpeed: 1.0 });
  await c.start();
  conform(c);
  return c;
}

async function kinds(station, id, kind, vehicle) {
  return (await events(station, id)).filter((e) => e.kind === kind && (vehicle === undefined || e.vehicle_id === vehicle));
}

test('one vehicle\'s broker connection lost: stale, lost, the others paused, resumed after the acknowledgement', { timeout: 90000 }, async () => {
  const broker = await startBroker();
  const dir = tmpdir('agv-vda5050-link-loss-');
  const station = await startStation({ scenario: 'paper_vda5050.json', dir, extra: ['--mqtt', broker.url] });
  const vs = await scenarioVehicles(station, 'paper_vda5050');
  const cars = new Map();
  try {
    const victim = vs[1].id;  // a follower
    for (const v of vs) cars.set(v.id, await startVehicle(v, broker.url, v.id === victim ? RECONNECT_MS : 1000));
    const others = vs.filter((v) => v.id !== victim).map((v) => cars.get(v.id));
    await untilHeard(station, vs.map((v) => v.id));
    const id = await dispatch(station, { scenario: 'paper_vda5050', waypoints: [[6.0, 0.0]] });
    const leader = cars.get(vs[0].id);
    await until(() => leader.currentState.agvPosition?.x > vs[0].pose[0] + 1.0, 20000, 'the leader to drive 1 m');

    breakConnection(cars.get(victim));
    await until(async () => (await kinds(station, id, 'link_stale', victim)).length > 0, 5000, 'stale');
    await until(async () => (await kinds(station, id, 'link_lost', victim)).length > 0, 5000, 'lost');
    await until(async () => (await kinds(station, id, 'paused')).length > 0, 2000, 'the run paused');
    assert.equal((await api(station, 'GET', `/runs/${id}`)).body.paused, true);
    const lostAlarm = () => api(station, 'GET', '/alarms?state=open').then((r) => r.body.alarms.find(
      (a) => a.kind === 'link_lost' && a.source.run_id === id && a.source.vehicle_id === victim));
    assert.equal((await lostAlarm())?.state, 'active', 'a link_lost alarm for the lost follower');
    await until(() => others.every((c) => c.currentState.paused === true), 3000,
      'the others paused by startPause');

    // Back: its library reconnects, says ONLINE (conform.mjs), its positions count again.
    await until(async () => (await kinds(station, id, 'link_ok', victim)).length > 0, RECONNECT_MS + 5000,
      'the follower back');
    await until(async () => (await lostAlarm())?.state === 'cleared_unacknowledged', 2000, 'the alarm cleared');
    const refused = await api(station, 'POST', `/runs/${id}/resumption`, {});
    assert.equal(refused.status, 409, 'no resumption before the acknowledgement');
    const alarm = await lostAlarm();
    assert.equal((await api(station, 'POST', `/alarms/${alarm.id}/acknowledgement`, {})).status, 200);
    const resumed = await api(station, 'POST', `/runs/${id}/resumption`, {});
    assert.equal(resumed.status, 202, JSON.stringify(resumed.body));
    await until(() => [...cars.values()].every((c) => c.currentState.paused === false), 3000,
      'every vehicle resumed by stopPause');

    const run = await untilTerminal(station, id, 40000);
    const evs = await events(station, id);
    assert.equal(run.status, 'succeeded', `run ${id}: ${run.error} (summary ${JSON.stringify(run.summary)})`);
    assert.equal(run.summary.goal_reached, true);
    assert.ok(evs.some((e) => e.kind === 'resumed'));
    const complaints = evs.filter((e) => e.kind === 'vehicle_error' || e.kind === 'order_rejected');
    assert.deepEqual(complaints, [], 'no vehicle reported an error or refused an order');
    console.log(`link loss: final formation error ${run.summary.final_formation_error_m} m`);
  } finally {
    for (const c of cars.values()) await c.stop();
    assert.equal(await stop(station.proc), 0, 'station exits 0 on SIGTERM');
    await broker.close();
  }
});
