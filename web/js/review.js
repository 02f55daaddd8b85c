// Review: the runs list (filter, paging) and one run's page — replay on the map renderer with
// play / pause / seek / speed, the paper's plots from GET /runs/{id}/telemetry with a cursor
// linked to the replay time, events on the timeline, config snapshot, CSV, run again, compare.
import { MapView } from './map.js';
import { Plot } from './plot.js';
import { get, post, ApiError } from './api.js';
import { siteMap } from './site.js';
import { el, fmt, fmtDuration, fmtTime, lowerIndex, topologyEdges, SERIES_COLORS, dynamicPosition } from './util.js';

/** Summary rows of the motion quality (run summary "motion"): the total, then per vehicle. */
function motionRows(m) {
  if (!m || !m.total) return [];
  const line = (q) => `${q.mode_changes} mode changes (${q.quick_mode_changes} quick), ` +
    `${q.turn_rate_reversals} turn reversals, angular accel peak ${fmt(q.peak_angular_accel_radps2, 2)} / ` +
    `RMS ${fmt(q.rms_angular_accel_radps2, 2)} rad/s², linear peak ${fmt(q.peak_linear_accel_mps2, 2)} m/s²`;
  return [['motion (all)', line(m.total)],
    ...Object.entries(m.vehicles || {}).map(([id, q]) => [`motion ${id}`, line(q)])];
}

const $ = (id) => document.getElementById(id);
const MAX_SERIES = 8;

function durationMs(r) { return r.started_at_ms && r.ended_at_ms ? r.ended_at_ms - r.started_at_ms : null; }
function scenarioOf(r) { return (r.config && r.config.scenario && r.config.scenario.name) || (r.config && r.config.mission && r.config.mission.scenario) || '—'; }

export class RunsList {
  constructor(app) {
    this.app = app; this.tokens = ['']; this.page = 0;
    $('runs-status').addEventListener('change', () => { this.tokens = ['']; this.page = 0; this.load(); });
    $('runs-next').addEventListener('click', () => { if (this.next) { this.tokens[this.page + 1] = this.next; this.page++; this.load(); } });
    $('runs-prev').addEventListener('click', () => { if (this.page > 0) { this.page--; this.load(); } });
    $('runs-refresh').addEventListener('click', () => this.load());
    $('runs-table').addEventListener('click', (e) => { const tr = e.target.closest('tr[data-id]'); if (tr && !e.target.closest('a')) location.hash = `#/run/${tr.dataset.id}`; });
  }

  async load() {
    const st = $('runs-status').value;
    const q = new URLSearchParams({ page_size: '25' });
    if (st) q.set('status', st);
    if (this.tokens[this.page]) q.set('page_token', this.tokens[this.page]);
    let page;
    try { page = await get(`/runs?${q}`); } catch (e) { return; }
    this.next = page.next_page_token;
    $('runs-next').disabled = !this.next; $('runs-prev').disabled = this.page === 0;
    const tb = $('runs-table').tBodies[0];
    tb.replaceChildren(...page.runs.map((r) => {
      const s = r.summary || {};
      return el('tr', { 'data-id': r.id, 'data-status': r.status },
        el('td', {}, el('a', { href: `#/run/${r.id}`, text: r.id })),
        el('td', {}, el('span', { class: `chip chip-${r.status}`, text: r.status, title: r.error || '' })),
        el('td', { text: scenarioOf(r) }),
        el('td', { class: 'mono', text: fmtTime(r.started_at_ms || r.created_at_ms) }),
        el('td', { class: 'num', text: fmtDuration(durationMs(r)) }),
        el('td', { class: 'num', text: s.sim_time_s != null ? `${fmt(s.sim_time_s, 1)} s` : '—' }),
        el('td', { class: 'num', text: s.collisions != null ? String(s.collisions) : '—' }),
        el('td', { class: 'num', text: fmt(s.min_inter_agv_distance_m, 2) }),
        el('td', { class: 'num', text: fmt(s.min_obstacle_clearance_m, 2) }),
        el('td', { class: 'num', text: fmt(s.final_formation_error_m, 3) }),
        el('td', { class: 'muted', text: r.error || (r.rerun_of ? `rerun of ${r.rerun_of}` : '') }));
    }));
    $('runs-empty').hidden = page.runs.length > 0;
  }
}

// Telemetry rows grouped per vehicle as typed arrays.
function groupSamples(samples) {
  const by = new Map();
  for (const s of samples) {
    let g = by.get(s.id);
    if (!g) { g = { id: s.id, role: s.role, rows: [] }; by.set(s.id, g); }
    g.rows.push(s);
  }
  const cols = ['t_s', 'x_m', 'y_m', 'theta_rad', 'v_mps', 'vfh_target_rad', 'vfh_steering_rad', 'repulsion_magnitude', 'formation_error_m', 'slot_x_m', 'slot_y_m'];
  for (const g of by.values()) {
    for (const c of cols) { const a = new Float64Array(g.rows.length); g.rows.forEach((r, i) => { a[i] = r[c] == null ? NaN : r[c]; }); g[c] = a; }
    g.modes = g.rows.map((r) => r.mode);
    delete g.rows;
  }
  // Leader first, then followers, then idle vehicles, each in id order.
  const rank = { leader: 0, follower: 1 };
  return [...by.values()].sort((a, b) => (rank[a.role] ?? 2) - (rank[b.role] ?? 2) || a.id.localeCompare(b.id, undefined, { numeric: true }));
}

export class RunPage {
  constructor(app) {
    this.app = app;
    this.map = new MapView($('replay-map'), { onPick: (id) => {
      this.selected = id;
      if (this.plotMode === 'selected') this.buildPlots();
      this.renderAt(this.t);
    } });
    this.plotMode = 'first';
    this.playing = false; this.t = 0;
    $('play-btn').addEventListener('click', () => this.toggle());
    $('seek').addEventListener('input', (e) => { this.seek(this.t0 + (this.t1 - this.t0) * e.target.value / 1000); });
    $('rerun-btn').addEventListener('click', () => this.rerun());
    $('compare-sel').addEventListener('change', (e) => this.compare(e.target.value));
    $('run-events').addEventListener('click', (e) => { const li = e.target.closest('li[data-t]'); if (li) this.seek(Number(li.dataset.t)); });
  }

  leave() { this.playing = false; this.id = null; }

  async open(id) {
    this.leave();
    this.id = id; this.groups = []; this.other = null;
    $('run-title').textContent = id; $('run-sub').textContent = 'loading…';
    $('plots').replaceChildren(); $('run-events').replaceChildren(); $('run-summary').replaceChildren();
    $('csv-link').href = `/api/v1/runs/${encodeURIComponent(id)}/telemetry?format=csv`;
    $('csv-link').setAttribute('download', `${id}.csv`);
    let run;
    try { run = await get(`/runs/${encodeURIComponent(id)}`); } catch (e) { $('run-sub').textContent = e.message; return; }
    if (this.id !== id) return;
    this.record = run;
    const sc = run.config && run.config.scenario;
    this.mission = sc && sc.mission;
    this.map.fitted = false; this.map.fitBoxPending = null;
    if (sc) this.map.setWorld(sc.world);
    // The site map under the replay and the route the leader drove.
    const mapName = sc && sc.world && sc.world.map;
    this.map.setSite(null);
    if (mapName) siteMap(mapName).then((m) => { if (this.id === id) this.map.setSite(m); });
    this.map.setRoute((run.config && run.config.leader_route) || null);
    this.radii = new Map((sc && sc.vehicles || []).map((v) => [v.id, v.body_radius_m]));
    this.map.waypoints = (this.mission && this.mission.waypoints || []).map((p) => [p[0], p[1]]);
    const s = run.summary || {};
    $('run-sub').replaceChildren(el('span', { class: `chip chip-${run.status}`, text: run.status }), ` ${scenarioOf(run)} · started ${fmtTime(run.started_at_ms)} · ${fmtDuration(durationMs(run))}`,
      run.error ? ` · ${run.error}` : '', run.rerun_of ? ` · rerun of ${run.rerun_of}` : '');
    const kv = [['sim time', `${fmt(s.sim_time_s, 2)} s`], ['goal reached', s.goal_reached == null ? '—' : s.goal_reached ? 'yes' : 'no'],
      ['collisions', s.collisions ?? '—'], ['min AGV–AGV', s.min_inter_agv_distance_m == null ? '—' : `${fmt(s.min_inter_agv_distance_m, 3)} m`],
      ['min obstacle clearance', `${fmt(s.min_obstacle_clearance_m, 3)} m`], ['final formation error', `${fmt(s.final_formation_error_m, 3)} m`],
      ['formation RMS error', `${fmt(s.formation_rms_error_m, 3)} m`], ['no-free-direction events', s.no_free_direction_events ?? '—'],
      ['vehicles', s.vehicles ?? (run.vehicles || []).length], ['state hash', run.state_hash || '—'],
      ...motionRows(s.motion)];
    $('run-summary').replaceChildren(...kv.flatMap(([k, v]) => [el('dt', { text: k }), el('dd', { text: String(v) })]));
    $('run-config').textContent = JSON.stringify(run.config, null, 1);
    get(`/maps/occupancy?run_id=${encodeURIComponent(id)}`).then((g) => { if (this.id === id) this.map.setGrid(g); }).catch(() => this.map.setGrid(null));
    this.loadEvents(id);
    this.loadCompareList(id);
    await this.loadTelemetry(id);
  }

  async loadEvents(id) {
    let events = [];
    try { events = (await get(`/runs/${encodeURIComponent(id)}/events?page_size=500`)).events; } catch (e) { return; }
    if (this.id !== id) return;
    this.events = events;
    $('run-events').replaceChildren(...events.map((e) => el('li', { 'data-t': e.t_s, class: `k-${e.kind}` },
      el('span', { class: 't', text: `${fmt(e.t_s, 2)} s` }), `${e.kind.replace(/_/g, ' ')}${e.vehicle_id ? ' · ' + e.vehicle_id : ''}${e.other ? ' ↔ ' + e.other : ''}${e.detail ? ' · ' + e.detail : ''}`)));
    this.placeEventMarks();
  }

  placeEventMarks() {
    const box = $('event-marks');
    if (!this.events || !(this.t1 > this.t0)) { box.replaceChildren(); return; }
    box.replaceChildren(...this.events.filter((e) => e.kind !== 'mode_change').map((e) => el('i', {
      class: /collision|no_free/.test(e.kind) ? 'bad' : '', title: `${e.kind} ${e.detail || ''}`,
      style: `left:${(100 * (e.t_s - this.t0) / (this.t1 - this.t0)).toFixed(2)}%` })));
  }

  async fetchGroups(id) {
    const n = (this.record && this.record.vehicles || []).length || 3;
    const rate = n > 20 ? 5 : 20;  // a 100-vehicle run stays a few MB
    const { samples } = await get(`/runs/${encodeURIComponent(id)}/telemetry?format=json&max_rate_hz=${rate}`);
    return groupSamples(samples);
  }

  async loadTelemetry(id) {
    let groups;
    try { groups = await this.fetchGroups(id); } catch (e) { $('run-sub').append(` · telemetry: ${e.message}`); return; }
    if (this.id !== id) return;
    this.groups = groups;
    let t0 = Infinity, t1 = -Infinity;
    for (const g of groups) if (g.t_s.length) { t0 = Math.min(t0, g.t_s[0]); t1 = Math.max(t1, g.t_s[g.t_s.length - 1]); }
    this.t0 = isFinite(t0) ? t0 : 0; this.t1 = isFinite(t1) ? t1 : 0;
    this.selected = groups[0] && groups[0].id;
    // Zoom the replay to where the vehicles went (2 m around their trajectories).
    let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
    for (const g of groups) for (let i = 0; i < g.x_m.length; i++) {
      x0 = Math.min(x0, g.x_m[i]); x1 = Math.max(x1, g.x_m[i]); y0 = Math.min(y0, g.y_m[i]); y1 = Math.max(y1, g.y_m[i]);
    }
    for (const [x, y] of this.map.waypoints) { x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y); }
    if (isFinite(x0)) { this.map.fitBoxPending = [x0 - 2, y0 - 2, x1 + 2, y1 + 2]; this.map.fitted = false; this.map.fitBox(...this.map.fitBoxPending); }
    this.buildPlots();
    this.placeEventMarks();
    this.seek(this.t1);  // show the whole run first; Play starts from 0
  }

  buildPlots() {
    const root = $('plots');
    root.replaceChildren();
    const seek = (t) => this.seek(t);
    // Which vehicles are plotted: the first 8 (default), the leader and the vehicle selected on
    // the replay map, or all of them.
    const pick = (list) => this.plotMode === 'all' ? list
      : this.plotMode === 'selected' ? list.filter((g) => g.id === this.selected || g.role === 'leader') : list.slice(0, MAX_SERIES);
    const gs = pick(this.groups);
    this.plotGroups = gs;
    const other = this.other ? pick(this.other.groups) : [];
    const color = (i) => SERIES_COLORS[i % SERIES_COLORS.length];
    const lbl = (g) => g.id.toUpperCase();
    const series = (f, list = gs, dash) => list.map((g, i) => ({ name: lbl(g) + (dash ? ` (${this.other.id})` : ''), color: color(i), dash, xs: g.t_s, ys: f(g) }))
      .filter((s) => s.ys);
    const both = (f) => [...series(f), ...(other.length ? series(f, other, [5, 4]) : [])];
    const deg = (a) => a.map((v) => v * 180 / Math.PI);
    this.plots = [];
    const add = (opts, data) => { const p = new Plot(root, { ...opts, onSeek: seek }); p.setSeries(data); this.plots.push(p); return p; };

    const traj = [...gs.map((g, i) => ({ name: lbl(g), color: color(i), xs: g.x_m, ys: g.y_m })),
      ...other.map((g, i) => ({ name: `${lbl(g)} (${this.other.id})`, color: color(i), dash: [5, 4], xs: g.x_m, ys: g.y_m }))];
    this.trajPlot = add({ title: 'Trajectories', sub: 'Fig. 5', mode: 'xy', xLabel: 'x [m]', yLabel: 'y [m]', id: 'trajectories' }, traj);

    // Leader–follower distances (Figs. 6–7): the leader's pose at each follower sample time.
    const leaderOf = (list) => list.find((g) => g.role === 'leader') || list[0];
    const dist = (list, dash) => {
      const L = leaderOf(list); if (!L) return [];
      return list.filter((g) => g !== L).map((g, i) => {
        const d = new Float64Array(g.t_s.length);
        for (let k = 0; k < g.t_s.length; k++) { const j = lowerIndex(L.t_s, g.t_s[k]); d[k] = Math.hypot(g.x_m[k] - L.x_m[j], g.y_m[k] - L.y_m[j]); }
        return { name: `${lbl(L)}–${lbl(g)}${dash ? ` (${this.other.id})` : ''}`, color: color(i + 1), dash, xs: g.t_s, ys: d };
      });
    };
    add({ title: 'Leader–follower distance', sub: 'Figs. 6–7', yLabel: 'd [m]', id: 'distance' }, [...dist(gs), ...(other.length ? dist(other, [5, 4]) : [])]);
    add({ title: 'VFH+ angles', sub: 'Figs. 8, 14 · solid: chosen, dotted: target', yLabel: 'angle [°]', id: 'vfh' },
      [...gs.map((g, i) => ({ name: `${lbl(g)} chosen`, color: color(i), xs: g.t_s, ys: deg(g.vfh_steering_rad) })),
        ...gs.map((g, i) => ({ name: `${lbl(g)} target`, color: color(i), dash: [2, 3], xs: g.t_s, ys: deg(g.vfh_target_rad) }))]);
    add({ title: 'Speeds', sub: 'Fig. 9', yLabel: 'v [m/s]', id: 'speeds' }, both((g) => g.v_mps));
    add({ title: 'Repulsive force', sub: 'Fig. 11', yLabel: '|F_rep|', id: 'repulsion' }, both((g) => g.repulsion_magnitude));
    add({ title: 'X positions', sub: 'Fig. 12', yLabel: 'x [m]', id: 'x' }, both((g) => g.x_m));
    add({ title: 'Y positions', sub: 'Fig. 13', yLabel: 'y [m]', id: 'y' }, both((g) => g.y_m));
    add({ title: 'Formation error', sub: 'followers', yLabel: 'e [m]', id: 'formation' },
      both((g) => (g.role === 'follower' ? g.formation_error_m : null)));
    if (this.groups.length > MAX_SERIES) {
      const sel = el('select', { id: 'plot-vehicles', class: 'btn-small' },
        el('option', { value: 'first', text: `first ${MAX_SERIES}` }), el('option', { value: 'selected', text: 'leader + vehicle selected on the map' }),
        el('option', { value: 'all', text: `all ${this.groups.length}` }));
      sel.value = this.plotMode;
      sel.addEventListener('change', () => { this.plotMode = sel.value; this.buildPlots(); this.renderAt(this.t); });
      root.prepend(el('div', { class: 'muted plot-scope' }, `Plots show ${gs.length} of ${this.groups.length} vehicles: `, sel));
    }
  }

  seek(t) {
    if (!this.groups.length) return;
    this.t = Math.min(this.t1, Math.max(this.t0, t));
    $('seek').value = String(this.t1 > this.t0 ? Math.round(1000 * (this.t - this.t0) / (this.t1 - this.t0)) : 0);
    this.renderAt(this.t);
  }

  renderAt(t) {
    $('replay-time').textContent = `${fmt(t, 1)} / ${fmt(this.t1, 1)} s`;
    const vs = [], trails = new Map(), slots = [];
    let steering = null, target = null;
    for (const g of this.groups) {
      const i = lowerIndex(g.t_s, t); if (i < 0) continue;
      vs.push({ id: g.id, role: g.role, x: g.x_m[i], y: g.y_m[i], theta: g.theta_rad[i], radius: this.radii.get(g.id) });
      trails.set(g.id, { xs: g.x_m, ys: g.y_m, n: i + 1 });
      if (g.role === 'follower' && isFinite(g.slot_x_m[i])) slots.push({ x: g.slot_x_m[i], y: g.slot_y_m[i] });
      if (g.id === this.selected) { steering = isFinite(g.vfh_steering_rad[i]) ? g.vfh_steering_rad[i] : null; target = g.vfh_target_rad[i]; }
    }
    const w = this.map.world;
    if (w) for (const o of w.dynamic_obstacles || []) o.now = dynamicPosition(o, t);
    const sc = this.map.scene;
    Object.assign(sc, { vehicles: vs, trails, slots, selected: this.selected, steering, target,
      links: this.mission ? topologyEdges(this.mission) : [] });
    sc.ghosts = this.other ? [{ color: '#d2a8ff', trails: new Map(this.other.groups.map((g) => [g.id, { xs: g.x_m, ys: g.y_m, n: g.t_s.length }])) }] : [];
    this.map.invalidate();
    for (const p of this.plots || []) {
      if (p === this.trajPlot) {
        p.cursorPoints = (this.plotGroups || []).map((g, k) => { const i = lowerIndex(g.t_s, t); return [g.x_m[i], g.y_m[i], SERIES_COLORS[k % SERIES_COLORS.length]]; });
      }
      p.setCursor(t);
    }
  }

  toggle() {
    if (!this.groups.length) return;
    this.playing = !this.playing;
    $('play-btn').textContent = this.playing ? '❚❚ Pause' : '▶ Play';
    if (!this.playing) return;
    if (this.t >= this.t1) this.seek(this.t0);
    let last = performance.now();
    const step = (now) => {
      if (!this.playing) return;
      const speed = Number($('replay-speed').value);
      this.seek(this.t + (now - last) / 1000 * speed);
      last = now;
      if (this.t >= this.t1) { this.playing = false; $('play-btn').textContent = '▶ Play'; return; }
      requestAnimationFrame(step);
    };
    requestAnimationFrame(step);
  }

  async loadCompareList(id) {
    try {
      const { runs } = await get('/runs?page_size=50');
      $('compare-sel').replaceChildren(el('option', { value: '', text: 'compare with…' }),
        ...runs.filter((r) => r.id !== id).map((r) => el('option', { value: r.id, text: `${r.id} · ${r.status} · ${scenarioOf(r)}` })));
    } catch (e) { /* keep */ }
  }

  async compare(otherId) {
    if (!otherId) { this.other = null; this.buildPlots(); this.renderAt(this.t); return; }
    try {
      const groups = await this.fetchGroups(otherId);
      this.other = { id: otherId, groups };
      this.buildPlots(); this.renderAt(this.t);
    } catch (e) { this.app.notice(`compare: ${e.message}`); }
  }

  async rerun() {
    try {
      const run = await this.app.live.authed(() => post('/runs', { rerun_of: this.id }));
      this.app.notice(`Run again: ${run.id} dispatched.`);
      location.hash = '#/live';
    } catch (e) { this.app.notice(e instanceof ApiError ? `${e.problem.title}: ${e.message}` : String(e)); }
  }
}
