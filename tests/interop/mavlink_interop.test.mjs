// Independent cross-check of our MAVLink codec against node-mavlink (pinned in package.json):
// node-mavlink decodes frames our encoder produced (via the test-only tests/interop tool) with
// identical field values, and our parser decodes frames node-mavlink serialized. Floats are
// chosen as exact float32 values (Math.fround) so equality is exact; null in the tool's JSON
// stands for NaN.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { spawnSync } from 'node:child_process';
import { Readable } from 'node:stream';

let nm;
try {
  nm = await import('node-mavlink');
} catch (e) {
  throw new Error(`node-mavlink is not installed (run npm ci in the repository root): ${e.message}`);
}
const { MavLinkPacketSplitter, MavLinkPacketParser, MavLinkProtocolV2, MavLinkProtocolV1, MavLinkPacketSignature,
  minimal, common } = nm;
const TOOL = process.env.AGV_MAVLINK_TOOL;
assert.ok(TOOL, 'AGV_MAVLINK_TOOL must name the mavlink_interop_tool executable');

const REGISTRY = { ...minimal.REGISTRY, ...common.REGISTRY };
const f = Math.fround;

// Our tool: one JSON request per line, one answer per line.
function tool(requests) {
  const r = spawnSync(TOOL, { input: requests.map((q) => JSON.stringify(q)).join('\n') + '\n', encoding: 'utf8' });
  assert.equal(r.status, 0, r.stderr);
  const lines = r.stdout.trim().split('\n').map((l) => JSON.parse(l));
  assert.equal(lines.length, requests.length);
  for (const l of lines) assert.ok(!l.error, l.error);
  return lines;
}

// node-mavlink's stream pipeline over one buffer: every packet, decoded with its class.
async function nodeDecode(buf) {
  const packets = [];
  const reader = Readable.from([buf]).pipe(new MavLinkPacketSplitter()).pipe(new MavLinkPacketParser());
  for await (const p of reader) {
    const clazz = REGISTRY[p.header.msgid];
    packets.push({ header: p.header, signature: p.signature, data: clazz ? p.protocol.data(p.payload, clazz) : null, clazz });
  }
  return packets;
}

const nan = Number.NaN;
const cov = (first) => [first, ...Array.from({ length: 20 }, (_, i) => f(0.01 * (i + 1)))];

// The messages, as node-mavlink class + fields (node names; COMMAND_LONG's params are
// node-mavlink's raw _param1.._param7) and our tool's name.
const CASES = [
  { msg: 'heartbeat', clazz: minimal.Heartbeat, sysid: 255, compid: 190,
    fields: { customMode: 15, type: 6, autopilot: 8, baseMode: 129, systemStatus: 4, mavlinkVersion: 3 } },
  { msg: 'command_long', clazz: common.CommandLong, sysid: 255, compid: 190,
    fields: { _param1: 1, _param2: 15, _param3: 0, _param4: 0, _param5: f(-0.1), _param6: 0, _param7: f(1e-3),
      command: 176, targetSystem: 1, targetComponent: 1, confirmation: 2 } },
  { msg: 'set_position_target_local_ned', clazz: common.SetPositionTargetLocalNed, sysid: 255, compid: 190,
    fields: { timeBootMs: 1000, x: 0, y: 0, z: 0, vx: 0.5, vy: 0, vz: 0, afx: 0, afy: 0, afz: 0, yaw: 0,
      yawRate: f(-0.2), typeMask: 1511, targetSystem: 1, targetComponent: 1, coordinateFrame: 8 } },
  { msg: 'local_position_ned', clazz: common.LocalPositionNed, sysid: 1, compid: 1,
    fields: { timeBootMs: 123456, x: 1.5, y: -2.25, z: 0, vx: 0.5, vy: f(-0.3), vz: 0 } },
  { msg: 'attitude', clazz: common.Attitude, sysid: 1, compid: 1,
    fields: { timeBootMs: 4242, roll: f(0.01), pitch: f(-0.02), yaw: f(Math.PI / 4), rollspeed: 0, pitchspeed: 0,
      yawspeed: f(0.3) } },
  { msg: 'odometry', clazz: common.Odometry, sysid: 1, compid: 1,
    fields: { timeUsec: '1234567890123', x: f(5.1), y: f(-6.2), z: 0,
      q: [f(Math.cos(3 * Math.PI / 8)), 0, 0, f(Math.sin(3 * Math.PI / 8))],
      vx: f(0.4), vy: 0, vz: 0, rollspeed: 0, pitchspeed: 0, yawspeed: f(-0.2),
      poseCovariance: cov(nan), velocityCovariance: cov(f(0.5)), frameId: 1, childFrameId: 12,
      resetCounter: 3, estimatorType: 6, quality: -1 } },
  // Mission protocol (upload): every field non-zero where it can be, extensions included
  // (mission_type 0 = mission is what we send; other types check the extension byte).
  { msg: 'mission_count', clazz: common.MissionCount, sysid: 255, compid: 190,
    fields: { count: 302, targetSystem: 7, targetComponent: 1, missionType: 2, opaqueId: 0xDEADBEEF } },
  { msg: 'mission_request_int', clazz: common.MissionRequestInt, sysid: 7, compid: 1,
    fields: { seq: 301, targetSystem: 255, targetComponent: 190, missionType: 1 } },
  { msg: 'mission_request', clazz: common.MissionRequest, sysid: 7, compid: 1,
    fields: { seq: 65535, targetSystem: 255, targetComponent: 190, missionType: 0 } },
  { msg: 'mission_item_int', clazz: common.MissionItemInt, sysid: 255, compid: 190,
    fields: { param1: 1, param2: f(0.6), param3: -1, param4: f(-12.5), x: -2147483647, y: 2147483647, z: f(-0.25),
      seq: 300, command: 16, targetSystem: 7, targetComponent: 1, frame: 1, current: 1, autocontinue: 1,
      missionType: 2 } },
  { msg: 'mission_ack', clazz: common.MissionAck, sysid: 7, compid: 1,
    fields: { targetSystem: 255, targetComponent: 190, type: 13, missionType: 1, opaqueId: 0x01020304 } },
  { msg: 'mission_current', clazz: common.MissionCurrent, sysid: 7, compid: 1,
    fields: { seq: 4, total: 9, missionState: 3, missionMode: 1, missionId: 11, fenceId: 12, rallyPointsId: 13 } },
  { msg: 'mission_item_reached', clazz: common.MissionItemReached, sysid: 7, compid: 1, fields: { seq: 1234 } },
  // EKF origin (global mission items are placed from it): negative lat/alt, the time extension set.
  { msg: 'set_gps_global_origin', clazz: common.SetGpsGlobalOrigin, sysid: 255, compid: 190,
    fields: { latitude: -353632610, longitude: 1491652300, altitude: -584000, targetSystem: 7,
      timeUsec: '1700000000123456' } },
  { msg: 'gps_global_origin', clazz: common.GpsGlobalOrigin, sysid: 7, compid: 1,
    fields: { latitude: 899999999, longitude: -1799999999, altitude: 2147483647, timeUsec: '18446744073709551615' } },
];

function sameValue(actual, expected, where) {
  if (Array.isArray(expected)) {
    assert.equal(actual.length, expected.length, where);
    expected.forEach((e, i) => sameValue(actual[i], e, `${where}[${i}]`));
  } else if (typeof expected === 'number' && Number.isNaN(expected)) {
    assert.ok(actual === null || Number.isNaN(actual), `${where}: expected NaN, got ${actual}`);
  } else if (typeof actual === 'bigint') {
    assert.equal(actual.toString(), String(expected), where);
  } else {
    assert.equal(actual === null ? nan : actual, expected, where);
  }
}

test('node-mavlink decodes our frames with identical fields', async () => {
  const encoded = tool(CASES.map((c, i) => ({ op: 'encode', msg: c.msg, sysid: c.sysid, compid: c.compid, seq: i,
    fields: c.fields })));
  // All in one datagram: the splitter must find each.
  const buf = Buffer.concat(encoded.map((e) => Buffer.from(e.hex, 'hex')));
  const packets = await nodeDecode(buf);
  assert.equal(packets.length, CASES.length);
  CASES.forEach((c, i) => {
    const p = packets[i];
    assert.equal(p.header.msgid, c.clazz.MSG_ID, c.msg);
    assert.equal(p.header.sysid, c.sysid);
    assert.equal(p.header.compid, c.compid);
    assert.equal(p.header.seq, i);
    assert.ok(p.data instanceof c.clazz, c.msg);
    for (const [k, v] of Object.entries(c.fields)) sameValue(p.data[k], v, `${c.msg}.${k}`);
  });
});

test('our parser decodes node-mavlink frames (v2 truncated, v1) with identical fields', () => {
  const requests = [];
  const expected = [];
  CASES.forEach((c, i) => {
    const m = new c.clazz();
    for (const [k, v] of Object.entries(c.fields)) m[k] = k === 'timeUsec' ? BigInt(v) : v;
    const v2 = new MavLinkProtocolV2(c.sysid, c.compid).serialize(m, i);
    requests.push({ op: 'decode', hex: v2.toString('hex') });
    expected.push({ c, seq: i, v1: false });
    if (c.clazz.MSG_ID <= 255) {
      const v1 = new MavLinkProtocolV1(c.sysid, c.compid).serialize(m, 100 + i);
      requests.push({ op: 'decode', hex: v1.toString('hex') });
      expected.push({ c, seq: 100 + i, v1: true });
    }
  });
  // COMMAND_ACK from node-mavlink truncates to len 2 < MIN_LEN 3 (MAVLink 2 trims trailing zero bytes of the payload; docs/mavlink.md).
  const ack = new common.CommandAck();
  ack.command = 400;
  ack.result = 0;
  const ackBytes = new MavLinkProtocolV2(1, 1).serialize(ack, 7);
  assert.equal(ackBytes[1], 2);
  requests.push({ op: 'decode', hex: ackBytes.toString('hex') });
  const answers = tool(requests);
  expected.forEach((e, i) => {
    const a = answers[i];
    assert.equal(a.stats.crc_errors, 0, e.c.msg);
    assert.equal(a.stats.garbage_bytes, 0, e.c.msg);
    assert.equal(a.frames.length, 1, `${e.c.msg} v1=${e.v1}`);
    const fr = a.frames[0];
    assert.equal(fr.msg, e.c.msg);
    assert.equal(fr.sysid, e.c.sysid);
    assert.equal(fr.compid, e.c.compid);
    assert.equal(fr.seq, e.seq);
    assert.equal(fr.v1, e.v1);
    for (const [k, v] of Object.entries(e.c.fields)) sameValue(fr.fields[k], v, `${e.c.msg}.${k} (v1=${e.v1})`);
  });
  const a = answers[answers.length - 1].frames;
  assert.equal(a.length, 1);
  assert.equal(a[0].len, 2);
  assert.deepEqual([a[0].fields.command, a[0].fields.result], [400, 0]);
});

test('MAVLink 2 signing agrees both ways (node-mavlink key = SHA-256 of the passphrase)', async () => {
  const passphrase = 'fleet secret';
  const key = MavLinkPacketSignature.key(passphrase);
  // Ours signed → node-mavlink verifies with the key and reads the link id and timestamp.
  const [ours] = tool([{ op: 'encode', msg: 'heartbeat', sysid: 255, compid: 190, seq: 3,
    fields: CASES[0].fields, sign: { passphrase, link_id: 2, timestamp: 987654321 } }]);
  const [p] = await nodeDecode(Buffer.from(ours.hex, 'hex'));
  assert.ok(p.signature, 'node-mavlink sees a signature');
  assert.equal(p.signature.linkId, 2);
  assert.equal(p.signature.timestamp, 987654321);
  assert.ok(p.signature.matches(key), 'signature verifies in node-mavlink');
  assert.ok(!p.signature.matches(MavLinkPacketSignature.key('guess')));
  // node-mavlink signed → ours verifies with the passphrase, refuses a wrong one, skips without.
  const m = new common.LocalPositionNed();
  Object.assign(m, CASES[3].fields);
  const proto = new MavLinkProtocolV2(1, 1, MavLinkProtocolV2.IFLAG_SIGNED);
  const signed = proto.sign(proto.serialize(m, 9), 5, key, Date.parse('2026-01-01T00:00:00Z'));
  const hex = signed.toString('hex');
  const [good, bad, none] = tool([{ op: 'decode', hex, passphrase }, { op: 'decode', hex, passphrase: 'guess' },
    { op: 'decode', hex }]);
  assert.equal(good.stats.signed_ok, 1);
  assert.equal(good.frames.length, 1);
  for (const [k, v] of Object.entries(CASES[3].fields)) sameValue(good.frames[0].fields[k], v, `signed.${k}`);
  assert.equal(bad.frames.length, 0);
  assert.equal(bad.stats.bad_signatures, 1);
  assert.equal(none.frames.length, 0);
  assert.equal(none.stats.signed_skipped, 1);
});

test('mission upload exchange: node-mavlink plays the vehicle for our frames and back', async () => {
  // Our station's frames as MavlinkSource builds them (MISSION_COUNT, then the items of
  // global_waypoint_mission: lat/lon 1e-7 deg, GLOBAL_RELATIVE_ALT_INT) are read by node-mavlink; node-mavlink's MISSION_REQUEST_INT and
  // MISSION_ACK (truncated to len 2 when accepted) are read by us.
  const [count, item] = tool([
    { op: 'encode', msg: 'mission_count', sysid: 255, compid: 190, seq: 1, fields: { count: 3, targetSystem: 1, targetComponent: 1 } },
    { op: 'encode', msg: 'mission_item_int', sysid: 255, compid: 190, seq: 2,
      fields: { x: -353632251, y: 1491652630, seq: 2, command: 16, targetSystem: 1, targetComponent: 1, frame: 6, autocontinue: 1 } },
  ]);
  const [c, it] = await nodeDecode(Buffer.concat([Buffer.from(count.hex, 'hex'), Buffer.from(item.hex, 'hex')]));
  assert.equal(c.header.payloadLength, 4, 'mission_type 0 and opaque_id 0 truncated');
  assert.equal(c.data.count, 3);
  assert.equal(c.data.missionType, 0);
  assert.equal(it.data.x, -353632251);  // (3 E, 4 N) from the emulator's default origin (CMAC)
  assert.equal(it.data.y, 1491652630);
  assert.equal(it.data.frame, common.MavFrame.GLOBAL_RELATIVE_ALT_INT);
  assert.equal(it.data.command, common.MavCmd.NAV_WAYPOINT);
  const rq = new common.MissionRequestInt();
  Object.assign(rq, { seq: 2, targetSystem: 255, targetComponent: 190, missionType: 0 });
  const ack = new common.MissionAck();
  Object.assign(ack, { targetSystem: 255, targetComponent: 190, type: common.MavMissionResult.ACCEPTED, missionType: 0 });
  const proto = new MavLinkProtocolV2(1, 1);
  const bytes = Buffer.concat([proto.serialize(rq, 5), proto.serialize(ack, 6)]);
  const [ours] = tool([{ op: 'decode', hex: bytes.toString('hex') }]);
  assert.equal(ours.stats.crc_errors, 0);
  assert.deepEqual(ours.frames.map((x) => [x.msg, x.len]), [['mission_request_int', 4], ['mission_ack', 2]]);
  assert.equal(ours.frames[0].fields.seq, 2);
  assert.equal(ours.frames[1].fields.type, 0);
  assert.equal(ours.frames[1].fields.targetComponent, 190);
});

test('fence upload: node-mavlink reads our fence items and serializes the same bytes', async () => {
  // FenceUpload's MISSION_COUNT and items (a square keep-out, a slow zone that is no fence, a
  // keep-out circle) from the emulator's default origin (CMAC); node-mavlink names the ids.
  const [{ frames }] = tool([{ op: 'fence', origin: [-353632610, 1491652300, 584000],
    zones: [{ polygon: [[2, 1], [4, 1], [4, 3], [2, 3]] }, { polygon: [[0, 0], [1, 0], [0, 1]], slow: true },
      { circle: [-5, 7, 1.5] }] }]);
  assert.equal(frames.length, 6);
  const packets = await nodeDecode(Buffer.from(frames.join(''), 'hex'));
  assert.equal(packets.length, 6);
  const [count, ...items] = packets;
  assert.equal(count.header.msgid, common.MissionCount.MSG_ID);
  assert.equal(count.data.count, 5);
  assert.equal(count.data.missionType, common.MavMissionType.FENCE);
  items.forEach((it, i) => {
    assert.equal(it.header.msgid, common.MissionItemInt.MSG_ID);
    assert.equal(it.data.seq, i);
    assert.equal(it.data.missionType, common.MavMissionType.FENCE);
    assert.equal(it.data.frame, common.MavFrame.GLOBAL);
    assert.equal(it.data.command, i < 4 ? common.MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION
      : common.MavCmd.NAV_FENCE_CIRCLE_EXCLUSION);
    assert.equal(it.data.param1, i < 4 ? 4 : 1.5);  // vertex count; radius in metres
    assert.equal(it.data.targetSystem, 1);
  });
  // (2 E, 1 N) and (4 E, 1 N): the same latitude, further east a larger longitude.
  assert.equal(items[0].data.x, items[1].data.x);
  assert.ok(items[1].data.y > items[0].data.y);
  // Byte for byte: node-mavlink serializes the decoded messages (same sysid/compid/seq) to ours.
  const proto = new MavLinkProtocolV2(255, 190);
  packets.forEach((p, i) => {
    const m = new p.clazz();
    Object.assign(m, p.data);
    assert.equal(proto.serialize(m, p.header.seq).toString('hex'), frames[i], `frame ${i}`);
  });
});
