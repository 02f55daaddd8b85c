// The dashboard shell: hash routes (#/live, #/runs, #/run/<id>), the connection indicator and the
// token dialog. Live view and review live in live.js and review.js; the alarms and the Stop-all
// button (on every view) in alarms.js.
import { Stream } from './stream.js';
import { token, whoami } from './api.js';
import { AlarmsView } from './alarms.js';
import { LiveView } from './live.js';
import { RunsList, RunPage } from './review.js';

const $ = (id) => document.getElementById(id);

const app = {
  sessionId: null,
  restarts: 0,
  askToken() {
    return new Promise((resolve) => {
      const d = $('token-dialog');
      $('token-input').value = token.get();
      d.onclose = async () => {
        if (d.returnValue === 'ok') token.set($('token-input').value.trim());
        await app.showRole();
        resolve(d.returnValue === 'ok' && !!token.get());
      };
      d.showModal();
      $('token-input').focus();
    });
  },
  // The role the stored token holds, on the Token button and as body[data-role]: app.css hides
  // what a viewer (data-needs="operator") or an operator (data-needs="admin") may not do. With no
  // token (or a refused one) nothing is hidden: an action asks for a token.
  async showRole() {
    let w = { name: null, role: 'none' };
    try { w = await whoami(); } catch { /* offline: keep what is shown */ return; }
    document.body.dataset.role = w.role;
    $('token-btn').textContent = w.name ? `${w.name} · ${w.role}` : w.role === 'refused' ? 'Token (refused)' : 'Token';
  },
  notice(text, sticky = false) {
    const n = $('notice');
    n.textContent = text; n.hidden = !text;
    n.classList.toggle('notice-bad', sticky);
    clearTimeout(app._noticeTimer);
    if (text && !sticky) app._noticeTimer = setTimeout(() => { n.hidden = true; }, 8000);
  },
};
window.__agv = app;  // read by the browser test (frame times, map transforms, session id)

function setConn(state, wait) {
  const c = $('conn');
  c.className = `conn conn-${state}`;
  document.body.dataset.conn = state;
  $('conn-text').textContent = state === 'live' ? `live · session ${String(app.sessionId || '').slice(0, 8)}`
    : state === 'connecting' ? 'connecting…' : `offline · retry in ${Math.ceil((wait || 0) / 1000)} s`;
}

app.live = new LiveView(app);
app.runs = new RunsList(app);
app.run = new RunPage(app);
app.alarms = new AlarmsView(app);

app.stream = new Stream({
  onState: (s, wait) => {
    setConn(s, wait);
    if (s === 'down') app.notice('Connection to the server lost; reconnecting. The map and list show the last known state.', true);
    if (s !== 'live') app.live.onDisconnected();
  },
  onHello: (m, restarted) => {
    app.sessionId = m.session_id;
    document.body.dataset.sessionId = m.session_id;
    setConn('live');
    if (!restarted && $('notice').classList.contains('notice-bad')) app.notice('');
    if (restarted) {
      app.restarts++;
      app.notice(`The server restarted (new session ${m.session_id.slice(0, 8)}); live state and runs were refetched.`);
    }
    app.live.onReconnected(restarted);
    if (current === 'runs') app.runs.load();
  },
  onMessage: (m) => {
    if (m.topic === 'alarms') { app.alarms.onMessage(m); return; }
    app.live.onMessage(m);
    if (m.type === 'event' && m.data && m.data.kind === 'state_change' && current === 'runs') app.runs.load();
  },
});

$('token-btn').addEventListener('click', () => app.askToken());
app.showRole();

let current = null;
function route() {
  const h = location.hash || '#/live';
  let name = 'live', arg = null;
  if (h.startsWith('#/runs')) name = 'runs';
  else if (h.startsWith('#/run/')) { name = 'run'; arg = decodeURIComponent(h.slice(6)); }
  current = name;
  for (const v of ['live', 'runs', 'run']) $(`view-${v}`).hidden = v !== name;
  document.querySelectorAll('nav a').forEach((a) => a.classList.toggle('active', a.dataset.nav === (name === 'run' ? 'runs' : name)));
  if (name !== 'run') app.run.leave();
  if (name === 'runs') app.runs.load();
  if (name === 'run') app.run.open(arg);
  if (name === 'live') app.live.shown();
}
window.addEventListener('hashchange', route);
route();
