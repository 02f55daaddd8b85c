// The live view: map with vehicles, trails, formation links and slots; the vehicle list; the VFH+
// polar panel; the dispatch form (waypoints clicked on the map, server errors at their fields).
// With no run active the map shows the dispatch form's scenario: its site map and the leader's
// planned route (js/site.js).
import { MapView } from './map.js';
import { Plot } from './plot.js';
import { drawVfh } from './vfh.js';
import { get, post, ApiError } from './api.js';
import { siteMap, RoutePreview } from './site.js';
import { ZoneEditor } from './zones.js';
import { el, fmt, slotsInWorld, topologyEdges, SERIES_COLORS, dynamicPosition } from './util.js';

const $ = (id) => document.getElementById(id);
const TRAIL_MAX = 400;
const round2 = (v) => Math.round(v * 100) / 100;

export class LiveView {
  constructor(app) {
    this.app = app;
    this.vehicles = new Map();       // id -> latest vehicle JSON
    this.trails = new Map();         // id -> {xs, ys, n}
    this.radii = new Map();
    this.runId = null; this.runStatus = 'idle'; this.scenarioName = null;
    this.runMission = null;          // merged mission of the active run (links, slots)
    this.runScenario = null;         // the active run's scenario name
    // The last POST /formations/preview answer and the body it answered (JSON), the body asked
    // for and not answered yet, and the last shape's slots before assignment (custom's start).
    this.preview = { key: null, slots: null, pending: null, shapeSlots: [] };
    this.scenarioDoc = null;         // scenario shown in the dispatch form
    this.runWorld = null;            // the active run's world (its scenario's "world")
    this.runRoute = null;            // the active run's planned leader route (config.leader_route)
    this.routePreview = new RoutePreview((r, err) => this.showRoute(r, err));
    this.selected = null; this.vfh = null;
    this.connected = false;
    this.lastTable = 0;
    this.map = new MapView($('live-map'), {
      onWaypointsChanged: () => { this.renderWaypoints(); this.updateScene(); },
      onPick: (id) => this.select(id),
      onCursor: (x, y) => { $('live-cursor').textContent = `x ${fmt(x, 2)} m  y ${fmt(y, 2)} m`; },
    });
    for (const k of ['trails', 'links', 'slots', 'grid', 'rings', 'beams']) {
      $(`opt-${k}`).addEventListener('change', (e) => { this.map.layers[k] = e.target.checked; this.map.invalidate(); });
    }
    $('fit-live').addEventListener('click', () => this.map.fit());
    this.zones = new ZoneEditor(this.map, { scenario: () => $('f-scenario').value, notice: (t) => app.notice(t) });
    $('veh-table').addEventListener('click', (e) => { const tr = e.target.closest('tr[data-id]'); if (tr) this.select(tr.dataset.id); });
    this.initForm();
    const body = $('live-plots-body');
    this.livePlots = {
      dist: new Plot(body, { title: 'Leader–follower distance', yLabel: 'd [m]', id: 'live-distance' }),
      speed: new Plot(body, { title: 'Speeds', yLabel: 'v [m/s]', id: 'live-speeds' }),
      vfh: new Plot(body, { title: 'VFH+ angles', sub: 'selected vehicle · robot frame', yLabel: 'angle [°]', id: 'live-vfh' }),
      rep: new Plot(body, { title: 'Repulsive force', yLabel: '|u_c|', id: 'live-repulsion' }),
    };
    $('plot-scope').addEventListener('change', () => this.drawLivePlots());
    this.history = null;
  }

  // Rolling last 60 s of the active run for the live plots, every vehicle: speed, distance to the
  // leader, repulsion magnitude, VFH+ target and chosen angles (degrees, robot frame).
  record(d) {
    if (!d.run_id) return;
    const KEYS = ['v', 'dist', 'rep', 'tgt', 'steer'];
    if (!this.history || this.history.runId !== d.run_id) this.history = { runId: d.run_id, t: [], ids: [], m: Object.fromEntries(KEYS.map((k) => [k, new Map()])) };
    const h = this.history;
    if (h.t.length && d.sim_time_s <= h.t[h.t.length - 1]) return;
    h.t.push(d.sim_time_s);
    // Several runs at once: the plots are the newest run's (the badge's); its leader, its vehicles.
    const mine = d.vehicles.filter((v) => !v.run_id || v.run_id === d.run_id);
    const leader = mine.find((v) => v.role === 'leader');
    const deg = (a) => (a == null ? NaN : a * 180 / Math.PI);
    for (const v of mine) {
      if (!h.m.v.has(v.id)) { h.ids.push(v.id); for (const k of KEYS) h.m[k].set(v.id, new Array(h.t.length - 1).fill(NaN)); }
      h.m.v.get(v.id).push(v.velocity.v_mps);
      h.m.dist.get(v.id).push(leader && v !== leader ? Math.hypot(v.pose.x_m - leader.pose.x_m, v.pose.y_m - leader.pose.y_m) : NaN);
      h.m.rep.get(v.id).push(v.repulsion ? v.repulsion.magnitude : NaN);
      h.m.tgt.get(v.id).push(v.vfh ? deg(v.vfh.target_rad) : NaN);
      h.m.steer.get(v.id).push(v.vfh ? deg(v.vfh.steering_rad) : NaN);
    }
    for (const k of KEYS) for (const a of h.m[k].values()) if (a.length < h.t.length) a.push(NaN);
    while (h.t.length > 2 && h.t[h.t.length - 1] - h.t[0] > 60) { h.t.shift(); for (const k of KEYS) for (const a of h.m[k].values()) a.shift(); }
  }

  drawLivePlots() {
    const h = this.history;
    if (!h) return;
    $('live-plots').hidden = false;
    const scope = $('plot-scope').value;
    const ids = scope === 'selected' && h.m.v.has(this.selected) ? [this.selected] : h.ids;
    $('live-plots-sub').textContent = `${h.runId} · last 60 s · ${ids.length === 1 ? ids[0] : `${ids.length} vehicles`}`;
    const color = (id) => SERIES_COLORS[h.ids.indexOf(id) % SERIES_COLORS.length];
    const mk = (m) => ids.map((id) => ({ name: id.toUpperCase(), color: color(id), xs: h.t, ys: m.get(id) }));
    const finite = (list) => list.filter((s) => s.ys.some((y) => isFinite(y)));
    this.livePlots.dist.setSeries(finite(mk(h.m.dist)));
    this.livePlots.speed.setSeries(mk(h.m.v));
    this.livePlots.rep.setSeries(finite(mk(h.m.rep)));
    const sel = h.m.tgt.has(this.selected) ? this.selected : h.ids[0];
    this.livePlots.vfh.setSeries(sel ? [
      { name: `${sel.toUpperCase()} target`, color: '#3fb950', xs: h.t, ys: h.m.tgt.get(sel), dash: [3, 3] },
      { name: `${sel.toUpperCase()} chosen`, color: '#ff7b72', xs: h.t, ys: h.m.steer.get(sel) }] : []);
  }

  shown() { this.map._resize(); }

  // ---- stream ---------------------------------------------------------------------------------
  onMessage(m) {
    if ((m.type === 'snapshot' || m.type === 'update') && m.topic === 'vehicles') this.onVehicles(m.data);
    else if ((m.type === 'snapshot' || m.type === 'update') && m.topic === 'grid') this.map.setGrid(m.data);
    else if ((m.type === 'snapshot' || m.type === 'update') && m.topic === 'vfh') { this.vfh = m.data; this.drawVfh(); this.updateScene(); }
    else if (m.type === 'event') this.onEvent(m.data);
  }

  onDisconnected() {
    if (!this.connected) return;
    this.connected = false;
    this.renderTable(true);
    this.updateScene();
  }

  async onReconnected(restarted) {
    this.connected = true;
    if (restarted) {  // nothing of the old session's live state is valid any more
      this.trails.clear(); this.runId = null; this.runMission = null; this.history = null;
      $('live-plots').hidden = true; $('dispatch-ok').hidden = true;
    }
    await this.loadScenarios();
  }

  onVehicles(d) {
    if (d.scenario && d.scenario !== this.scenarioName) { this.scenarioName = d.scenario; this.loadWorld(d.scenario); }
    if ((d.run_id || null) !== this.runId) {
      this.runId = d.run_id || null;
      this.trails.clear();
      this.runMission = null;
      if (this.runId) get(`/runs/${encodeURIComponent(this.runId)}`).then((r) => {
        if (r.id !== this.runId) return;
        const sc = r.config && r.config.scenario;
        this.runMission = sc && sc.mission;
        this.runScenario = sc && sc.name;
        this.runWorld = sc ? sc.world : null;
        this.runRoute = r.config.leader_route || null;
        if (sc) this.setRadii(sc);
        this.showWorld();
        this.updateScene();
      }).catch(() => {});
    }
    const wasActive = this.activeRun();
    this.runStatus = d.run_status;
    this.simTime = d.sim_time_s;
    if (wasActive !== this.activeRun()) this.showWorld();
    if (this.app.firstVehiclesMs == null && d.vehicles.length) this.app.firstVehiclesMs = performance.now();
    const seen = new Set();
    for (const v of d.vehicles) {
      seen.add(v.id);
      this.vehicles.set(v.id, v);
      let t = this.trails.get(v.id);
      if (!t) { t = { xs: new Float32Array(TRAIL_MAX), ys: new Float32Array(TRAIL_MAX), n: 0 }; this.trails.set(v.id, t); }
      const lx = t.xs[t.n - 1], ly = t.ys[t.n - 1];
      if (t.n === 0 || Math.hypot(v.pose.x_m - lx, v.pose.y_m - ly) > 0.03) {
        if (t.n === TRAIL_MAX) { t.xs.copyWithin(0, TRAIL_MAX / 2); t.ys.copyWithin(0, TRAIL_MAX / 2); t.n = TRAIL_MAX / 2; }
        t.xs[t.n] = v.pose.x_m; t.ys[t.n] = v.pose.y_m; t.n++;
      }
    }
    for (const id of [...this.vehicles.keys()]) if (!seen.has(id)) { this.vehicles.delete(id); this.trails.delete(id); }
    const badge = $('run-badge');
    badge.textContent = this.runId ? `${d.run_status} · ${this.runId}` : 'idle';
    badge.className = `chip chip-${this.runId ? d.run_status : 'idle'}`;
    $('sim-time').textContent = `t = ${fmt(d.sim_time_s, 1)} s`;
    $('cancel-btn').hidden = !(this.runId && (d.run_status === 'running' || d.run_status === 'queued'));
    this.renderOtherRuns(d.runs || []);
    this.zones.setStreamZones(d.runs);
    this.renderAlarm(d);
    if ((!this.selected || !this.vehicles.has(this.selected)) && d.vehicles.length) this.select(d.vehicles[0].id);
    this.updateScene();
    const now = performance.now();
    this.record(d);
    if (now - this.lastTable > 250) { this.lastTable = now; this.renderTable(false); this.drawLivePlots(); }
  }

  // Runs beside the newest one (several runs on disjoint vehicles): a chip each, with its cancel.
  renderOtherRuns(runs) {
    const others = runs.filter((r) => r.run_id && r.run_id !== this.runId);
    const key = others.map((r) => `${r.run_id}:${r.status}:${r.paused}`).join('|');
    if (key === this.otherRunsKey) return;
    this.otherRunsKey = key;
    const box = $('other-runs');
    box.replaceChildren(...others.map((r) => {
      const active = r.status === 'running' || r.status === 'queued';
      const x = el('button', { type: 'button', class: 'chip-x', title: `cancel ${r.run_id}`, 'aria-label': `cancel ${r.run_id}` }, '×');
      x.addEventListener('click', () => this.cancel(r.run_id));
      x.hidden = !active;
      return el('span', { class: `chip chip-${r.status}`, 'data-run': r.run_id,
        title: `${r.scenario}: ${(r.vehicle_ids || []).join(', ')}` }, `${r.paused ? 'paused' : r.status} · ${r.run_id} `, x);
    }));
  }

  onEvent(e) {
    if (e.kind === 'state_change' && ['succeeded', 'failed', 'canceled', 'aborted'].includes(e.detail))
      this.app.notice(`Run ${e.run_id} ${e.detail}.`);
  }

  setRadii(sc) { for (const v of sc.vehicles || []) this.radii.set(v.id, v.body_radius_m || 0.15); }

  async loadWorld(name) {
    try {
      const sc = await get(`/scenarios/${encodeURIComponent(name)}`);
      this.setRadii(sc);
      if (!this.scenarioDoc) { $('f-scenario').value = name; this.fillForm(sc); }
      this.updateScene();
    } catch (e) { /* scenario vanished: keep the last world */ }
  }

  async loadScenarios() {
    try {
      const { scenarios } = await get('/scenarios');
      const sel = $('f-scenario'), keep = sel.value;
      sel.replaceChildren(...scenarios.map((s) => el('option', { value: s.name, text: s.name, title: s.description })));
      sel.value = keep || (scenarios.find((s) => s.default) || scenarios[0] || {}).name || '';
      this.loadSaved();
    } catch (e) { /* offline: the form keeps its options */ }
  }

  select(id) {
    this.selected = id;
    this.vfh = null;
    $('vfh-vehicle').textContent = id || '—';
    this.app.stream && this.app.stream.watchVfh(id);
    this.renderTable(false);
    this.drawVfh();
    this.updateScene();
    this.drawLivePlots();
  }

  drawVfh() {
    const v = this.vehicles.get(this.selected);
    drawVfh($('vfh-canvas'), this.vfh && this.vfh.vehicle_id === this.selected ? this.vfh : (this.selected ? {} : null),
      v ? v.pose.theta_rad : null);
  }

  activeRun() { return !!(this.runId && ['running', 'queued'].includes(this.runStatus)); }

  // The world on the map: the active run's, else the dispatch form's scenario's; with its site
  // map (fetched once per map) and the route the leader drives or would drive.
  showWorld() {
    const active = this.activeRun() && this.runWorld;
    const world = active ? this.runWorld : (this.scenarioDoc && this.scenarioDoc.world);
    if (!world) return;
    this.map.setWorld(world);
    const name = world.map || null;
    this.siteName = name;
    if (!name) this.map.setSite(null);
    else siteMap(name).then((m) => { if (this.siteName === name) this.map.setSite(m); });
    if (active) {
      this.routePreview.request(null);
      this.map.setRoute(this.runRoute);
      $('route-status').hidden = true;
    } else {
      this.routePreview.reset();
    }
    this.updateScene();
  }

  // The preview's answer: the route drawn, its length or the 422's detail beside the waypoints.
  showRoute(r, err) {
    const status = $('route-status');
    if (this.activeRun()) return;
    this.map.setRoute(r ? r.points : null);
    for (const li of $('wp-list').querySelectorAll('li.route-bad')) li.classList.remove('route-bad', 'invalid');
    status.classList.toggle('bad', !!err);
    if (err) {
      const e = err.errors[0] || { detail: err.message };
      const wp = /^\/waypoints\/(\d+)/.exec(String(e.pointer || ''));
      const li = wp && $('wp-list').children[Number(wp[1])];
      if (li) li.classList.add('route-bad', 'invalid');
      status.textContent = `no route${wp ? ` to waypoint ${Number(wp[1]) + 1}` : ''}: ${e.detail}`;
    } else {
      status.textContent = r ? `planned route: ${fmt(r.length_m, 1)} m, clearance ${fmt(r.footprint_radius_m, 2)} m` : '';
    }
    status.hidden = !status.textContent;
  }

  // The form's mission, previewed when its scenario has a site map and no run is active.
  previewRoute() {
    const world = this.scenarioDoc && this.scenarioDoc.world;
    const wanted = !this.activeRun() && world && world.map && this.map.waypoints.length;
    this.routePreview.request(wanted ? this.buildMission() : null);
  }

  // The vehicles shown (map and table): the stream's, or, idle on another scenario than the one
  // the server shows, that scenario's vehicles where they start (in the stream's JSON shape).
  shownVehicles() {
    const doc = this.scenarioDoc;
    if (this.activeRun() || !doc || !doc.name || !this.scenarioName || doc.name === this.scenarioName || doc.name === this.runScenario)
      return this.vehicles;
    const role = (id) => (id === $('f-leader').value ? 'leader' : this.formFollowers.has(id) ? 'follower' : 'idle');
    return new Map((doc.vehicles || []).map((v) => [v.id, { id: v.id, role: role(v.id), source: v.source || 'sim',
      pose: { x_m: v.pose[0], y_m: v.pose[1], theta_rad: v.pose[2] || 0 }, velocity: { v_mps: 0 }, formation_error_m: 0 }]));
  }

  // Everything the map shows, rebuilt from the latest state (cheap: a few arrays).
  updateScene() {
    const vs = [];
    const shown = this.shownVehicles();
    if (shown !== this.vehicles) this.renderTable(false, shown);
    for (const v of shown.values())
      vs.push({ id: v.id, role: v.role, x: v.pose.x_m, y: v.pose.y_m, theta: v.pose.theta_rad, radius: this.radii.get(v.id),
        lost: !this.connected || (v.link && v.link.state === 'lost'),
        lastSeen: v.last_seen_ms ? new Date(v.last_seen_ms).toLocaleTimeString() : null });
    const sc = this.map.scene;
    sc.vehicles = vs; sc.trails = this.trails; sc.selected = this.selected;
    const w = this.map.world;
    if (w) for (const o of w.dynamic_obstacles || []) o.now = dynamicPosition(o, this.runId ? this.simTime : 0);
    const vfhOk = this.vfh && this.vfh.vehicle_id === this.selected;
    sc.steering = vfhOk ? this.vfh.steering_rad : null;
    sc.target = vfhOk ? this.vfh.target_rad : null;
    const scan = vfhOk && this.vfh.scan;
    sc.beams = scan && scan.ranges_cm ? { angleMin: scan.angle_min_rad, step: scan.angle_step_rad, rangeMax: scan.range_max_m,
      ranges: scan.ranges_cm.map((r) => (r == null ? null : r / 100)) } : null;
    // Slots and links: the active run's mission, else the mission being edited (a preview, whose
    // slots are draggable handles when the shape is custom).
    const active = this.runId && ['running', 'queued'].includes(this.runStatus) && this.runMission;
    const m = active ? this.runMission : (this.scenarioDoc ? this.formMissionPreview() : this.runMission);
    this.map.onSlotDragged = !active && $('f-shape').value === 'custom' ? (i, x, y) => this.dragSlot(i, x, y) : null;
    sc.links = []; sc.slots = [];
    if (m && m.leader) {
      const byId = new Map(vs.map((v) => [v.id, v]));
      const leader = byId.get(m.leader);
      sc.links = topologyEdges(m);
      const offs = this.slotOffsets(m, active ? this.runScenario : $('f-scenario').value);
      if (leader && offs) sc.slots = slotsInWorld(leader, offs);
    }
    const rep = this.scenarioDoc && this.scenarioDoc.params && this.scenarioDoc.params.repulsion;
    sc.rings = rep ? { r_in: rep.r_in_m, r_out: rep.r_out_m } : null;
    this.previewRoute();
    this.map.invalidate();
  }

  renderTable(force, shown = this.shownVehicles()) {
    const tb = $('veh-table').tBodies[0];
    const ids = [...shown.keys()];
    if (force || tb.rows.length !== ids.length || ids.some((id, i) => tb.rows[i].dataset.id !== id)) {
      tb.replaceChildren(...ids.map((id) => el('tr', { 'data-id': id },
        el('td', { class: 'mono' }), el('td'), el('td'), el('td'), el('td', { class: 'num' }), el('td', { class: 'num' }))));
    }
    ids.forEach((id, i) => {
      const v = shown.get(id), tr = tb.rows[i], c = tr.cells;
      const state = !this.connected ? 'lost' : ({ up: 'ok' }[v.link && v.link.state] || (v.link && v.link.state) || 'ok');
      tr.classList.toggle('selected', id === this.selected);
      tr.classList.toggle('lost', state !== 'ok');
      c[0].textContent = id;
      if (c[1].dataset.role !== v.role) { c[1].dataset.role = v.role; c[1].replaceChildren(el('span', { class: `role role-${v.role}`, text: v.role })); }
      c[2].textContent = { sim: 'sim', mavlink: 'MAVLink', json: 'JSON UDP' }[v.source] || v.source;
      c[3].textContent = state === 'ok' ? 'ok' : `${state} · ${v.last_seen_ms ? new Date(v.last_seen_ms).toLocaleTimeString() : '?'}`;
      c[3].className = `link-${state}`;
      c[4].textContent = fmt(v.velocity.v_mps, 2);
      c[5].textContent = v.role === 'follower' ? fmt(v.formation_error_m, 2) : '—';
    });
    $('veh-count').textContent = `${ids.length} · ${this.runId ? this.runStatus : 'idle'}`;
  }

  // ---- formation slots: computed by the server --------------------------------------------------
  // The follower slots of mission m (leader frame) as POST /formations/preview computes them (the
  // simulator's own functions), asked once per distinct mission; until the answer, the previous
  // one is shown. Custom offsets with fixed assignment are the slots themselves (slot k for
  // follower k), so a dragged slot follows the pointer without a round trip.
  slotOffsets(m, scenario) {
    const f = m.formation || {};
    if (f.shape === 'custom' && f.assignment !== 'optimal') return f.offsets || [];
    const body = { leader: m.leader, followers: m.followers || [], formation: f };
    if (scenario) body.scenario = scenario;
    if (m.topology) body.topology = m.topology;
    const key = JSON.stringify(body), p = this.preview;
    if (key !== p.key && key !== p.pending) {
      p.pending = key;
      post('/formations/preview', body).then((r) => {
        if (p.pending !== key) return;
        Object.assign(p, { key, slots: r.slots, pending: null });
        if (f.shape !== 'custom') p.shapeSlots = r.shape_slots;
        this.syncCustom();
        this.updateScene();
      }, () => { if (p.pending === key) Object.assign(p, { key, slots: null, pending: null }); });
    }
    return p.slots;
  }

  // ---- custom formation: offsets dragged on the map -------------------------------------------
  // One [x, y] offset per follower in the leader's frame (m, x ahead, y left), started from the
  // slots of the shape shown before "custom" was chosen (the server's preview of it; a follower
  // beyond those waits for the preview of the shape with it); the slots on the map become
  // draggable handles.
  syncCustom() {
    const custom = $('f-shape').value === 'custom';
    const n = this.formMissionFollowers().length;
    if (custom) {
      const base = this.preview.shapeSlots || [], offs = this.customOffsets;
      while (offs.length < Math.min(n, base.length)) offs.push(base[offs.length].map(round2));
      if (offs.length > n) offs.length = n;
      if (offs.length < n) this.slotOffsets({ ...this.formMissionPreview(), formation: this.lastShapeFormation() }, $('f-scenario').value);
    } else {
      this.lastShape = $('f-shape').value;
    }
    $('f-spacing').disabled = custom;
  }

  // The formation last chosen before "custom" (its slots start the custom offsets).
  lastShapeFormation() {
    const spacing = Number($('f-spacing').value) || 1.5;
    return { shape: this.lastShape || 'triangle', spacing_m: spacing, assignment: $('f-assignment').value };
  }

  dragSlot(i, x, y) {
    const leader = this.vehicles.get($('f-leader').value);
    if (!leader) return;
    const dx = x - leader.pose.x_m, dy = y - leader.pose.y_m, c = Math.cos(leader.pose.theta_rad), s = Math.sin(leader.pose.theta_rad);
    this.customOffsets[i] = [round2(c * dx + s * dy), round2(-s * dx + c * dy)];
    this.updateScene();
  }

  formMissionFollowers() {
    const leader = $('f-leader').value;
    const order = ((this.scenarioDoc || {}).vehicles || []).map((v) => v.id);
    return order.filter((id) => id !== leader && (this.formFollowers || new Set()).has(id));
  }

  formFormation() {
    const assignment = $('f-assignment').value;
    return $('f-shape').value === 'custom' ? { shape: 'custom', offsets: this.customOffsets.map((o) => [o[0], o[1]]), assignment }
      : { shape: $('f-shape').value, spacing_m: this.num('f-spacing'), assignment };
  }

  // ---- dispatch form --------------------------------------------------------------------------
  initForm() {
    $('f-scenario').addEventListener('change', async (e) => {
      try { this.fillForm(await get(`/scenarios/${encodeURIComponent(e.target.value)}`)); } catch (err) { this.showErrors(err); }
    });
    for (const id of ['f-shape', 'f-spacing', 'f-leader', 'f-assignment']) $(id).addEventListener('input', () => { if (id === 'f-leader') this.renderFollowers(); this.syncCustom(); this.updateScene(); });
    this.customOffsets = [];
    $('wp-edit').addEventListener('click', () => this.setEditing(!this.map.editing));
    $('wp-clear').addEventListener('click', () => { this.map.waypoints.length = 0; this.map.defaultWaypoints = false; this.renderWaypoints(); this.updateScene(); });
    $('f-speed').addEventListener('input', () => this.updateScene());
    $('dispatch').addEventListener('submit', (e) => { e.preventDefault(); this.dispatch(this.dispatchBody()); });
    $('cancel-btn').addEventListener('click', () => this.cancel());
    $('resume-btn').addEventListener('click', () => this.resume());
    $('save-btn').addEventListener('click', () => this.save());
    $('saved-missions').addEventListener('change', (e) => this.loadSavedMission(e.target.value));
  }

  setEditing(on) {
    this.map.setEditing(on);
    $('wp-edit').setAttribute('aria-pressed', String(on));
    $('wp-edit').textContent = on ? 'Done' : 'Edit on map';
    $('map-hint').hidden = !on;
  }

  fillForm(sc, mission) {
    this.scenarioDoc = sc;
    this.loadedMission = null;
    const m = mission || sc.mission || {};
    $('dispatch-scenario').textContent = sc.name || '';
    const ids = (sc.vehicles || []).map((v) => v.id);
    $('f-leader').replaceChildren(...ids.map((id) => el('option', { value: id, text: id })));
    $('f-leader').value = m.leader || ids[0] || '';
    this.formFollowers = new Set(m.followers || ids.filter((id) => id !== m.leader));
    this.renderFollowers();
    const f = m.formation || {};
    $('f-shape').value = f.shape || 'triangle';
    this.customOffsets = f.shape === 'custom' ? (f.offsets || []).map((o) => [o[0], o[1]]) : [];
    $('f-spacing').value = f.spacing_m != null ? f.spacing_m : 1.5;
    $('f-assignment').value = f.assignment === 'optimal' ? 'optimal' : 'fixed';
    $('f-speed').value = m.speed_mps != null ? m.speed_mps : 0.6;
    this.map.waypoints.splice(0, this.map.waypoints.length, ...(m.waypoints || []).map((p) => [p[0], p[1]]));
    this.map.defaultWaypoints = !mission;  // the scenario's own route: the first click replaces it
    this.renderWaypoints();
    this.renderParams(sc.params || {}, (mission && mission.params) || {});
    this.syncCustom();
    this.clearErrors();
    this.showWorld();
  }

  renderFollowers() {
    const ids = (this.scenarioDoc && this.scenarioDoc.vehicles || []).map((v) => v.id).filter((id) => id !== $('f-leader').value);
    const chips = ids.map((id) => el('label', {},
      el('input', { type: 'checkbox', value: id, checked: this.formFollowers.has(id),
        onchange: (e) => { if (e.target.checked) this.formFollowers.add(id); else this.formFollowers.delete(id); this.syncCustom(); this.updateScene(); count(); } }), id));
    const summary = el('summary');
    const count = () => { summary.textContent = `${ids.filter((id) => this.formFollowers.has(id)).length} of ${ids.length} selected`; };
    count();
    // Many vehicles: the chips fold away behind a count.
    $('f-followers').replaceChildren(...(ids.length > 12 ? [el('details', { class: 'chips-many' }, summary, el('div', { class: 'chips' }, ...chips))] : chips));
  }

  renderWaypoints() {
    const list = $('wp-list');
    list.replaceChildren(...this.map.waypoints.map(([x, y], i) => el('li', { 'data-pointer': `/mission/waypoints/${i}` },
      `(${fmt(x, 2)}, ${fmt(y, 2)}) m `,
      el('button', { type: 'button', title: 'remove', text: '×', onclick: () => { this.map.waypoints.splice(i, 1); this.map.defaultWaypoints = false; this.renderWaypoints(); this.updateScene(); } }))));
    if (!this.map.waypoints.length) list.append(el('li', { class: 'muted', text: 'none: click “Edit on map”, then click on the map' }));
  }

  renderParams(params, overrides) {
    const body = $('params-body');
    body.replaceChildren();
    for (const [group, vals] of Object.entries(params)) {
      if (!vals || typeof vals !== 'object') continue;
      const fs = el('fieldset', {}, el('legend', { text: group }));
      for (const [k, v] of Object.entries(vals)) {
        if (typeof v === 'object') continue;
        const cur = overrides[group] && overrides[group][k] !== undefined ? overrides[group][k] : v;
        const input = el('input', { type: typeof v === 'number' ? 'number' : 'text', step: 'any', value: String(cur),
          'data-group': group, 'data-key': k, 'data-default': String(v), 'data-kind': typeof v });
        input.addEventListener('input', () => input.classList.toggle('changed', input.value !== input.dataset.default));
        input.classList.toggle('changed', String(cur) !== String(v));
        fs.append(el('label', { class: 'field', 'data-pointer': `/mission/params/${group}/${k}` }, k, input, el('span', { class: 'err' })));
      }
      body.append(fs);
    }
  }

  // A number field's value; text the server will reject (at this field) when it is not a number.
  num(id) { const s = $(id).value.trim(); const v = Number(s); return s !== '' && isFinite(v) ? v : s; }

  formMissionPreview() {
    const leader = $('f-leader').value, followers = this.formMissionFollowers();
    const m = { leader, followers, formation: this.formFormation() };
    if (!this.topologyFits(leader, followers)) m.topology = { adjacency: [] };
    return m;
  }

  // The scenario's topology only fits its own leader and follower list.
  topologyFits(leader, followers) {
    const base = (this.scenarioDoc || {}).mission || {};
    return JSON.stringify(base.followers) === JSON.stringify(followers) && base.leader === leader;
  }

  buildMission() {
    const sc = this.scenarioDoc || {};
    const leader = $('f-leader').value;
    const order = (sc.vehicles || []).map((v) => v.id);
    const followers = order.filter((id) => id !== leader && this.formFollowers.has(id));
    const m = { scenario: $('f-scenario').value, leader, followers,
      formation: this.formFormation(),
      waypoints: this.map.waypoints.map((p) => [p[0], p[1]]), speed_mps: this.num('f-speed') };
    // Another leader or follower list than the scenario's: ask for a star.
    if (!this.topologyFits(leader, followers)) m.topology = { adjacency: [] };
    const params = {};
    for (const input of $('params-body').querySelectorAll('input')) {
      if (input.value === input.dataset.default) continue;
      const { group, key, kind } = input.dataset;
      const n = Number(input.value);
      (params[group] ||= {})[key] = kind === 'number' && input.value.trim() !== '' && isFinite(n) ? n
        : kind === 'boolean' ? input.value === 'true' : input.value;
    }
    if (Object.keys(params).length) m.params = params;
    return m;
  }

  // A saved mission loaded and not edited since is dispatched by its id ({"mission_id"}), so the
  // run records which saved mission it came from; anything edited goes inline.
  dispatchBody() {
    const m = this.buildMission();
    const l = this.loadedMission;
    return l && JSON.stringify(m) === l.built ? { mission_id: l.id } : { mission: m };
  }

  clearErrors() {
    for (const f of document.querySelectorAll('#dispatch .field.invalid, #wp-list li.invalid')) f.classList.remove('invalid');
    for (const e of document.querySelectorAll('#dispatch .err')) e.textContent = '';
    $('err-root').hidden = true; $('dispatch-ok').hidden = true;
    this.map.invalidWaypoints.clear(); this.map.invalidate();
  }

  // problem+json: each error at the field whose data-pointer is the longest prefix of its pointer.
  showErrors(err) {
    this.clearErrors();
    const fields = [...document.querySelectorAll('#dispatch .field[data-pointer]')];
    const root = [];
    const errors = err instanceof ApiError && err.errors.length ? err.errors : null;
    if (!errors) { root.push(err instanceof ApiError ? `${err.problem.title || 'Error'} (${err.status}): ${err.message}` : String(err.message || err)); }
    for (const e of errors || []) {
      const p = String(e.pointer || '');
      let best = null;
      for (const f of fields) {
        const fp = f.dataset.pointer;
        if (fp && (p === fp || p.startsWith(fp + '/')) && (!best || fp.length > best.dataset.pointer.length)) best = f;
      }
      const wp = /^\/mission\/waypoints\/(\d+)/.exec(p);
      if (wp) {
        this.map.invalidWaypoints.add(Number(wp[1]));
        const li = $('wp-list').children[Number(wp[1])]; if (li) li.classList.add('invalid');
      }
      if (best) {
        best.classList.add('invalid');
        const span = best.querySelector(':scope > .err');
        span.textContent = (span.textContent ? span.textContent + '; ' : '') + (wp ? `waypoint ${Number(wp[1]) + 1}: ` : '') + e.detail;
        if (best.closest('details')) best.closest('details').open = true;
      } else {
        root.push(`${p || '(request)'}: ${e.detail}`);
      }
    }
    if (root.length) { $('err-root').textContent = root.join('\n'); $('err-root').hidden = false; }
    this.map.invalidate();
  }

  async authed(fn) {
    try { return await fn(); } catch (e) {
      if (e instanceof ApiError && (e.status === 401 || e.status === 403) && await this.app.askToken()) return fn();
      throw e;
    }
  }

  async dispatch(body) {
    this.clearErrors();
    $('dispatch-btn').disabled = true;
    try {
      const run = await this.authed(() => post('/runs', body, { headers: { 'Idempotency-Key': `web-${Date.now()}-${Math.random().toString(36).slice(2, 8)}` } }));
      this.setEditing(false);
      const ok = $('dispatch-ok');
      ok.replaceChildren('Dispatched ', el('a', { href: `#/run/${run.id}`, text: run.id, class: 'mono' }), ` (${run.status}).`);
      ok.hidden = false;
    } catch (e) { this.showErrors(e); } finally { $('dispatch-btn').disabled = false; }
  }

  // The watchdog made visible: stale / lost external vehicles and a paused run, with Resume.
  renderAlarm(d) {
    const bad = d.vehicles.filter((v) => v.link && (v.link.state === 'stale' || v.link.state === 'lost'));
    const active = this.runId && d.run_status === 'running';
    const parts = bad.map((v) => `${v.id} link ${v.link.state}` +
      (v.last_seen_ms ? ` (last seen ${new Date(v.last_seen_ms).toLocaleTimeString()})` : ''));
    if (active && d.paused) parts.unshift('Run paused: every vehicle told to stop');
    if (active && d.paused && this.resumeError && Date.now() < this.resumeError.until) parts.push(`resume refused: ${this.resumeError.text}`);
    $('alarm').hidden = parts.length === 0;
    $('alarm').className = `alarm${(active && d.paused) || bad.some((v) => v.link.state === 'lost') ? ' alarm-bad' : ''}`;
    $('alarm-text').textContent = parts.join(' · ');
    $('resume-btn').hidden = !(active && d.paused);
  }

  async resume() {
    if (!this.runId) return;
    try {
      await this.authed(() => post(`/runs/${encodeURIComponent(this.runId)}/resumption`));
      this.resumeError = null;
    } catch (e) {
      // Refused (409: a vehicle is still lost): said in the alarm itself for a few seconds.
      this.resumeError = { text: e instanceof ApiError ? e.message : String(e.message || e), until: Date.now() + 6000 };
    }
  }

  async cancel(runId = this.runId) {
    if (!runId) return;
    try { await this.authed(() => post(`/runs/${encodeURIComponent(runId)}/cancellation`)); } catch (e) { this.showErrors(e); }
  }

  async save() {
    const m = this.buildMission();
    const name = `${m.scenario} · ${m.leader}+${m.followers.length} · ${m.waypoints.length} wp`;
    try {
      const rec = await this.authed(() => post('/missions', { ...m, name }));
      this.clearErrors();
      $('dispatch-ok').textContent = `Saved mission “${rec.name}” (${rec.id}).`; $('dispatch-ok').hidden = false;
      this.loadSaved();
    } catch (e) {
      // POST /missions reports pointers relative to the definition; re-root them at /mission.
      if (e instanceof ApiError) e.errors = e.errors.map((x) => ({ ...x, pointer: '/mission' + (x.pointer || '') }));
      this.showErrors(e);
    }
  }

  async loadSaved() {
    try {
      const { missions } = await get('/missions');
      this.saved = new Map(missions.map((m) => [m.id, m]));
      $('saved-missions').replaceChildren(el('option', { value: '', text: `saved missions (${missions.length})…` }),
        ...missions.map((m) => el('option', { value: m.id, text: m.name })));
    } catch (e) { /* keep the list */ }
  }

  async loadSavedMission(id) {
    const rec = this.saved && this.saved.get(id);
    if (!rec) return;
    const def = rec.definition;
    try {
      const sc = await get(`/scenarios/${encodeURIComponent(def.scenario || this.scenarioName)}`);
      $('f-scenario').value = sc.name;
      this.fillForm(sc, { ...sc.mission, ...def });
      this.loadedMission = { id: rec.id, built: JSON.stringify(this.buildMission()) };
      $('dispatch-ok').textContent = `Loaded “${rec.name}” (${rec.id}): Dispatch sends it by id; once edited, as edited.`; $('dispatch-ok').hidden = false;
    } catch (e) { this.showErrors(e); }
    $('saved-missions').value = '';
  }
}

