// End to end over loopback UDP (issue 5): relay mode forwards states along the topology's edges
// only; a vehicle that goes silent is stale after 0.5 s and lost after 2 s, the others are told to
// stop and the run pauses until the operator resumes (refused while lost) or cancels.
// E2E_CASE=relay|watchdog selects one case (one CTest test each).
import assert from 'node:assert/strict';
import { test } from 'node:test';

import { api, dispatch, events, scenarioVehicles, sleep, startStation, startVehicle, stop, tmpdir, until,
         untilHeard, untilTerminal } from './lib.mjs';

const only = process.env.E2E_CASE;

async function fleet(name) {
  const dir = tmpdir(`agv-e2e-${name}-`);
  const station = await startStation({ scenario: 'paper_json.json', dir });
  const vs = await scenarioVehicles(station, 'paper_json');
  const emus = Object.fromEntries(vs.map((v) =>
    [v.id, startVehicle({ protocol: 'json', ids: [v.id], poses: [v.pose], dir, port: station.jsonPort })]));
  await untilHeard(station, vs.map((v) => v.id));
  return { station, emus, ids: vs.map((v) => v.id) };
}

async function teardown({ station, emus }) {
  for (const e of Object.values(emus)) await stop(e.proc, 'SIGKILL');
  assert.equal(await stop(station.proc), 0, 'station exits 0 on SIGTERM');
}

test('relay: states go along the chain agv1 -> agv2 -> agv3 only; the leader gets the mission', { skip: only && only !== 'relay', timeout: 60000 }, async () => {
  const f = await fleet('relay');
  try {
    const id = await dispatch(f.station, {
      scenario: 'paper_json', mode: 'relay',
      topology: { adjacency: [[0, 0, 0], [1, 0, 0], [0, 1, 0]] },  // a_ij > 0: i hears j
    });
    await until(async () => (await api(f.station, 'GET', `/runs/${id}`)).body.status === 'running', 10000, 'running');
    await sleep(3000);
    assert.equal((await api(f.station, 'POST', `/runs/${id}/cancellation`, {})).status, 202);
    const run = await untilTerminal(f.station, id, 10000);
    assert.equal(run.status, 'canceled');
    for (const e of Object.values(f.emus)) assert.equal(await stop(e.proc, 'SIGTERM'), 0);
    const rep = Object.fromEntries(Object.entries(f.emus).map(([k, e]) => [k, e.report().vehicles[0]]));
    assert.deepEqual(Object.keys(rep.agv1.states_received), [], 'the leader hears nobody');
    assert.deepEqual(Object.keys(rep.agv2.states_received), ['agv1']);
    assert.deepEqual(Object.keys(rep.agv3.states_received), ['agv2']);
    // Forwarded as they arrive: ~50 Hz for ~3 s.
    assert.ok(rep.agv2.states_received.agv1 > 50, `agv2 got ${rep.agv2.states_received.agv1} states of agv1`);
    assert.ok(rep.agv3.states_received.agv2 > 50, `agv3 got ${rep.agv3.states_received.agv2} states of agv2`);
    assert.ok(rep.agv1.missions_received >= 1 && rep.agv1.mission.role === 'leader', JSON.stringify(rep.agv1.mission));
    assert.equal(rep.agv1.mission.waypoints.length, 2);
    assert.equal(rep.agv3.mission?.role, 'follower');
    // Relay mode: vehicles run their own control, the station sends no velocity commands.
    for (const k of f.ids) assert.equal(rep[k].commands_received - rep[k].stops_received, 0, `${k} got no moving cmd_vel`);
  } finally {
    await teardown(f);
  }
});

test('watchdog: a silent vehicle goes stale, then lost; the others stop and the run pauses', { skip: only && only !== 'watchdog', timeout: 60000 }, async () => {
  const f = await fleet('watchdog');
  try {
    const id = await dispatch(f.station, { scenario: 'paper_json' });
    await until(async () => (await api(f.station, 'GET', `/runs/${id}`)).body.status === 'running', 10000, 'running');
    await sleep(2000);  // moving
    const killed = Date.now();
    await stop(f.emus.agv3.proc, 'SIGKILL');
    const paused = await until(async () => {
      const r = (await api(f.station, 'GET', `/runs/${id}`)).body;
      return r.paused && r;
    }, 8000, 'the run to pause');
    const pausedAfter = Date.now() - killed;
    assert.ok(pausedAfter >= 1900, `paused ${pausedAfter} ms after the kill (lost after 2 s)`);
    assert.equal(paused.status, 'running');
    // Events reach the store through the batched writer (<= 250 ms behind).
    const evs = await until(async () => {
      const e = await events(f.station, id);
      return e.some((x) => x.kind === 'paused') && e;
    }, 3000, 'the paused event in the store');
    const kinds = evs.filter((e) => e.vehicle_id === 'agv3' || e.kind === 'paused').map((e) => e.kind);
    const stale = kinds.indexOf('link_stale'), lost = kinds.indexOf('link_lost'), pause = kinds.indexOf('paused');
    assert.ok(stale >= 0 && lost > stale && pause >= lost, `events in order stale, lost, paused: ${kinds}`);
    const veh = (await api(f.station, 'GET', '/vehicles')).body.vehicles;
    assert.equal(veh.find((v) => v.id === 'agv3').link.state, 'lost');
    // Resumption refused while agv3 is lost.
    const refused = await api(f.station, 'POST', `/runs/${id}/resumption`, {});
    assert.equal(refused.status, 409);
    assert.match(JSON.stringify(refused.body), /agv3/);
    // The others were told to stop and do not move any more.
    await sleep(1000);
    const before = (await api(f.station, 'GET', '/vehicles')).body.vehicles;
    await sleep(1000);
    const after = (await api(f.station, 'GET', '/vehicles')).body.vehicles;
    for (const k of ['agv1', 'agv2']) {
      const a = before.find((v) => v.id === k).measured.pose, b = after.find((v) => v.id === k).measured.pose;
      assert.ok(Math.hypot(a.x_m - b.x_m, a.y_m - b.y_m) < 0.01, `${k} stands still while paused`);
    }
    assert.equal((await api(f.station, 'POST', `/runs/${id}/cancellation`, {})).status, 202);
    const run = await untilTerminal(f.station, id, 10000);
    assert.equal(run.status, 'canceled');
    for (const k of ['agv1', 'agv2']) {
      assert.equal(await stop(f.emus[k].proc, 'SIGTERM'), 0);
      const r = f.emus[k].report().vehicles[0];
      assert.ok(r.stops_received >= 10, `${k} got ${r.stops_received} stop commands (>= 10 Hz while paused)`);
    }
  } finally {
    await teardown(f);
  }
});
