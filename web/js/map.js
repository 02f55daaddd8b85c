// The 2D map renderer shared by the live view and the replay: world frame ENU in metres, pan
// (drag) and zoom (wheel, around the cursor), axes labelled in metres. Drawing happens in one
// requestAnimationFrame after invalidate(), so 20 Hz updates for 100 vehicles cost one frame each.
// Under the live grid: the site map (js/site.js); over it the leader's planned route. An overlay
// (js/zones.js: the operator zones and their editor) draws over the obstacles and, while it
// takes a press (down() true), gets the pointer before the map.
import { ROLE_COLORS, niceStep, fmt } from './util.js';

const MARGIN_L = 46, MARGIN_B = 24;

export class MapView {
  constructor(canvas, { onWorldClick, onWaypointsChanged, onPick, onCursor } = {}) {
    this.canvas = canvas;
    this.ctx = canvas.getContext('2d');
    this.world = null;             // {bounds, obstacles, dynamic_obstacles}
    this.gridCanvas = null;        // occupancy certainty as an image, one pixel per cell
    this.grid = null;
    this.view = { cx: 0, cy: 0, s: 20 };
    this.fitted = false;
    this.scene = { vehicles: [], trails: new Map(), links: [], slots: [], rings: null, selected: null, steering: null,
      target: null, ghosts: [] };
    this.waypoints = [];           // [[x, y]] of the mission being edited / replayed
    // True while the waypoints are the scenario's defaults: the first click replaces them.
    this.defaultWaypoints = false;
    this.site = null;              // the site map: {canvas, resolution_m, origin, width, height}
    this.route = null;             // [[x, y]] the leader's planned route (null: straight legs)
    this.invalidWaypoints = new Set();
    this.editing = false;
    this.overlay = null;           // {down, move, up, draw}: js/zones.js
    this.layers = { trails: true, links: true, slots: true, grid: true, rings: false, beams: true };
    this.frameTimes = [];          // ms spent in draw(), last 600 frames (read by the browser test)
    this.onWorldClick = onWorldClick; this.onWaypointsChanged = onWaypointsChanged; this.onPick = onPick;
    this.onCursor = onCursor;
    this._pending = false;
    this._drag = null;
    this._bind();
    new ResizeObserver(() => { this._resize(); }).observe(canvas);
    this._resize();
  }

  // Another world (other bounds) is fitted to the view; the same one keeps the user's pan and zoom.
  setWorld(world) {
    const key = JSON.stringify(world && world.bounds);
    if (key !== this.worldKey) { this.worldKey = key; this.fitted = false; }
    this.world = world; if (!this.fitted) this.fit(); this.invalidate();
  }
  // A new site map is fitted to the view as a new world is.
  setSite(site) {
    const fresh = (site && site.name) !== (this.site && this.site.name);
    this.site = site;
    if (fresh) this.fit();
    this.invalidate();
  }

  // The world's box: its bounds grown to cover the site map, as the simulator grows them.
  worldBox() {
    const b = this.world && this.world.bounds, m = this.site;
    if (!b) return null;
    if (!m) return b;
    const x1 = m.origin[0] + m.width * m.resolution_m, y1 = m.origin[1] + m.height * m.resolution_m;
    return { min_x_m: Math.min(b.min_x_m, m.origin[0]), min_y_m: Math.min(b.min_y_m, m.origin[1]),
      max_x_m: Math.max(b.max_x_m, x1), max_y_m: Math.max(b.max_y_m, y1) };
  }
  setRoute(points) { this.route = points && points.length >= 2 ? points : null; this.invalidate(); }

  // Grid JSON of the REST API / stream: u8 cells RLE-encoded as (count-1, value) pairs, base64.
  setGrid(g) {
    if (!g || !g.cells) { this.grid = null; this.gridCanvas = null; this.invalidate(); return; }
    const w = g.size.width, h = g.size.height;
    const raw = atob(g.cells);
    const c = this.gridCanvas && this.gridCanvas.width === w && this.gridCanvas.height === h
      ? this.gridCanvas : Object.assign(document.createElement('canvas'), { width: w, height: h });
    const cx = c.getContext('2d');
    const img = cx.createImageData(w, h);
    const d = img.data;
    let cell = 0, nonzero = 0;
    const pts = [];  // sparse grids (the usual case) draw as cells of at least 3 px
    for (let i = 0; i + 1 < raw.length; i += 2) {
      const count = raw.charCodeAt(i) + 1, v = raw.charCodeAt(i + 1);
      if (v > 0) {
        for (let k = 0; k < count; k++) {
          const idx = cell + k, row = Math.floor(idx / w), col = idx - row * w;
          const p = ((h - 1 - row) * w + col) * 4;  // cells start at the lower-left; images at the top
          d[p] = 255; d[p + 1] = 110; d[p + 2] = 64; d[p + 3] = Math.round(v * 0.85);
          if (pts.length < 60000) pts.push(col, row, v);
        }
        nonzero += count;
      }
      cell += count;
    }
    cx.putImageData(img, 0, 0);
    this.gridCanvas = c;
    this.grid = { ...g, nonzero, pts: pts.length < 60000 ? pts : null };
    this.invalidate();
  }

  fit() {
    const b = this.worldBox();
    if (b) this.fitBox(b.min_x_m, b.min_y_m, b.max_x_m, b.max_y_m);
  }

  fitBox(x0, y0, x1, y1) {
    this._measure();
    const w = this.cssW - MARGIN_L - 20, h = this.cssH - MARGIN_B - 20;
    if (w <= 0 || h <= 0 || !(x1 > x0) || !(y1 > y0)) return;
    this.view.s = Math.min(w / (x1 - x0), h / (y1 - y0));
    this.view.cx = (x0 + x1) / 2;
    this.view.cy = (y0 + y1) / 2;
    this.fitted = true;
    this.invalidate();
  }

  setEditing(on) { this.editing = on; this.canvas.classList.toggle('editing', on); this.invalidate(); }

  invalidate() {
    if (this._pending) return;
    this._pending = true;
    requestAnimationFrame(() => { this._pending = false; this.draw(); });
  }

  // World <-> canvas (CSS pixels).
  sx(x) { return MARGIN_L + (this.cssW - MARGIN_L) / 2 + (x - this.view.cx) * this.view.s; }
  sy(y) { return (this.cssH - MARGIN_B) / 2 - (y - this.view.cy) * this.view.s; }
  wx(px) { return this.view.cx + (px - MARGIN_L - (this.cssW - MARGIN_L) / 2) / this.view.s; }
  wy(py) { return this.view.cy - (py - (this.cssH - MARGIN_B) / 2) / this.view.s; }
  /// Canvas CSS pixel of a world point (for the browser test's clicks).
  toScreen(x, y) { return [this.sx(x), this.sy(y)]; }

  _measure() {
    const r = this.canvas.getBoundingClientRect();
    const dpr = window.devicePixelRatio || 1;
    this.cssW = Math.max(1, r.width); this.cssH = Math.max(1, r.height);
    const pw = Math.round(this.cssW * dpr), ph = Math.round(this.cssH * dpr);
    if (this.canvas.width !== pw || this.canvas.height !== ph) { this.canvas.width = pw; this.canvas.height = ph; }
    this.dpr = dpr;
    return r.width > 1 && r.height > 1;
  }

  _resize() {
    const visible = this._measure();
    if (!visible) return;
    if (!this.fitted) { if (this.fitBoxPending) this.fitBox(...this.fitBoxPending); else this.fit(); }
    this.draw();
  }

  _bind() {
    const c = this.canvas;
    const pos = (e) => { const r = c.getBoundingClientRect(); return [e.clientX - r.left, e.clientY - r.top]; };
    c.addEventListener('wheel', (e) => {
      e.preventDefault();
      const [px, py] = pos(e);
      const x = this.wx(px), y = this.wy(py);
      this.view.s = Math.min(400, Math.max(2, this.view.s * Math.exp(-e.deltaY * 0.0015)));
      this.view.cx += x - this.wx(px); this.view.cy += y - this.wy(py);
      this.invalidate();
    }, { passive: false });
    c.addEventListener('pointerdown', (e) => {
      if (e.button !== 0) return;
      const [px, py] = pos(e);
      if (this.overlay && this.overlay.down(px, py)) { this._overlayPress = true; c.setPointerCapture(e.pointerId); this.invalidate(); return; }
      const wp = this.editing ? this._hitWaypoint(px, py) : -1;
      const slot = wp < 0 && this.onSlotDragged ? this._hitSlot(px, py) : -1;
      this._drag = { px, py, moved: false, wp, slot, cx: this.view.cx, cy: this.view.cy };
      c.setPointerCapture(e.pointerId);
    });
    c.addEventListener('pointermove', (e) => {
      const [px, py] = pos(e);
      if (this.onCursor) this.onCursor(this.wx(px), this.wy(py));
      if (this._overlayPress) { this.overlay.move(px, py); this.invalidate(); return; }
      const d = this._drag;
      if (!d) return;
      if (Math.hypot(px - d.px, py - d.py) > 4) d.moved = true;
      if (!d.moved) return;
      if (d.wp >= 0) {
        this.waypoints[d.wp] = [round2(this.wx(px)), round2(this.wy(py))];
        this.defaultWaypoints = false;
        this.onWaypointsChanged && this.onWaypointsChanged(this.waypoints);
      } else if (d.slot >= 0) {
        this.onSlotDragged(d.slot, this.wx(px), this.wy(py));
      } else {
        this.view.cx = d.cx - (px - d.px) / this.view.s; this.view.cy = d.cy + (py - d.py) / this.view.s;
      }
      this.invalidate();
    });
    c.addEventListener('pointerup', (e) => {
      if (this._overlayPress) { this._overlayPress = false; const [px, py] = pos(e); this.overlay.up(px, py, e); this.invalidate(); return; }
      const d = this._drag; this._drag = null;
      if (!d || d.moved) return;
      const [px, py] = pos(e);
      if (this.editing) {
        const p = [round2(this.wx(px)), round2(this.wy(py))];
        // The scenario's default route is shown, not extended: a click starts a new one.
        if (this.defaultWaypoints) this.waypoints.splice(0, this.waypoints.length, p);
        else if (d.wp >= 0) this.waypoints.splice(d.wp, 1);
        else this.waypoints.push(p);
        this.defaultWaypoints = false;
        this.onWaypointsChanged && this.onWaypointsChanged(this.waypoints);
        this.invalidate();
        return;
      }
      const v = this._hitVehicle(px, py);
      if (v && this.onPick) this.onPick(v.id);
      if (this.onWorldClick) this.onWorldClick(this.wx(px), this.wy(py));
    });
  }

  // A draggable slot (custom formation being edited): the caller sets onSlotDragged.
  _hitSlot(px, py) {
    const sl = this.scene.slots;
    for (let i = sl.length - 1; i >= 0; i--) if (Math.hypot(this.sx(sl[i].x) - px, this.sy(sl[i].y) - py) < 10) return i;
    return -1;
  }

  _hitWaypoint(px, py) {
    for (let i = this.waypoints.length - 1; i >= 0; i--) {
      const [x, y] = this.waypoints[i];
      if (Math.hypot(this.sx(x) - px, this.sy(y) - py) < 9) return i;
    }
    return -1;
  }

  _hitVehicle(px, py) {
    let best = null, bd = 14;
    for (const v of this.scene.vehicles) {
      const d = Math.hypot(this.sx(v.x) - px, this.sy(v.y) - py);
      if (d < bd) { bd = d; best = v; }
    }
    return best;
  }

  draw() {
    const t0 = performance.now();
    const ctx = this.ctx, W = this.cssW, H = this.cssH, s = this.view.s;
    ctx.setTransform(this.dpr, 0, 0, this.dpr, 0, 0);
    ctx.fillStyle = '#0b0f14';
    ctx.fillRect(0, 0, W, H);
    ctx.save();
    ctx.beginPath(); ctx.rect(MARGIN_L, 0, W - MARGIN_L, H - MARGIN_B); ctx.clip();
    this._drawGridLines(false);
    const b = this.worldBox();
    if (b) {
      ctx.fillStyle = '#10161d';
      ctx.fillRect(this.sx(b.min_x_m), this.sy(b.max_y_m), (b.max_x_m - b.min_x_m) * s, (b.max_y_m - b.min_y_m) * s);
      this._drawGridLines(true);
      this._drawSite();
      ctx.strokeStyle = '#3a4554'; ctx.lineWidth = 1.5;
      ctx.strokeRect(this.sx(b.min_x_m), this.sy(b.max_y_m), (b.max_x_m - b.min_x_m) * s, (b.max_y_m - b.min_y_m) * s);
    }
    if (this.layers.grid && this.gridCanvas && this.grid) {
      const g = this.grid, res = g.resolution_m;
      ctx.imageSmoothingEnabled = false;
      if (g.pts && res * s < 3) {
        const q = Math.max(3, res * s);
        for (let i = 0; i < g.pts.length; i += 3) {
          ctx.fillStyle = `rgba(255,110,64,${(g.pts[i + 2] / 255 * 0.9).toFixed(2)})`;
          ctx.fillRect(this.sx(g.origin.x_m + (g.pts[i] + 0.5) * res) - q / 2, this.sy(g.origin.y_m + (g.pts[i + 1] + 0.5) * res) - q / 2, q, q);
        }
      } else ctx.drawImage(this.gridCanvas, this.sx(g.origin.x_m), this.sy(g.origin.y_m + g.size.height * res),
        g.size.width * res * s, g.size.height * res * s);
    }
    this._drawObstacles();
    if (this.overlay) this.overlay.draw(ctx, this);
    const sc = this.scene;
    if (this.layers.trails) this._drawTrails();
    for (const gh of sc.ghosts) this._drawGhost(gh);
    this._drawWaypoints();
    if (this.layers.links) this._drawLinks();
    if (this.layers.slots) this._drawSlots();
    if (this.layers.rings && sc.rings) this._drawRings();
    this._drawSelected();
    this._drawVehicles();
    ctx.restore();
    this._drawAxes();
    const dt = performance.now() - t0;
    this.frameTimes.push(dt);
    this.frameCount = (this.frameCount || 0) + 1;
    if (this.frameTimes.length > 600) this.frameTimes.splice(0, this.frameTimes.length - 600);
  }

  // The site map, one image pixel per cell, its lower-left corner at the map's origin.
  _drawSite() {
    const m = this.site; if (!m) return;
    const ctx = this.ctx, s = this.view.s, res = m.resolution_m;
    ctx.save(); ctx.imageSmoothingEnabled = res * s < 1;
    ctx.drawImage(m.canvas, this.sx(m.origin[0]), this.sy(m.origin[1] + m.height * res), m.width * res * s, m.height * res * s);
    ctx.restore();
  }

  _drawGridLines(inside) {
    const ctx = this.ctx, W = this.cssW, H = this.cssH;
    const step = niceStep(90 / this.view.s);
    const x0 = this.wx(MARGIN_L), x1 = this.wx(W), y0 = this.wy(H - MARGIN_B), y1 = this.wy(0);
    ctx.strokeStyle = inside ? '#1c2430' : '#131922';
    ctx.lineWidth = 1;
    ctx.beginPath();
    for (let x = Math.ceil(x0 / step) * step; x <= x1; x += step) { const p = Math.round(this.sx(x)) + .5; ctx.moveTo(p, 0); ctx.lineTo(p, H); }
    for (let y = Math.ceil(y0 / step) * step; y <= y1; y += step) { const p = Math.round(this.sy(y)) + .5; ctx.moveTo(MARGIN_L, p); ctx.lineTo(W, p); }
    ctx.stroke();
  }

  _drawAxes() {
    const ctx = this.ctx, W = this.cssW, H = this.cssH;
    ctx.fillStyle = '#0d1117';
    ctx.fillRect(0, 0, MARGIN_L, H); ctx.fillRect(0, H - MARGIN_B, W, MARGIN_B);
    ctx.strokeStyle = '#3a4554'; ctx.beginPath();
    ctx.moveTo(MARGIN_L + .5, 0); ctx.lineTo(MARGIN_L + .5, H - MARGIN_B + .5); ctx.lineTo(W, H - MARGIN_B + .5); ctx.stroke();
    const step = niceStep(90 / this.view.s);
    const dec = step < 1 ? (step < 0.1 ? 2 : 1) : 0;
    ctx.fillStyle = '#8a96a6'; ctx.font = '11px ui-monospace, monospace';
    ctx.textAlign = 'center'; ctx.textBaseline = 'top';
    for (let x = Math.ceil(this.wx(MARGIN_L) / step) * step; x <= this.wx(W); x += step) {
      const p = this.sx(x); if (p < MARGIN_L + 12 || p > W - 52) continue;
      ctx.fillText(fmt(x, dec), p, H - MARGIN_B + 5);
      ctx.fillRect(Math.round(p), H - MARGIN_B, 1, 4);
    }
    ctx.textAlign = 'right'; ctx.textBaseline = 'middle';
    for (let y = Math.ceil(this.wy(H - MARGIN_B) / step) * step; y <= this.wy(0); y += step) {
      const p = this.sy(y); if (p > H - MARGIN_B - 8 || p < 22) continue;
      ctx.fillText(fmt(y, dec), MARGIN_L - 6, p);
      ctx.fillRect(MARGIN_L - 4, Math.round(p), 4, 1);
    }
    ctx.fillStyle = '#c3ccd7'; ctx.textAlign = 'left'; ctx.textBaseline = 'top';
    ctx.fillText('x [m]', W - 38, H - MARGIN_B + 5);
    ctx.fillText('y [m]', 6, 5);
    // scale bar
    const bar = niceStep(100 / this.view.s), bx = MARGIN_L + 12, by = H - MARGIN_B - 14;
    ctx.fillStyle = 'rgba(13,17,23,.7)'; ctx.fillRect(bx - 4, by - 14, bar * this.view.s + 8, 20);
    ctx.strokeStyle = '#c3ccd7'; ctx.lineWidth = 2; ctx.beginPath();
    ctx.moveTo(bx, by); ctx.lineTo(bx + bar * this.view.s, by); ctx.stroke();
    ctx.fillStyle = '#c3ccd7'; ctx.textAlign = 'center'; ctx.textBaseline = 'bottom';
    ctx.fillText(`${fmt(bar, dec)} m`, bx + bar * this.view.s / 2, by - 2);
  }

  _drawObstacles() {
    const w = this.world; if (!w) return;
    const ctx = this.ctx, s = this.view.s;
    ctx.fillStyle = '#4b5563'; ctx.strokeStyle = '#9aa5b4'; ctx.lineWidth = 1;
    for (const o of w.obstacles || []) {
      ctx.beginPath();
      if (o.type === 'circle') {
        ctx.arc(this.sx(o.center[0]), this.sy(o.center[1]), o.radius_m * s, 0, 2 * Math.PI);
        ctx.fill(); ctx.stroke();
      } else if (o.type === 'polygon') {
        o.vertices.forEach(([x, y], i) => (i ? ctx.lineTo(this.sx(x), this.sy(y)) : ctx.moveTo(this.sx(x), this.sy(y))));
        ctx.closePath(); ctx.fill(); ctx.stroke();
      } else if (o.type === 'wall') {
        ctx.save(); ctx.lineCap = 'butt'; ctx.strokeStyle = '#6b7686';
        ctx.lineWidth = Math.max(2, (o.thickness_m || 0.1) * s);
        ctx.moveTo(this.sx(o.from[0]), this.sy(o.from[1])); ctx.lineTo(this.sx(o.to[0]), this.sy(o.to[1]));
        ctx.stroke(); ctx.restore();
      }
    }
    // Moving obstacles: their path dashed; the current position when the caller computed it.
    for (const o of w.dynamic_obstacles || []) {
      ctx.save(); ctx.setLineDash([4, 4]); ctx.strokeStyle = '#b07cff'; ctx.beginPath();
      (o.path || []).forEach(([x, y], i) => (i ? ctx.lineTo(this.sx(x), this.sy(y)) : ctx.moveTo(this.sx(x), this.sy(y))));
      ctx.stroke(); ctx.restore();
      const p = o.now || (o.path && o.path[0]);
      if (p) {
        ctx.fillStyle = 'rgba(176,124,255,.55)'; ctx.strokeStyle = '#b07cff'; ctx.beginPath();
        ctx.arc(this.sx(p[0]), this.sy(p[1]), Math.max(3, o.radius_m * s), 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
      }
    }
  }

  _drawTrails() {
    const ctx = this.ctx;
    ctx.lineWidth = 1.5; ctx.lineJoin = 'round';
    for (const v of this.scene.vehicles) {
      const t = this.scene.trails.get(v.id);
      if (!t || t.n < 2) continue;
      ctx.strokeStyle = (ROLE_COLORS[v.role] || ROLE_COLORS.idle) + (v.lost ? '40' : '99');
      ctx.beginPath();
      ctx.moveTo(this.sx(t.xs[0]), this.sy(t.ys[0]));
      for (let i = 1; i < t.n; i++) ctx.lineTo(this.sx(t.xs[i]), this.sy(t.ys[i]));
      ctx.stroke();
    }
  }

  _drawGhost(g) {  // a compared run's trajectories
    const ctx = this.ctx;
    ctx.save(); ctx.setLineDash([5, 4]); ctx.lineWidth = 1.5; ctx.strokeStyle = g.color;
    for (const [, t] of g.trails) {
      if (t.n < 2) continue;
      ctx.beginPath(); ctx.moveTo(this.sx(t.xs[0]), this.sy(t.ys[0]));
      for (let i = 1; i < t.n; i++) ctx.lineTo(this.sx(t.xs[i]), this.sy(t.ys[i]));
      ctx.stroke();
    }
    ctx.restore();
  }

  _drawWaypoints() {
    const wps = this.waypoints; if (!wps.length) return;
    const ctx = this.ctx;
    const leader = this.scene.vehicles.find((v) => v.role === 'leader');
    ctx.save();
    if (this.route) {  // the planned route, solid: what the leader will drive
      ctx.strokeStyle = '#3fb950'; ctx.lineWidth = 2.5; ctx.lineJoin = 'round';
      ctx.beginPath();
      this.route.forEach(([x, y], i) => (i ? ctx.lineTo(this.sx(x), this.sy(y)) : ctx.moveTo(this.sx(x), this.sy(y))));
      ctx.stroke();
    } else {  // straight legs, dashed
      ctx.setLineDash([6, 5]); ctx.strokeStyle = this.editing ? '#4aa3ff' : '#4aa3ff88'; ctx.lineWidth = 1.5;
      ctx.beginPath();
      if (leader && this.editing) ctx.moveTo(this.sx(leader.x), this.sy(leader.y));
      else ctx.moveTo(this.sx(wps[0][0]), this.sy(wps[0][1]));
      for (const [x, y] of wps) ctx.lineTo(this.sx(x), this.sy(y));
      ctx.stroke();
    }
    ctx.restore();
    ctx.font = 'bold 10px system-ui, sans-serif'; ctx.textAlign = 'center'; ctx.textBaseline = 'middle';
    wps.forEach(([x, y], i) => {
      const bad = this.invalidWaypoints.has(i);
      ctx.fillStyle = bad ? '#f85149' : '#1f6feb'; ctx.strokeStyle = '#0b0f14'; ctx.lineWidth = 2;
      ctx.beginPath(); ctx.arc(this.sx(x), this.sy(y), 8, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
      ctx.fillStyle = '#fff'; ctx.fillText(String(i + 1), this.sx(x), this.sy(y) + .5);
    });
  }

  _drawLinks() {
    const ctx = this.ctx, byId = new Map(this.scene.vehicles.map((v) => [v.id, v]));
    ctx.save(); ctx.strokeStyle = 'rgba(255,179,71,.35)'; ctx.lineWidth = 1; ctx.setLineDash([2, 3]);
    ctx.beginPath();
    for (const [a, b] of this.scene.links) {
      const p = byId.get(a), q = byId.get(b); if (!p || !q) continue;
      ctx.moveTo(this.sx(p.x), this.sy(p.y)); ctx.lineTo(this.sx(q.x), this.sy(q.y));
    }
    ctx.stroke(); ctx.restore();
  }

  _drawSlots() {
    const ctx = this.ctx;
    ctx.strokeStyle = 'rgba(74,163,255,.8)'; ctx.lineWidth = 1.2;
    const editable = !!this.onSlotDragged;
    ctx.font = '10px system-ui, sans-serif'; ctx.textAlign = 'left'; ctx.textBaseline = 'middle';
    this.scene.slots.forEach((sl, i) => {
      const x = this.sx(sl.x), y = this.sy(sl.y), r = editable ? 7 : 5;
      ctx.beginPath(); ctx.moveTo(x - r, y); ctx.lineTo(x + r, y); ctx.moveTo(x, y - r); ctx.lineTo(x, y + r); ctx.stroke();
      ctx.beginPath(); ctx.arc(x, y, r + 2, 0, 2 * Math.PI); ctx.stroke();
      if (editable) { ctx.fillStyle = 'rgba(74,163,255,.9)'; ctx.fillText(sl.label || `slot ${i + 1}`, x + r + 4, y); }
    });
  }

  _drawRings() {
    const ctx = this.ctx, { r_in, r_out } = this.scene.rings, s = this.view.s;
    ctx.save(); ctx.lineWidth = 1;
    for (const v of this.scene.vehicles) {
      ctx.strokeStyle = 'rgba(248,81,73,.45)'; ctx.beginPath(); ctx.arc(this.sx(v.x), this.sy(v.y), r_in * s, 0, 2 * Math.PI); ctx.stroke();
      ctx.strokeStyle = 'rgba(210,153,34,.35)'; ctx.setLineDash([3, 3]);
      ctx.beginPath(); ctx.arc(this.sx(v.x), this.sy(v.y), r_out * s, 0, 2 * Math.PI); ctx.stroke(); ctx.setLineDash([]);
    }
    ctx.restore();
  }

  _drawSelected() {
    const sc = this.scene, v = sc.vehicles.find((q) => q.id === sc.selected);
    if (!v) return;
    const ctx = this.ctx, x = this.sx(v.x), y = this.sy(v.y), L = Math.max(40, 2.5 * this.view.s);
    ctx.save();
    ctx.strokeStyle = '#ffffff'; ctx.lineWidth = 1; ctx.setLineDash([3, 3]);
    ctx.beginPath(); ctx.arc(x, y, Math.max(12, (v.radius || 0.15) * this.view.s + 6), 0, 2 * Math.PI); ctx.stroke();
    ctx.setLineDash([]);
    const ray = (a, color, w) => {
      ctx.strokeStyle = color; ctx.lineWidth = w; ctx.beginPath(); ctx.moveTo(x, y);
      ctx.lineTo(x + Math.cos(a) * L, y - Math.sin(a) * L); ctx.stroke();
    };
    // The lidar scan (robot-frame beam angles, like the VFH+ angles below): returns as beams to
    // the hit point, beams without a return as a faint fan to the maximum range.
    const b = this.layers.beams !== false ? sc.beams : null;
    this.beamsDrawn = 0;
    if (b && b.ranges && b.ranges.length) {
      const s = this.view.s;
      ctx.lineWidth = 1;
      ctx.strokeStyle = 'rgba(240,136,62,0.10)'; ctx.beginPath();
      for (let k = 0; k < b.ranges.length; k++) {
        if (b.ranges[k] != null) continue;
        const a = v.theta + b.angleMin + k * b.step;
        ctx.moveTo(x, y); ctx.lineTo(x + Math.cos(a) * b.rangeMax * s, y - Math.sin(a) * b.rangeMax * s);
      }
      ctx.stroke();
      ctx.strokeStyle = 'rgba(240,136,62,0.55)'; ctx.fillStyle = '#f0883e'; ctx.beginPath();
      const hits = [];
      for (let k = 0; k < b.ranges.length; k++) {
        const r = b.ranges[k];
        if (r == null) continue;
        const a = v.theta + b.angleMin + k * b.step, hx = x + Math.cos(a) * r * s, hy = y - Math.sin(a) * r * s;
        ctx.moveTo(x, y); ctx.lineTo(hx, hy); hits.push(hx, hy);
      }
      ctx.stroke();
      for (let i = 0; i < hits.length; i += 2) ctx.fillRect(hits[i] - 1.5, hits[i + 1] - 1.5, 3, 3);
      this.beamsDrawn = hits.length / 2;
    }
    if (sc.target != null) ray(v.theta + sc.target, '#3fb950', 1.5);
    if (sc.steering != null) ray(v.theta + sc.steering, '#ff7b72', 2.5);
    ctx.restore();
  }

  _drawVehicles() {
    const ctx = this.ctx, s = this.view.s;
    ctx.font = '11px system-ui, sans-serif'; ctx.textAlign = 'left'; ctx.textBaseline = 'middle';
    const many = this.scene.vehicles.length > 30;
    for (const v of this.scene.vehicles) {
      const x = this.sx(v.x), y = this.sy(v.y);
      const r = Math.max(6, (v.radius || 0.15) * s);
      const c = v.lost ? '#5b6471' : (ROLE_COLORS[v.role] || ROLE_COLORS.idle);
      const ca = Math.cos(v.theta), sa = Math.sin(v.theta);
      // Body: a disc with a pointed nose along the heading.
      ctx.fillStyle = c; ctx.strokeStyle = '#0b0f14'; ctx.lineWidth = 1.5;
      ctx.beginPath();
      ctx.moveTo(x + ca * r * 1.6, y - sa * r * 1.6);
      ctx.arc(x, y, r, -v.theta + 0.9, -v.theta - 0.9 + 2 * Math.PI);
      ctx.closePath(); ctx.fill(); ctx.stroke();
      ctx.fillStyle = '#0b0f14'; ctx.beginPath(); ctx.arc(x, y, r * 0.35, 0, 2 * Math.PI); ctx.fill();
      if (!many || v.id === this.scene.selected || s > 40) {
        ctx.fillStyle = v.lost ? '#6b7686' : '#e6edf3';
        ctx.fillText(v.lost ? `${v.id} (last seen ${v.lastSeen || '?'})` : v.id, x + r + 5, y - r - 3);
      }
    }
  }
}

function round2(v) { return Math.round(v * 100) / 100; }
