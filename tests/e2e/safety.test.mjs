// End to end over loopback UDP: relay mode forwards states along the topology's edges
// only; a vehicle that goes silent is stale after 0.5 s and lost after 2 s, the others are told to
// stop and the run pauses until the operator resumes (refused while lost) or cancels.
// relay_mavlink: the same with MAVLink rovers: the leader's mission goes up with the MAVLink
// mission protocol and the leader drives it in AUTO.
// alarms: the lost vehicle's alarm blocks the resumption until acknowledged, and stop-all pauses
// every run with a stop_all alarm of its own.
// E2E_CASE=relay|relay_mavlink|watchdog|alarms selects one case (one CTest test each).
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

test('relay_mavlink: the MAVLink leader gets the route by mission upload and drives it in AUTO', { skip: only && only !== 'relay_mavlink', timeout: 60000 }, async () => {
  const dir = tmpdir('agv-e2e-relay-mavlink-');
  const station = await startStation({ scenario: 'paper_mavlink.json', dir });
  const doc = (await api(station, 'GET', '/scenarios/paper_mavlink')).body;
  const sc = doc.scenario ?? doc;
  const vs = sc.vehicles;
  const emus = Object.fromEntries(vs.map((v) =>
    [v.id, startVehicle({ protocol: 'mavlink', ids: [v.id], poses: [v.pose], dir, port: station.mavlinkPort })]));
  try {
    await untilHeard(station, vs.map((v) => v.id));
    const id = await dispatch(station, {
      scenario: 'paper_mavlink', mode: 'relay',
      topology: { adjacency: [[0, 0, 0], [1, 0, 0], [0, 1, 0]] },  // agv1 -> agv2 -> agv3
    });
    // ArduPilot: home placeholder + DO_CHANGE_SPEED + one item per waypoint.
    const n = sc.mission.waypoints.length + 2;
    const veh = await until(async () => {
      const v = (await api(station, 'GET', '/vehicles')).body.vehicles;
      const d = v.find((x) => x.id === 'agv1')?.detail ?? '';
      return d.startsWith('AUTO') && d.includes('DO_SET_MODE(AUTO) accepted') && v;  // mode of its next HEARTBEAT
    }, 15000, 'the leader\'s mission upload and AUTO');
    const leader = veh.find((x) => x.id === 'agv1');
    assert.match(leader.detail, new RegExp(`^AUTO armed; mission uploaded \\(${n} items\\), DO_SET_MODE\\(AUTO\\) accepted$`), leader.detail);
    for (const f of ['agv2', 'agv3'])
      assert.match(veh.find((x) => x.id === f).detail, /formation offset must be configured on the vehicle/);
    const x0 = leader.measured.pose.x_m;
    await sleep(3000);
    const x1 = (await api(station, 'GET', '/vehicles')).body.vehicles.find((x) => x.id === 'agv1').measured.pose.x_m;
    assert.ok(x1 - x0 > 1.0, `the leader drives its mission in AUTO: x ${x0} -> ${x1}`);
    assert.equal((await api(station, 'POST', `/runs/${id}/cancellation`, {})).status, 202);
    assert.equal((await untilTerminal(station, id, 10000)).status, 'canceled');
    // The end of the run stops every vehicle: the leader in AUTO is put in HOLD.
    await until(async () => (await api(station, 'GET', '/vehicles')).body.vehicles
      .find((x) => x.id === 'agv1').detail.startsWith('HOLD'), 5000, 'the leader in HOLD');
    for (const e of Object.values(emus)) assert.equal(await stop(e.proc, 'SIGTERM'), 0);
    const rep = Object.fromEntries(Object.entries(emus).map(([k, e]) => [k, e.report().vehicles[0]]));
    assert.equal(rep.agv1.missions_received, 1);
    assert.deepEqual(rep.agv1.mission_nacks_sent, {});
    assert.equal(rep.agv1.mission.items.length, n);
    assert.equal(rep.agv1.mission.speed_mps, Math.fround(sc.mission.speed_mps));
    // The upload is global (MAV_FRAME_GLOBAL_RELATIVE_ALT_INT from the emulator's EKF origin, learned
    // from its GPS_GLOBAL_ORIGIN): the emulator refuses LOCAL_NED items, as ArduPilot and PX4 do.
    assert.ok(rep.agv1.mission.items.every((it) => it.command !== 16 || it.frame === 6), 'global waypoint items');
    // The waypoints, back in ENU through the same flat-earth formulas, are the mission's within the
    // wire quantisation: 1e-7 deg = 1.11 cm, so at most half of it, 5.6 mm, per axis (was 5e-5 m
    // with the 0.1 mm local items).
    assert.equal(rep.agv1.mission.waypoints.length, sc.mission.waypoints.length);
    sc.mission.waypoints.forEach((w, i) => {
      const [x, y] = Array.isArray(w) ? w : [w.x, w.y];
      const got = rep.agv1.mission.waypoints[i];
      assert.ok(Math.abs(got.x - x) <= 0.0056 && Math.abs(got.y - y) <= 0.0056, `waypoint ${i}: ${JSON.stringify(got)} vs ${x},${y}`);
    });
    assert.equal(rep.agv1.final_mode, 'HOLD');
    for (const f of ['agv2', 'agv3']) assert.equal(rep[f].missions_received, 0, `${f} gets no upload`);
    // States along the chain only, under the senders' system ids.
    assert.deepEqual(Object.keys(rep.agv1.states_received), []);
    assert.deepEqual(Object.keys(rep.agv2.states_received), ['1']);
    assert.deepEqual(Object.keys(rep.agv3.states_received), ['2']);
  } finally {
    for (const e of Object.values(emus)) await stop(e.proc, 'SIGKILL');
    assert.equal(await stop(station.proc), 0, 'station exits 0 on SIGTERM');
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

test('alarms: a lost link raises an alarm, resume waits for its acknowledgement; stop-all pauses the run', { skip: only && only !== 'alarms', timeout: 60000 }, async () => {
  const f = await fleet('alarms');
  try {
    const id = await dispatch(f.station, { scenario: 'paper_json' });
    await until(async () => (await api(f.station, 'GET', `/runs/${id}`)).body.status === 'running', 10000, 'running');
    await sleep(1000);
    await stop(f.emus.agv3.proc, 'SIGKILL');
    await until(async () => (await api(f.station, 'GET', `/runs/${id}`)).body.paused, 8000, 'the run to pause');
    const lost = await until(async () => (await api(f.station, 'GET', '/alarms?state=open')).body.alarms
      .find((a) => a.kind === 'link_lost' && a.source.vehicle_id === 'agv3'), 3000, 'the link_lost alarm');
    assert.equal(lost.severity, 'critical');
    assert.equal(lost.source.run_id, id);
    assert.equal(lost.state, 'active');
    assert.equal((await api(f.station, 'POST', `/runs/${id}/resumption`, {})).status, 409, 'refused while lost');
    // agv3 comes back where it was: the link is ok, the alarm cleared but not acknowledged.
    const pose = (await api(f.station, 'GET', '/vehicles')).body.vehicles.find((v) => v.id === 'agv3').measured.pose;
    const dir = tmpdir('agv-e2e-alarms-agv3-');
    f.emus.agv3 = startVehicle({ protocol: 'json', ids: ['agv3'], poses: [[pose.x_m, pose.y_m, pose.theta_rad]], dir, port: f.station.jsonPort });
    await untilHeard(f.station, ['agv3']);
    await until(async () => (await api(f.station, 'GET', `/alarms/${lost.id}`)).body.state === 'cleared_unacknowledged', 3000, 'the alarm cleared');
    const refused = await api(f.station, 'POST', `/runs/${id}/resumption`, {});
    assert.equal(refused.status, 409);
    assert.deepEqual(refused.body.alarm_ids, [lost.id], JSON.stringify(refused.body));
    const ack = await api(f.station, 'POST', `/alarms/${lost.id}/acknowledgement`, {});
    assert.equal(ack.status, 200);
    assert.equal(ack.body.acknowledged_by, 'operator');
    assert.equal((await api(f.station, 'POST', `/alarms/${lost.id}/acknowledgement`, {})).status, 409, 'twice');
    assert.equal((await api(f.station, 'POST', `/runs/${id}/resumption`, {})).status, 202);
    await until(async () => !(await api(f.station, 'GET', `/runs/${id}`)).body.paused, 3000, 'resumed');
    // Stop-all: every vehicle stopped before the answer, the run paused with a stop_all alarm.
    const t0 = Date.now();
    const st = await api(f.station, 'POST', '/stop', {});
    const rtt = Date.now() - t0;
    assert.equal(st.status, 202);
    assert.deepEqual(st.body.runs, [id]);
    assert.equal(st.body.external_vehicles, 3);
    console.log(`stop-all: ${st.body.stop_ms} ms to the last stop command, ${rtt} ms round trip`);
    assert.equal((await api(f.station, 'GET', `/runs/${id}`)).body.paused, true);
    const sa = (await api(f.station, 'GET', `/alarms/${st.body.alarm_ids[0]}`)).body;
    assert.equal(sa.kind, 'stop_all');
    assert.equal(sa.severity, 'critical');
    assert.equal((await api(f.station, 'POST', `/runs/${id}/resumption`, {})).status, 409, 'until acknowledged');
    assert.equal((await api(f.station, 'POST', `/runs/${id}/cancellation`, {})).status, 202);
    assert.equal((await untilTerminal(f.station, id, 10000)).status, 'canceled');
  } finally {
    await teardown(f);
  }
});
