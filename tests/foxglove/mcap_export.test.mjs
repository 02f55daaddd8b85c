// A stored run exported as MCAP (`agv-station export` and GET /runs/{id}/export.mcap), read back
// with an implementation that is not ours (npm @mcap/core, zstd by npm fzstd) and checked where
// that reader is lenient: it does not check the Data End CRC, the summary CRC or the statistics
// against the messages, so this test recomputes them itself. Every message is validated against
// its schema (Foxglove's published JSON Schemas, npm @foxglove/schemas, by Ajv), and the pose
// messages must be the run's telemetry: one per sample, at the sample's time and position.
import assert from 'node:assert/strict';
import { execFileSync, spawnSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { test } from 'node:test';
import zlib from 'node:zlib';

import { McapIndexedReader, McapStreamReader } from '@mcap/core';
import foxgloveSchemas from '@foxglove/schemas/jsonschema.js';
import Ajv from 'ajv';
import { decompress } from 'fzstd';

import { BIN, api, dispatch, startStation, stop, tmpdir, untilTerminal } from '../e2e/lib.mjs';

const decompressHandlers = { zstd: (buf, size) => decompress(buf, new Uint8Array(Number(size))) };

async function telemetry(station, id) {
  const res = await fetch(`${station.url}/api/v1/runs/${id}/telemetry?format=json`);
  return (await res.json()).samples;
}

/// The file's top-level records: [{op, offset, length (whole record), content}].
function topLevelRecords(bytes) {
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const out = [];
  let at = 8;  // after the magic
  while (at + 9 <= bytes.length - 8) {
    const op = bytes[at];
    const len = Number(view.getBigUint64(at + 1, true));
    out.push({ op, offset: at, length: 9 + len, content: bytes.subarray(at + 9, at + 9 + len) });
    at += 9 + len;
  }
  assert.equal(at, bytes.length - 8, 'records end exactly at the closing magic');
  return out;
}

function readable(bytes) {
  return {
    size: async () => BigInt(bytes.length),
    read: async (offset, size) => bytes.subarray(Number(offset), Number(offset + size)),
  };
}

/// Every check on one exported file; returns the messages by topic.
async function checkFile(bytes, { samples, run, compression }) {
  const magic = Buffer.from([0x89, 0x4d, 0x43, 0x41, 0x50, 0x30, 0x0d, 0x0a]);
  assert.deepEqual(Buffer.from(bytes.subarray(0, 8)), magic);
  assert.deepEqual(Buffer.from(bytes.subarray(bytes.length - 8)), magic);

  // Streamed, every record, with the chunk CRCs checked by the reader.
  const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true, includeChunks: true });
  stream.append(bytes);
  const records = [];
  for (let r; (r = stream.nextRecord()); ) records.push(r);
  assert.ok(stream.done(), 'the stream reader saw the whole file');
  const chunks = records.filter((r) => r.type === 'Chunk');
  assert.ok(chunks.length >= 1);
  for (const c of chunks) assert.equal(c.compression, compression);

  // Indexed: the summary, chunk indexes and metadata index.
  const reader = await McapIndexedReader.Initialize({ readable: readable(bytes), decompressHandlers });
  assert.equal(reader.chunkIndexes.length, chunks.length);
  assert.ok(reader.statistics, 'a Statistics record');
  const topicOf = new Map([...reader.channelsById].map(([id, c]) => [id, c.topic]));
  const byTopic = new Map();
  const counts = new Map();
  let first = null, last = null, n = 0;
  for await (const m of reader.readMessages()) {
    const topic = topicOf.get(m.channelId);
    if (!byTopic.has(topic)) byTopic.set(topic, []);
    byTopic.get(topic).push(m);
    counts.set(m.channelId, (counts.get(m.channelId) ?? 0n) + 1n);
    first = first === null || m.logTime < first ? m.logTime : first;
    last = last === null || m.logTime > last ? m.logTime : last;
    ++n;
  }
  const streamed = records.filter((r) => r.type === 'Message').length;
  assert.equal(n, streamed, 'the index finds every message the stream holds');

  // Statistics recomputed from the messages.
  const st = reader.statistics;
  assert.equal(st.messageCount, BigInt(n));
  assert.equal(st.chunkCount, chunks.length);
  assert.equal(st.channelCount, reader.channelsById.size);
  assert.equal(st.schemaCount, reader.schemasById.size);
  assert.equal(st.metadataCount, 1);
  assert.equal(st.messageStartTime, first);
  assert.equal(st.messageEndTime, last);
  for (const [id] of reader.channelsById) assert.equal(st.channelMessageCounts.get(id) ?? 0n, counts.get(id) ?? 0n, `channel ${id}`);

  // CRCs recomputed: Data End over the data section, the footer's over the summary.
  const top = topLevelRecords(bytes);
  const dataEnd = top.find((r) => r.op === 0x0f);
  const dataCrc = new DataView(dataEnd.content.buffer, dataEnd.content.byteOffset).getUint32(0, true);
  assert.equal(dataCrc, zlib.crc32(bytes.subarray(0, dataEnd.offset)), 'Data End CRC');
  const footer = top.at(-1);
  assert.equal(footer.op, 0x02);
  const fv = new DataView(footer.content.buffer, footer.content.byteOffset);
  const summaryStart = Number(fv.getBigUint64(0, true));
  assert.equal(summaryStart, dataEnd.offset + dataEnd.length, 'the summary follows Data End');
  assert.equal(fv.getUint32(16, true), zlib.crc32(bytes.subarray(summaryStart, footer.offset + 9 + 16)), 'summary CRC');
  // Every chunk index points at its chunk and at message index records.
  for (const ci of reader.chunkIndexes) {
    const rec = top.find((r) => r.offset === Number(ci.chunkStartOffset));
    assert.ok(rec && rec.op === 0x06 && rec.length === Number(ci.chunkLength), 'chunk index → chunk');
    for (const [, off] of ci.messageIndexOffsets) assert.equal(top.find((r) => r.offset === Number(off))?.op, 0x07);
  }

  // Schemas: Foxglove's own, unchanged; every message valid against its channel's schema.
  const ajv = new Ajv({ strict: false, allErrors: false });
  const validators = new Map();
  for (const [id, s] of reader.schemasById) {
    assert.equal(s.encoding, 'jsonschema');
    const doc = JSON.parse(new TextDecoder().decode(s.data));
    if (s.name.startsWith('foxglove.')) assert.deepEqual(doc, foxgloveSchemas[s.name.slice(9)], `${s.name} is Foxglove's`);
    validators.set(id, ajv.compile(doc));
  }
  for (const m of records.filter((r) => r.type === 'Message')) {
    const ch = reader.channelsById.get(m.channelId);
    assert.equal(ch.messageEncoding, 'json');
    const v = validators.get(ch.schemaId);
    const msg = JSON.parse(new TextDecoder().decode(m.data));
    assert.ok(v(msg), `${ch.topic}: ${JSON.stringify(v.errors)}`);
  }

  // The run's telemetry: one pose and one state message per sample, at its time and position.
  const startNs = BigInt(run.started_at_ms) * 1000000n;
  for (const vid of [...new Set(samples.map((s) => s.id))]) {
    const mine = samples.filter((s) => s.id === vid);
    const poses = byTopic.get(`/vehicles/${vid}/pose`) ?? [];
    assert.equal(poses.length, mine.length, `${vid}: one pose per sample`);
    assert.equal((byTopic.get(`/vehicles/${vid}/state`) ?? []).length, mine.length);
    mine.forEach((s, i) => {
      assert.equal(poses[i].logTime, startNs + BigInt(Math.round(s.t_s * 1e9)), `${vid} sample ${i} time`);
      const p = JSON.parse(new TextDecoder().decode(poses[i].data)).pose.position;
      assert.ok(Math.abs(p.x - s.x_m) < 1e-9 && Math.abs(p.y - s.y_m) < 1e-9, `${vid} sample ${i} position`);
    });
  }
  const steps = new Set(samples.map((s) => s.t_s)).size;
  assert.equal(byTopic.get('/tf').length, steps, 'one /tf per recorded step');
  assert.equal(byTopic.get('/grid').length, 1, 'the final grid');
  const meta = [];
  for await (const md of reader.readMetadata({ name: 'run' })) meta.push(md);
  assert.equal(meta.length, 1);
  assert.equal(meta[0].metadata.get('id'), run.id);
  assert.deepEqual(JSON.parse(meta[0].metadata.get('summary')), run.summary);
  return byTopic;
}

test('a stored run exports as MCAP that another reader reads, seeks and validates', { timeout: 120000 }, async () => {
  const dir = tmpdir('agv-mcap-');
  const station = await startStation({ scenario: 'paper.json', dir, extra: ['--speed', 'max'] });
  let id, run, samples, restBytes, evs;
  try {
    id = await dispatch(station, { scenario: 'paper' });
    run = await untilTerminal(station, id, 60000);
    samples = await telemetry(station, id);
    evs = (await api(station, 'GET', `/runs/${id}/events?page_size=500`)).body.events;
    const res = await fetch(`${station.url}/api/v1/runs/${id}/export.mcap`);
    assert.equal(res.status, 200);
    assert.equal(res.headers.get('content-type'), 'application/octet-stream');
    restBytes = new Uint8Array(await res.arrayBuffer());
    const missing = await fetch(`${station.url}/api/v1/runs/r-nope/export.mcap`);
    assert.equal(missing.status, 404);
    assert.equal(missing.headers.get('content-type'), 'application/problem+json');
    const bad = await fetch(`${station.url}/api/v1/runs/${id}/export.mcap?compression=lz4`);
    assert.equal(bad.status, 400);
  } finally {
    assert.equal(await stop(station.proc), 0);
  }
  assert.ok(samples.length > 100);

  const out = path.join(dir, 'run.mcap');
  const report = JSON.parse(execFileSync(BIN, ['export', '--db', path.join(dir, 'runs.db'), '--run', id, '--out', out]));
  const fileBytes = new Uint8Array(fs.readFileSync(out));
  assert.equal(report.bytes, fileBytes.length);
  assert.deepEqual(Buffer.from(restBytes), Buffer.from(fileBytes), 'REST and CLI export the same bytes');
  const byTopic = await checkFile(fileBytes, { samples, run, compression: 'zstd' });
  assert.equal(report.messages, [...byTopic.values()].reduce((a, v) => a + v.length, 0));
  assert.equal(byTopic.get('/events').length, evs.length, 'one log message per event');

  const raw = path.join(dir, 'raw.mcap');
  execFileSync(BIN, ['export', '--db', path.join(dir, 'runs.db'), '--run', id, '--out', raw, '--no-zstd']);
  const rawBytes = new Uint8Array(fs.readFileSync(raw));
  assert.ok(rawBytes.length > fileBytes.length, 'zstd makes the file smaller');
  await checkFile(rawBytes, { samples, run, compression: '' });

  // Bad input: a clear message, exit 2, nothing written.
  const unknown = spawnSync(BIN, ['export', '--db', path.join(dir, 'runs.db'), '--run', 'r-nope', '--out', path.join(dir, 'x.mcap')]);
  assert.equal(unknown.status, 2);
  assert.match(unknown.stderr.toString(), /no run r-nope/);
  const nodb = spawnSync(BIN, ['export', '--db', path.join(dir, 'absent.db'), '--run', id, '--out', path.join(dir, 'y.mcap')]);
  assert.equal(nodb.status, 2);
  assert.match(nodb.stderr.toString(), /no database/);
  assert.ok(!fs.existsSync(path.join(dir, 'x.mcap')) && !fs.existsSync(path.join(dir, 'y.mcap')));
  assert.ok(!fs.existsSync(path.join(dir, 'absent.db')), 'export never creates a database');
});
