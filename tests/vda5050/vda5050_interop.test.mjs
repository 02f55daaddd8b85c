// VDA 5050 against an implementation that is not ours, over a real broker (tests/vda5050/broker.mjs):
// npm vda-5050-lib's AgvController + VirtualAgvAdapter as a vehicle and its MasterController as a
// site. What the library publishes must parse with our parsers (the test-only vda5050_tool);
// every message we write must validate against vda-5050-cli's 2.0 JSON schemas; the vehicle
// must take our order, our instant actions and our rolling order with its stitched update; and the library's departures from 2.0 that
// docs/vda5050.md lists (instantActions key, QoS of connection) are checked, so the day the
// library changes, this test says so.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawnSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { createRequire } from 'node:module';
import { startBroker } from './broker.mjs';

const require = createRequire(import.meta.url);
let lib, mqtt, Ajv;
try {
  lib = require('vda-5050-lib');
  mqtt = require('mqtt');
  Ajv = require('ajv');
} catch (e) {
  throw new Error(`vda-5050-lib / ajv are not installed (run npm ci in the repository root): ${e.message}`);
}
const { AgvController, VirtualAgvAdapter, MasterController, BlockingType } = lib;
const TOOL = process.env.AGV_VDA5050_TOOL;
assert.ok(TOOL, 'AGV_VDA5050_TOOL must name the vda5050_tool executable');
const ROOT = path.resolve(path.dirname(new URL(import.meta.url).pathname), '../..');
const SEEDS = path.join(ROOT, 'fuzz/corpus/vda5050');
const SCHEMAS = path.join(ROOT, 'node_modules/vda-5050-cli/schema/v2.0');
const ISO8601 = /^\d{4}-\d{2}-\d{2}T\d{2}:\d{2}:\d{2}\.\d{3}Z$/;

// The 2.0 schemas of vda-5050-cli, by topic.
const ajv = new (Ajv.default ?? Ajv)({ strict: false, allErrors: true, logger: false });
for (const f of fs.readdirSync(SCHEMAS)) ajv.addSchema(JSON.parse(fs.readFileSync(path.join(SCHEMAS, f), 'utf8')));
const SCHEMA_OF = { order: 'order', instantActions: 'instant-actions', state: 'state', visualization: 'visualization',
  connection: 'connection', factsheet: 'factsheet' };
function schemaErrors(topic, message) {
  const v = ajv.getSchema(`http://vda-5050-schema.org/v2.0/${SCHEMA_OF[topic]}.schema.json`);
  assert.ok(v, `no schema for ${topic}`);
  return v(message) ? null : v.errors;
}

// Our tool: one JSON request per line, one answer per line.
function tool(requests) {
  const r = spawnSync(TOOL, { input: requests.map((q) => JSON.stringify(q)).join('\n') + '\n', encoding: 'utf8' });
  assert.equal(r.status, 0, r.stderr);
  const lines = r.stdout.trim().split('\n').map((l) => JSON.parse(l));
  assert.equal(lines.length, requests.length);
  return lines;
}

const wait = (ms) => new Promise((r) => setTimeout(r, ms));
async function until(pred, what, ms = 10000) {
  const deadline = Date.now() + ms;
  while (!pred()) {
    if (Date.now() > deadline) throw new Error(`timed out waiting for ${what}`);
    await wait(20);
  }
}

const AGV = { manufacturer: 'agv-station-test', serialNumber: 'virtual_1' };
const CLIENT = (url) => ({ interfaceName: 'uagv', transport: { brokerUrl: url }, vdaVersion: '2.0.0' });
let broker, vehicle, spy;
const seen = [];  // every message on uagv/v2/#: topic, subtopic, payload, qos, retain

before(async () => {
  broker = await startBroker();
  spy = mqtt.connect(broker.url, { clientId: 'spy' });
  await new Promise((resolve, reject) => { spy.once('connect', resolve); spy.once('error', reject); });
  spy.on('message', (topic, payload, packet) => {
    seen.push({ topic, subtopic: topic.split('/')[4], payload: payload.toString(), qos: packet.qos, retain: packet.retain });
  });
  await new Promise((resolve, reject) => spy.subscribe('uagv/v2/#', { qos: 1 }, (e) => (e ? reject(e) : resolve())));
  vehicle = new AgvController(AGV, CLIENT(broker.url),
    { agvAdapterType: VirtualAgvAdapter, publishVisualizationInterval: 100 },
    { initialPosition: { mapId: 'world', x: 0, y: 0, theta: 0, lastNodeId: 'start' }, timeLapse: 10 });
  await vehicle.start();
});

after(async () => {
  if (vehicle) await vehicle.stop();
  if (spy) await new Promise((r) => spy.end(true, {}, r));
  if (broker) await broker.close();
});

test('our seeds and what we write are valid VDA 5050 2.0; the 1.1 key is not', () => {
  for (const f of fs.readdirSync(SEEDS)) {
    const message = JSON.parse(fs.readFileSync(path.join(SEEDS, f), 'utf8'));
    const topic = f === 'instant_actions_1_1.json' ? 'instantActions'
      : f.replace('.json', '').replace('instant_actions', 'instantActions');
    const errors = schemaErrors(topic, message);
    if (f === 'instant_actions_1_1.json') assert.ok(errors, 'the 1.1 key instantActions must fail the 2.0 schema');
    else assert.equal(errors, null, `${f}: ${JSON.stringify(errors)}`);
  }
  const written = tool([
    { write: 'instantActions', ...AGV, actions: [{ actionType: 'stopPause', actionId: 'p1', blockingType: 'HARD' }] },
    { write: 'instantActions', ...AGV, actions: [{ actionType: 'startPause', actionId: 'p2', blockingType: 'HARD' }] },
    { write: 'order', ...AGV, order: JSON.parse(fs.readFileSync(path.join(SEEDS, 'order.json'), 'utf8')) },
  ]);
  for (const w of written) {
    assert.ok(w.ok, JSON.stringify(w));
    const subtopic = w.topic.split('/')[4];
    const message = JSON.parse(w.payload);
    assert.equal(schemaErrors(subtopic, message), null, `${w.topic}: ${w.payload}`);
    assert.match(message.timestamp, ISO8601);
    assert.equal(message.version, '2.0.0');
    assert.equal(w.qos, 0);
    assert.equal(w.retain, false);
  }
  assert.equal(written[0].topic, 'uagv/v2/agv-station-test/virtual_1/instantActions');
  assert.deepEqual(written.map((w) => JSON.parse(w.payload).headerId), [0, 1, 0]);  // per topic
  assert.ok('actions' in JSON.parse(written[0].payload));
});

test('vda-5050-lib as vehicle and site: every message parses with ours; its departures hold', async () => {
  const site = new MasterController(CLIENT(broker.url), {});
  await site.start();
  let processed = false;
  await site.assignOrder(AGV, {
    orderId: 'lib-order-1', orderUpdateId: 0,
    nodes: [
      { nodeId: 'start', sequenceId: 0, released: true, nodePosition: { x: 0, y: 0, mapId: 'world' }, actions: [] },
      { nodeId: 'n1', sequenceId: 2, released: true, nodePosition: { x: 1, y: 0, mapId: 'world' }, actions: [] },
    ],
    edges: [{ edgeId: 'e1', sequenceId: 1, released: true, startNodeId: 'start', endNodeId: 'n1', actions: [] }],
  }, { onOrderProcessed: () => { processed = true; } });
  await until(() => processed, 'the library vehicle to finish the library order');
  await site.initiateInstantActions(AGV, {
    instantActions: [{ actionId: 'lib-pause', actionType: 'startPause', blockingType: BlockingType.Hard }],
  }, { onActionStateChanged: () => {}, onActionError: () => {} });
  await until(() => seen.some((m) => m.subtopic === 'instantActions'), 'the library instantActions');
  await until(() => seen.some((m) => m.subtopic === 'state' && JSON.parse(m.payload).paused === true), 'paused state');
  await site.initiateInstantActions(AGV, {
    instantActions: [{ actionId: 'lib-resume', actionType: 'stopPause', blockingType: BlockingType.Hard }],
  }, { onActionStateChanged: () => {}, onActionError: () => {} });
  await until(() => { const s = seen.filter((m) => m.subtopic === 'state').at(-1); return JSON.parse(s.payload).paused === false; },
    'the library vehicle to resume');
  await site.stop();

  const topics = new Set(seen.map((m) => m.subtopic));
  for (const t of ['order', 'instantActions', 'state', 'visualization', 'connection']) assert.ok(topics.has(t), `no ${t} seen`);
  const answers = tool(seen.map((m) => ({ parse: m.subtopic, payload: m.payload })));
  answers.forEach((a, i) => assert.ok(a.ok, `${seen[i].topic} ${seen[i].payload}: ${JSON.stringify(a)}`));
  const state = answers.filter((a, i) => seen[i].subtopic === 'state').at(-1).message;
  assert.equal(state.lastNodeId, 'n1');
  assert.equal(state.agvPosition.mapId, 'world');

  // Departures (docs/vda5050.md "Readings"): the library's instantActions use the 1.1 key, and
  // its connection arrives at QoS 0 although we subscribed with QoS 1 (so it published at QoS 0).
  const ia = JSON.parse(seen.find((m) => m.subtopic === 'instantActions').payload);
  assert.ok('instantActions' in ia && !('actions' in ia), 'vda-5050-lib now sends actions: update docs/vda5050.md');
  const connection = seen.find((m) => m.subtopic === 'connection');
  assert.equal(connection.qos, 0, 'vda-5050-lib now publishes connection at QoS 1: update docs/vda5050.md');
});

test('the library vehicle takes our order, and our instantActions once the test side conforms', async () => {
  const before = seen.length;
  const [order, pause] = tool([
    { write: 'order', ...AGV, order: {
      orderId: 'station-order-1', orderUpdateId: 0,
      nodes: [
        { nodeId: 'n1', sequenceId: 0, released: true, nodePosition: { x: 1, y: 0, mapId: 'world' }, actions: [] },
        { nodeId: 'n2', sequenceId: 2, released: true, nodePosition: { x: 1, y: 1, mapId: 'world' }, actions: [] },
      ],
      edges: [{ edgeId: 'e12', sequenceId: 1, released: true, startNodeId: 'n1', endNodeId: 'n2', actions: [] }],
    } },
    { write: 'instantActions', ...AGV, actions: [{ actionType: 'startPause', actionId: 'station-pause', blockingType: 'HARD' }] },
  ]);
  assert.ok(order.ok && pause.ok);
  spy.publish(order.topic, order.payload, { qos: order.qos, retain: order.retain });
  const states = () => seen.slice(before).filter((m) => m.subtopic === 'state').map((m) => JSON.parse(m.payload));
  await until(() => states().some((s) => s.orderId === 'station-order-1' && s.lastNodeId === 'n2' && !s.driving),
    'the library vehicle to finish our order');
  assert.ok(!states().some((s) => s.errors.length > 0), JSON.stringify(states().at(-1).errors));

  // Our 2.0 instantActions ("actions") as they are: the library drops them (its validator wants
  // the 1.1 key), so the test side rewrites them to that key.
  spy.publish(pause.topic, pause.payload, { qos: pause.qos });
  await wait(500);
  assert.ok(!states().some((s) => s.paused === true), 'vda-5050-lib now takes "actions": update docs/vda5050.md');
  const ours = JSON.parse(pause.payload);
  const conformed = { ...ours, instantActions: ours.actions };
  delete conformed.actions;
  spy.publish(pause.topic, JSON.stringify(conformed), { qos: pause.qos });
  await until(() => states().some((s) => s.paused === true), 'the library vehicle to pause on our startPause');
  const acted = states().at(-1).actionStates.find((a) => a.actionId === 'station-pause');
  assert.ok(acted, 'our action is in the vehicle\'s actionStates');

  const [resume] = tool([{ write: 'instantActions', ...AGV,
    actions: [{ actionType: 'stopPause', actionId: 'station-resume', blockingType: 'HARD' }] }]);
  const r = JSON.parse(resume.payload);
  spy.publish(resume.topic, JSON.stringify({ ...r, instantActions: r.actions, actions: undefined }), { qos: 0 });
  await until(() => states().at(-1).paused === false, 'the library vehicle to resume on our stopPause');
});

test('the library vehicle drives a rolling order of ours: the order, then an update stitched on its base', async () => {
  const before = seen.length;
  const [rolling] = tool([{ write: 'rolling', ...AGV, orderId: 'rolling-1', mapId: 'world',
    points: [[1, 1], [2, 1], [2, 2], [3, 2]], releases: [2, 4] }]);
  assert.ok(rolling.ok, JSON.stringify(rolling));
  assert.equal(rolling.messages.length, 2);
  const [order, update] = rolling.messages.map((m) => JSON.parse(m.payload));
  for (const m of [order, update]) assert.equal(schemaErrors('order', m), null, JSON.stringify(m));
  assert.deepEqual([order.orderUpdateId, update.orderUpdateId], [0, 1]);
  assert.deepEqual([order.headerId + 1], [update.headerId]);
  assert.deepEqual(update.nodes[0], order.nodes[1]);  // the stitching node, resent unchanged
  const states = () => seen.slice(before).filter((m) => m.subtopic === 'state').map((m) => JSON.parse(m.payload));

  spy.publish(rolling.messages[0].topic, rolling.messages[0].payload, { qos: 0 });
  await until(() => states().some((s) => s.orderId === 'rolling-1' && s.lastNodeId === 'rolling-1-n1' && !s.driving),
    'the vehicle to stop at the end of the base');
  spy.publish(rolling.messages[1].topic, rolling.messages[1].payload, { qos: 0 });
  await until(() => states().some((s) => s.orderUpdateId === 1 && s.lastNodeId === 'rolling-1-n3' && !s.driving),
    'the vehicle to drive the update to its end');
  const last = states().at(-1);
  assert.deepEqual(last.errors, []);
  assert.equal(last.lastNodeSequenceId, 6);
  assert.ok(Math.hypot(last.agvPosition.x - 3, last.agvPosition.y - 2) < 0.5, JSON.stringify(last.agvPosition));
});
