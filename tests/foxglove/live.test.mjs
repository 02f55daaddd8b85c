// The live Foxglove endpoint (`serve --foxglove`), spoken to by a client that is not ours (npm
// @foxglove/ws-protocol's FoxgloveClient over npm ws) and, beside it, by a raw WebSocket that
// checks what FoxgloveClient lets pass: it serves without the subprotocol and silently drops
// messageData of subscription ids it does not know, so the raw client asserts the negotiated
// subprotocol, the refusal without it, and that every messageData names one of its own
// subscriptions with the right count. Payloads validate (Ajv) against the advertised schemas.
import assert from 'node:assert/strict';
import { test } from 'node:test';

import wsProtocol from '@foxglove/ws-protocol';
import Ajv from 'ajv';
import WebSocket from 'ws';

import { api, dispatch, sleep, startStation, stop, tmpdir, until, untilTerminal } from '../e2e/lib.mjs';

const { FoxgloveClient } = wsProtocol;
const PROTOCOL = 'foxglove.websocket.v1';

async function foxglovePort(station) {
  return until(() => {
    const m = /Foxglove WebSocket ws:\/\/[\d.]+:(\d+)/.exec(station.log());
    return m && Number(m[1]);
  }, 10000, 'the Foxglove endpoint');
}

/// A FoxgloveClient that subscribes to every channel it is told of and validates every message.
function foxgloveClient(url) {
  const ajv = new Ajv({ strict: false });
  const state = { info: null, channels: new Map(), subs: new Map(), counts: new Map(), invalid: [], advertised: [], unadvertised: [] };
  const client = new FoxgloveClient({ ws: new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]) });
  client.on('serverInfo', (i) => { state.info = i; });
  client.on('advertise', (chs) => {
    for (const c of chs) {
      state.advertised.push(c);
      state.channels.set(c.id, { ...c, validate: ajv.compile(JSON.parse(c.schema)) });
      state.subs.set(client.subscribe(c.id), c.id);
    }
  });
  client.on('unadvertise', (ids) => { state.unadvertised.push(...ids); });
  state.tfTimes = [];
  client.on('message', ({ subscriptionId, data }) => {
    const ch = state.channels.get(state.subs.get(subscriptionId));
    if (ch.topic === '/tf') state.tfTimes.push(Date.now());
    const msg = JSON.parse(new TextDecoder().decode(data));
    if (!ch.validate(msg)) state.invalid.push({ topic: ch.topic, errors: ch.validate.errors });
    state.counts.set(ch.topic, (state.counts.get(ch.topic) ?? 0) + 1);
  });
  return { client, state };
}

/// A raw client: subscribes to every advertised channel itself and parses messageData frames.
function rawClient(url) {
  const ws = new WebSocket(url, [PROTOCOL]);
  const state = { protocol: null, subs: new Map(), frames: new Map(), unknown: 0, texts: [], nextSub: 100 };
  ws.on('open', () => { state.protocol = ws.protocol; });
  ws.on('message', (data, binary) => {
    if (!binary) {
      const m = JSON.parse(data.toString());
      state.texts.push(m);
      if (m.op === 'advertise') {
        const subscriptions = m.channels.map((c) => ({ id: state.nextSub++, channelId: c.id }));
        for (const s of subscriptions) state.subs.set(s.id, s.channelId);
        ws.send(JSON.stringify({ op: 'subscribe', subscriptions }));
      }
      return;
    }
    assert.equal(data[0], 0x01, 'messageData opcode');
    const sub = data.readUInt32LE(1);
    const t = data.readBigUInt64LE(5);
    if (!state.subs.has(sub)) ++state.unknown;
    state.frames.set(sub, (state.frames.get(sub) ?? 0) + 1);
    assert.ok(t > 1_600_000_000_000_000_000n, 'receive time in ns since 1970');
    JSON.parse(data.subarray(13).toString());
  });
  return { ws, state };
}

test('Foxglove clients see the channels, subscribe, decode valid messages, and see runs come and go', { timeout: 120000 }, async () => {
  const dir = tmpdir('agv-foxglove-');
  const station = await startStation({ scenario: 'paper.json', dir, extra: ['--foxglove', '127.0.0.1:0', '--speed', '10'] });
  try {
    const port = await foxglovePort(station);
    const url = `ws://127.0.0.1:${port}`;

    // Without the subprotocol: refused with a 400, not served.
    const refused = await new Promise((resolve) => {
      const ws = new WebSocket(url);
      ws.on('unexpected-response', (_req, res) => resolve(res.statusCode));
      ws.on('open', () => resolve('opened'));
      ws.on('error', () => {});
    });
    assert.equal(refused, 400);

    const fox = foxgloveClient(url);
    const raw = rawClient(url);
    // A client that subscribes to everything and then never reads: it must hold up nobody.
    const slow = rawClient(url);
    await until(() => fox.state.info && raw.state.protocol && slow.state.subs.size > 0, 10000, 'clients connected');
    slow.ws._socket.pause();
    assert.equal(raw.state.protocol, PROTOCOL, 'the subprotocol is negotiated');
    const health = (await api(station, 'GET', '/health')).body;
    assert.equal(fox.state.info.sessionId, health.session_id);
    assert.equal(fox.state.info.name, 'agv-station');
    const topics = () => [...fox.state.channels.values()].map((c) => c.topic);
    await until(() => topics().includes('/vehicles/agv1/pose'), 10000, 'the idle world advertised');
    for (const t of ['/tf', '/scene', '/grid', '/events', '/vehicles/agv2/state', '/vehicles/agv3/scan']) assert.ok(topics().includes(t), t);
    const schemaOf = Object.fromEntries([...fox.state.channels.values()].map((c) => [c.topic, c.schemaName]));
    assert.equal(schemaOf['/tf'], 'foxglove.FrameTransforms');
    assert.equal(schemaOf['/scene'], 'foxglove.SceneUpdate');
    assert.equal(schemaOf['/vehicles/agv1/pose'], 'foxglove.PoseInFrame');
    assert.equal(schemaOf['/vehicles/agv1/scan'], 'foxglove.LaserScan');
    const idleIds = [...fox.state.channels.values()].filter((c) => c.topic.startsWith('/vehicles/')).map((c) => c.id);

    // A run: its vehicle channels are advertised (new ids), the idle world's go.
    const id = await dispatch(station, { scenario: 'paper' });
    await until(() => idleIds.every((i) => fox.state.unadvertised.includes(i)), 10000, 'idle channels unadvertised');
    const runChannels = () => fox.state.advertised.filter((c) => c.topic.startsWith('/vehicles/') && !idleIds.includes(c.id));
    await until(() => runChannels().length === 9, 10000, 'the run advertised 3 channels per vehicle');
    const runStart = Date.now();
    await untilTerminal(station, id, 60000);
    const runEnd = Date.now();
    // The reading client kept getting /tf at the pump rate while the slow one read nothing.
    const during = fox.state.tfTimes.filter((t) => t >= runStart && t <= runEnd);
    assert.ok(during.length >= 0.5 * 20 * (runEnd - runStart) / 1000, `${during.length} /tf in ${runEnd - runStart} ms`);
    const gaps = during.slice(1).map((t, i) => t - during[i]);
    assert.ok(Math.max(...gaps) < 1000, `longest gap between /tf messages ${Math.max(...gaps)} ms`);
    await until(() => (fox.state.counts.get('/events') ?? 0) > 0, 5000, 'events as log messages');
    // A second run replaces the first's world: the first run's channels go.
    const first = runChannels().map((c) => c.id);
    const id2 = await dispatch(station, { scenario: 'paper' });
    await until(() => first.every((i) => fox.state.unadvertised.includes(i)), 10000, 'first run unadvertised');
    await api(station, 'POST', `/runs/${id2}/cancellation`, {});
    await sleep(500);

    for (const t of ['/tf', '/scene', '/vehicles/agv1/pose', '/vehicles/agv2/state', '/vehicles/agv3/scan']) assert.ok((fox.state.counts.get(t) ?? 0) > 10, `${t}: ${fox.state.counts.get(t)}`);
    assert.ok((fox.state.counts.get('/grid') ?? 0) >= 1, 'a grid message');
    assert.deepEqual(fox.state.invalid.slice(0, 3), [], 'every message valid against its schema');

    // The raw client: every frame is for one of its subscriptions, and it got messages.
    assert.equal(raw.state.unknown, 0, 'no messageData for an unknown subscription');
    assert.ok([...raw.state.frames.values()].reduce((a, b) => a + b, 0) > 100);

    // Bad client messages: an error status, the connection stays.
    const replies = raw.state.texts.length;
    raw.ws.send('{"op":"subscribe","subscriptions":[{"id":1,"channelId":999999}]}');
    raw.ws.send('not json');
    raw.ws.send('[[[[[[[[[[[[[[[[[[[[1]]]]]]]]]]]]]]]]]]]');
    raw.ws.send('{"op":"advertise","channels":[]}');
    raw.ws.send(Buffer.from([1, 2, 3]));
    await until(() => raw.state.texts.length >= replies + 5, 5000, 'five error statuses');
    const statuses = raw.state.texts.slice(replies).filter((m) => m.op === 'status');
    assert.equal(statuses.length, 5);
    for (const s of statuses) assert.equal(s.level, 2);
    assert.equal(raw.ws.readyState, WebSocket.OPEN);

    fox.client.close();
    raw.ws.close();
    slow.ws.terminate();
  } finally {
    assert.equal(await stop(station.proc), 0, 'station exits 0 on SIGTERM');
  }
});
