// The live WebSocket (/api/v1/stream): subscribes to vehicles, events, grid and alarms, reconnects with
// exponential back-off (0.5 s doubling to 8 s, with jitter), resubscribes after every hello and
// reports a new session_id (a server restart) to the caller.
export class Stream {
  constructor({ onState, onHello, onMessage, vehiclesHz = 20 }) {
    this.onState = onState; this.onHello = onHello; this.onMessage = onMessage;
    this.vehiclesHz = vehiclesHz;
    this.sessionId = null;
    this.backoff = 500;
    this.vfhVehicle = null;
    this.ws = null;
    this.lastSeq = 0;
    this.connect();
  }

  connect() {
    clearTimeout(this.timer);
    const proto = location.protocol === 'https:' ? 'wss' : 'ws';
    let ws;
    try { ws = new WebSocket(`${proto}://${location.host}/api/v1/stream`); } catch (e) { this._retry(); return; }
    this.ws = ws;
    this.onState('connecting');
    ws.onmessage = (ev) => {
      let m;
      try { m = JSON.parse(ev.data); } catch { return; }
      this.lastSeq = m.seq;
      if (m.type === 'hello') {
        this.backoff = 500;
        const restarted = this.sessionId !== null && this.sessionId !== m.session_id;
        this.sessionId = m.session_id;
        this.send({ type: 'subscribe', topic: 'vehicles', max_rate_hz: this.vehiclesHz });
        this.send({ type: 'subscribe', topic: 'events' });
        this.send({ type: 'subscribe', topic: 'grid', max_rate_hz: 1 });
        this.send({ type: 'subscribe', topic: 'alarms' });
        if (this.vfhVehicle) this.send({ type: 'subscribe', topic: 'vfh', vehicle_id: this.vfhVehicle, max_rate_hz: 10 });
        this.onState('live');
        this.onHello(m, restarted);
        return;
      }
      this.onMessage(m);
    };
    ws.onclose = () => { if (this.ws === ws) { this.ws = null; this._retry(); } };
    ws.onerror = () => {};
  }

  _retry() {
    const wait = Math.min(8000, this.backoff) * (0.8 + 0.4 * Math.random());
    this.backoff = Math.min(8000, this.backoff * 2);
    this.onState('down', wait);
    this.timer = setTimeout(() => this.connect(), wait);
  }

  send(m) { if (this.ws && this.ws.readyState === WebSocket.OPEN) this.ws.send(JSON.stringify(m)); }

  watchVfh(id) {
    if (this.vfhVehicle && this.vfhVehicle !== id) this.send({ type: 'unsubscribe', topic: 'vfh' });
    this.vfhVehicle = id;
    if (id) this.send({ type: 'subscribe', topic: 'vfh', vehicle_id: id, max_rate_hz: 10 });
  }
}
