// Load clients of the live Foxglove endpoint (tests/load/foxglove.sh): N raw WebSocket clients
// with the foxglove.websocket.v1 subprotocol, each subscribing to every advertised channel, for
// SECONDS; prints one JSON line: messages and bytes per second per client (averaged).
// usage: node tests/load/foxglove_clients.mjs URL N SECONDS
import WebSocket from 'ws';

const [url, n = '4', secs = '20'] = process.argv.slice(2);
let messages = 0, bytes = 0;
const sockets = [];
for (let i = 0; i < Number(n); ++i) {
  const ws = new WebSocket(url, ['foxglove.websocket.v1']);
  let next = 1;
  ws.on('message', (data, binary) => {
    if (binary) { ++messages; bytes += data.length; return; }
    const m = JSON.parse(data.toString());
    if (m.op === 'advertise')
      ws.send(JSON.stringify({ op: 'subscribe', subscriptions: m.channels.map((c) => ({ id: next++, channelId: c.id })) }));
  });
  sockets.push(ws);
}
setTimeout(() => {
  for (const ws of sockets) ws.terminate();
  const per = Number(n) * Number(secs);
  console.log(JSON.stringify({ clients: Number(n), seconds: Number(secs), messages_per_s: messages / per, mb_per_s: bytes / per / 1e6 }));
  process.exit(0);
}, Number(secs) * 1000);
