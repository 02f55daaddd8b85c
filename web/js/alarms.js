// Alarms and stop-all, on every view: the open-alarm counter in the header, the alarm list (a
// drawer opened from the counter) with severity colours and an Acknowledge button per alarm, and
// the red Stop-all button (fixed position, hidden only while a viewer's token is held, like every
// data-needs="operator" control; keyboard: Shift+S outside text fields).
// Kept up to date from the WebSocket alarms topic (a snapshot of the open alarms, then one
// message per change); acknowledging and stopping go through REST with the bearer token.
import { ApiError, post } from './api.js';

const $ = (id) => document.getElementById(id);
const SEVERITY_ORDER = { critical: 0, warning: 1, info: 2 };

function escapeHtml(s) {
  return String(s).replace(/[&<>"']/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', "'": '&#39;' }[c]));
}

export class AlarmsView {
  constructor(app) {
    this.app = app;
    this.open = new Map();  // id -> alarm, every open one (not yet both cleared and acknowledged)
    $('alarm-count').addEventListener('click', () => this.toggle());
    $('alarm-close').addEventListener('click', () => this.toggle(false));
    $('stop-all').addEventListener('click', () => this.stopAll());
    $('alarm-list').addEventListener('click', (ev) => {
      const b = ev.target.closest('button[data-ack]');
      if (b) this.acknowledge(Number(b.dataset.ack));
    });
    document.addEventListener('keydown', (ev) => {
      const t = ev.target;
      const typing = t && (t.isContentEditable || ['INPUT', 'TEXTAREA', 'SELECT'].includes(t.tagName));
      if (ev.shiftKey && !ev.ctrlKey && !ev.metaKey && !ev.altKey && ev.key === 'S' && !typing) {
        ev.preventDefault();
        this.stopAll();
      }
    });
    this.render();
  }

  onMessage(m) {
    if (m.topic !== 'alarms' || !m.data) return;
    if (m.type === 'snapshot') {
      this.open.clear();
      for (const a of m.data.alarms || []) this.open.set(a.id, a);
    } else if (m.type === 'alarm' && m.data.alarm) {
      const a = m.data.alarm;
      if (a.state === 'cleared') this.open.delete(a.id);
      else this.open.set(a.id, a);
      if (m.data.change === 'raised' && a.severity === 'critical') this.app.notice(`Alarm: ${a.message}`);
    }
    this.render();
  }

  toggle(show) {
    const p = $('alarm-panel');
    p.hidden = show === undefined ? !p.hidden : !show;
  }

  render() {
    const n = this.open.size;
    const c = $('alarm-count');
    const critical = [...this.open.values()].some((a) => a.severity === 'critical' && a.state !== 'acknowledged');
    c.textContent = `${n} alarm${n === 1 ? '' : 's'}`;
    c.dataset.count = String(n);
    c.className = `chip alarm-count${n === 0 ? '' : critical ? ' alarm-count-critical' : ' alarm-count-open'}`;
    const list = [...this.open.values()].sort((a, b) =>
      (SEVERITY_ORDER[a.severity] ?? 3) - (SEVERITY_ORDER[b.severity] ?? 3) || b.id - a.id);
    $('alarm-empty').hidden = n > 0;
    $('alarm-list').innerHTML = list.map((a) => {
      const src = [a.source.run_id, a.source.vehicle_id].filter(Boolean).join(' · ');
      const acked = a.state === 'acknowledged';
      return `<li class="alarm-item sev-${escapeHtml(a.severity)}" data-alarm="${a.id}" data-state="${escapeHtml(a.state)}">
        <div class="alarm-line"><span class="sev">${escapeHtml(a.severity)}</span> <b>${escapeHtml(a.kind)}</b>
          <span class="muted">#${a.id} · ${escapeHtml(a.state.replace('_', ' '))}${a.blocks_resume ? ' · blocks resume' : ''}</span></div>
        <div>${escapeHtml(a.message)}</div>
        <div class="muted mono">${escapeHtml(src)} · ${new Date(a.raised_at_ms).toLocaleTimeString()}</div>
        ${acked ? `<div class="muted">acknowledged by ${escapeHtml(a.acknowledged_by || '?')}</div>`
          : `<button class="btn btn-small" type="button" data-ack="${a.id}" data-needs="operator">Acknowledge</button>`}
      </li>`;
    }).join('');
  }

  // POST with the token; asks for it once when there is none or it is refused.
  async _post(path) {
    try {
      return await post(path);
    } catch (e) {
      if (e instanceof ApiError && (e.status === 401 || e.status === 403) && await this.app.askToken()) return post(path);
      throw e;
    }
  }

  async acknowledge(id) {
    try {
      const a = await this._post(`/alarms/${id}/acknowledgement`);
      if (a.state === 'cleared') this.open.delete(a.id); else this.open.set(a.id, a);
      this.render();
    } catch (e) {
      this.app.notice(`Acknowledge alarm ${id}: ${e.message}`);
    }
  }

  // No confirmation: a stop must never wait for a second click.
  async stopAll() {
    try {
      const r = await this._post('/stop');
      this.app.notice(r.runs.length ? `Stop-all: ${r.runs.length} run(s) stopped and paused; acknowledge the stop_all alarm to resume.`
        : 'Stop-all: no run was active.');
    } catch (e) {
      this.app.notice(`Stop-all failed: ${e.message}`, true);
    }
  }
}
