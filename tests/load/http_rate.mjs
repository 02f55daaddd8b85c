// Open-loop HTTP load at a fixed rate (what wrk2 does; wrk2 is not installed here):
//   node tests/load/http_rate.mjs URL [--connections 50] [--rate 2000] [--duration 10]
// Each of the C keep-alive connections sends GETs on its own fixed schedule (rate / C per second,
// phases spread evenly). A request's latency is measured from the time it was *scheduled*, not
// from when it could be sent: when the server falls behind, the wait counts (no coordinated
// omission), so the figure is the latency a client sending at that rate sees. Prints one JSON
// line: requests, errors, achieved rate, p50/p90/p99/p99.9/max in ms.
import net from 'node:net';

const args = process.argv.slice(2);
const opt = (name, def) => { const i = args.indexOf(`--${name}`); return i >= 0 ? Number(args[i + 1]) : def; };
const url = new URL(args.find((a) => a.startsWith('http')));
const C = opt('connections', 50), rate = opt('rate', 2000), duration = opt('duration', 10) * 1000;
const request = Buffer.from(`GET ${url.pathname}${url.search} HTTP/1.1\r\nHost: ${url.host}\r\nConnection: keep-alive\r\n\r\n`);
const interval = (C * 1000) / rate;  // ms between two requests of one connection
const lat = [];
let errors = 0, done = 0;
const t0 = performance.now() + 200;  // connect first

function connection(k) {
  return new Promise((resolve) => {
    const s = net.connect({ host: url.hostname, port: Number(url.port) });
    s.setNoDelay(true);
    let n = 0, scheduled = 0, buf = Buffer.alloc(0), timer = null, waiting = false;
    const next = () => {
      scheduled = t0 + (k / C) * interval + n * interval;
      if (scheduled - t0 >= duration) { s.end(); return; }
      // setTimeout has millisecond granularity and may fire up to 1 ms early: sleep until ~1 ms
      // before the scheduled time, then yield on the event loop until it has come (a request
      // never leaves before its schedule, so no latency is negative).
      const send = () => {
        if (s.destroyed) return;
        const w = scheduled - performance.now();
        if (w > 1.5) { timer = setTimeout(send, w - 1); return; }
        if (w > 0) { setImmediate(send); return; }
        waiting = true;
        s.write(request);
      };
      send();
    };
    s.on('connect', next);
    s.on('data', (d) => {
      buf = buf.length ? Buffer.concat([buf, d]) : d;
      for (;;) {
        const h = buf.indexOf('\r\n\r\n');
        if (h < 0) return;
        const head = buf.subarray(0, h).toString('latin1');
        const m = /content-length:\s*(\d+)/i.exec(head);
        const total = h + 4 + (m ? Number(m[1]) : 0);
        if (buf.length < total) return;
        if (!waiting) { errors++; s.destroy(); return; }
        waiting = false;
        if (!/^HTTP\/1\.1 200/.test(head)) errors++;
        lat.push(performance.now() - scheduled);
        done++;
        buf = buf.subarray(total);
        n++;
        next();
      }
    });
    s.on('error', () => { errors++; clearTimeout(timer); resolve(); });
    s.on('close', () => { clearTimeout(timer); resolve(); });
  });
}

await Promise.all(Array.from({ length: C }, (_, k) => connection(k)));
lat.sort((a, b) => a - b);
const q = (p) => (lat.length ? lat[Math.min(lat.length - 1, Math.floor(p * lat.length))] : NaN);
const r3 = (x) => Math.round(x * 1000) / 1000;
console.log(JSON.stringify({ connections: C, target_rate: rate, requests: done, errors,
  achieved_rate: Math.round(done / (duration / 1000)), p50_ms: r3(q(0.5)), p90_ms: r3(q(0.9)), p99_ms: r3(q(0.99)),
  p999_ms: r3(q(0.999)), max_ms: r3(lat[lat.length - 1] ?? NaN) }));
