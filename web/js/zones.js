// Operator zones on the live map (docs/zones.md): keep-out zones drawn with a red hatch, slow
// zones amber with their speed limit, each named; and the zone editor: a polygon drawn by clicking
// its vertices (click the first vertex, or Save, to close it), a circle by its centre and a point
// on its rim, vertices / centre / rim dragged, kind, speed limit and breach action chosen, saved
// with PUT /zones/{name} and removed with DELETE /zones/{name} (the token of js/api.js). The zones
// shown are those of the live worlds (the stream's `runs[].zones`) and the stored zones of the
// dispatch form's scenario, a stored zone replacing a streamed one of the same name (as a dispatch
// merges them). The editor is the map's overlay: MapView hands it the pointer first while a zone
// is being drawn or edited (a drag off the handles still pans the map).
import { api, get, ApiError } from './api.js';
import { el, fmt } from './util.js';

const $ = (id) => document.getElementById(id);
const KEEP = '#f85149', SLOW = '#d29922', HANDLE = 9;  // px: a handle is hit within this distance
const round2 = (v) => Math.round(v * 100) / 100;

let hatchPattern = null;
// Red diagonal lines on transparent, repeated: the keep-out fill.
function hatch(ctx) {
  if (hatchPattern) return hatchPattern;
  const c = Object.assign(document.createElement('canvas'), { width: 10, height: 10 });
  const x = c.getContext('2d');
  x.strokeStyle = 'rgba(248,81,73,.55)'; x.lineWidth = 2;
  x.beginPath(); x.moveTo(-2, 12); x.lineTo(12, -2); x.moveTo(-2, 2); x.lineTo(2, -2); x.moveTo(8, 12); x.lineTo(12, 8); x.stroke();
  hatchPattern = ctx.createPattern(c, 'repeat');
  return hatchPattern;
}

// The path of a zone's shape on the map (world → canvas through `map`).
function shapePath(ctx, map, shape) {
  ctx.beginPath();
  if (shape.type === 'circle') {
    ctx.arc(map.sx(shape.center[0]), map.sy(shape.center[1]), Math.max(1, shape.radius_m * map.view.s), 0, 2 * Math.PI);
  } else {
    shape.vertices.forEach(([x, y], i) => (i ? ctx.lineTo(map.sx(x), map.sy(y)) : ctx.moveTo(map.sx(x), map.sy(y))));
    ctx.closePath();
  }
}

function labelAt(shape) {
  if (shape.type === 'circle') return shape.center;
  const n = shape.vertices.length || 1;
  return [shape.vertices.reduce((a, v) => a + v[0], 0) / n, shape.vertices.reduce((a, v) => a + v[1], 0) / n];
}

// One zone: keep-out red hatch and solid outline, slow amber tint and dashed outline; its name
// (and a slow zone's limit) at its centre.
export function drawZone(ctx, map, z) {
  const keep = z.kind !== 'slow';
  ctx.save();
  shapePath(ctx, map, z.shape);
  ctx.fillStyle = keep ? 'rgba(248,81,73,.10)' : 'rgba(210,153,34,.16)';
  ctx.fill();
  if (keep) { ctx.fillStyle = hatch(ctx); ctx.fill(); }
  ctx.strokeStyle = keep ? KEEP : SLOW; ctx.lineWidth = 1.5;
  if (!keep) ctx.setLineDash([6, 4]);
  ctx.stroke();
  ctx.setLineDash([]);
  const [lx, ly] = labelAt(z.shape);
  ctx.font = 'bold 11px system-ui, sans-serif'; ctx.textAlign = 'center'; ctx.textBaseline = 'middle';
  const text = keep ? z.name : `${z.name} ≤ ${fmt(z.speed_limit_mps ?? 0.3, 2)} m/s`;
  ctx.lineWidth = 3; ctx.strokeStyle = 'rgba(11,15,20,.85)'; ctx.strokeText(text, map.sx(lx), map.sy(ly));
  ctx.fillStyle = keep ? '#ffb3ad' : '#f2cc60'; ctx.fillText(text, map.sx(lx), map.sy(ly));
  ctx.restore();
}

export class ZoneEditor {
  // `map`: the live MapView (this becomes its overlay); `scenario()`: the dispatch form's scenario.
  constructor(map, { scenario, notice }) {
    this.map = map; this.scenario = scenario; this.notice = notice;
    this.streamed = [];     // zones of the live worlds (runs[].zones)
    this.stored = [];       // GET /zones?scenario= of the form's scenario
    this.loadedFor = null;  // the scenario `stored` is of
    this.draft = null;      // {name, kind, speed_limit_mps, breach_action, shape, closed, existing}
    this.drag = null;       // {kind: 'vertex' | 'center' | 'rim', index}
    map.overlay = this;
    $('zone-new-polygon').addEventListener('click', () => this.begin('polygon'));
    $('zone-new-circle').addEventListener('click', () => this.begin('circle'));
    $('zone-cancel').addEventListener('click', () => this.end());
    $('zone-delete').addEventListener('click', () => this.remove());
    $('zone-kind').addEventListener('change', () => this.syncForm());
    $('zone-form').addEventListener('submit', (e) => { e.preventDefault(); this.save(); });
    $('zone-list').addEventListener('click', (e) => {
      const li = e.target.closest('li[data-name]');
      if (li) this.edit(li.dataset.name);
    });
    $('f-scenario').addEventListener('change', () => this.load());
  }

  // ---- the zones shown --------------------------------------------------------------------------
  // The stream's worlds (the vehicles message's `runs`): their zones, once per change.
  setStreamZones(runs) {
    const zones = (runs || []).flatMap((r) => r.zones || []);
    const key = JSON.stringify(zones);
    if (key !== this.streamKey) { this.streamKey = key; this.streamed = zones; this.map.invalidate(); }
    if (this.scenario() && this.scenario() !== this.loadedFor && !this.loading) this.load();
  }

  shown() {
    const names = new Set(this.stored.map((z) => z.name));
    if (this.draft && this.draft.existing) names.add(this.draft.existing);
    return [...this.streamed.filter((z) => !names.has(z.name)), ...this.stored.filter((z) => !this.draft || z.name !== this.draft.existing)];
  }

  async load() {
    const name = this.scenario();
    if (!name) return;
    this.loading = true;
    try {
      const r = await get(`/zones?scenario=${encodeURIComponent(name)}`);
      if (this.scenario() !== name) return;
      this.stored = r.zones || [];
      this.loadedFor = name;
      this.renderList();
      this.map.invalidate();
    } catch (e) { /* offline: keep the last list */ } finally { this.loading = false; }
  }

  renderList() {
    $('zone-scenario').textContent = this.loadedFor || '';
    const list = $('zone-list');
    list.replaceChildren(...this.stored.map((z) => el('li', { 'data-name': z.name, class: `zone-item zone-${z.kind}`,
      title: 'edit this zone' }, el('span', { class: 'zone-swatch' }), `${z.name} `,
      el('span', { class: 'muted' }, z.kind === 'slow' ? `slow ≤ ${fmt(z.speed_limit_mps, 2)} m/s · ${z.shape.type}`
        : `keep out · ${z.shape.type}`))));
    $('zone-empty').hidden = this.stored.length > 0;
  }

  // ---- editing ----------------------------------------------------------------------------------
  begin(type) {
    const n = this.stored.length + 1;
    this.draft = { name: `zone-${n}`, kind: 'keep_out', speed_limit_mps: 0.3, breach_action: 'stop_formation',
      shape: type === 'circle' ? { type: 'circle', center: null, radius_m: 0 } : { type: 'polygon', vertices: [] },
      closed: false, existing: null };
    this.openForm();
  }

  edit(name) {
    const z = this.stored.find((q) => q.name === name);
    if (!z) return;
    this.draft = { name: z.name, kind: z.kind, speed_limit_mps: z.speed_limit_mps ?? 0.3,
      breach_action: z.breach_action || 'stop_formation', shape: JSON.parse(JSON.stringify(z.shape)),
      closed: true, existing: z.name };
    this.openForm();
  }

  openForm() {
    const d = this.draft;
    $('zone-form').hidden = false;
    $('zone-name').value = d.name; $('zone-kind').value = d.kind;
    $('zone-speed').value = d.speed_limit_mps; $('zone-breach').value = d.breach_action;
    $('zone-delete').hidden = !d.existing;
    this.showError(null);
    this.syncForm();
    this.map.canvas.classList.add('editing');
    this.map.invalidate();
  }

  syncForm() {
    const d = this.draft; if (!d) return;
    d.kind = $('zone-kind').value;
    $('zone-speed-field').hidden = d.kind !== 'slow';
    const s = d.shape;
    $('zone-hint').textContent = s.type === 'circle'
      ? (!s.center ? 'Click the centre' : !(s.radius_m > 0) ? 'Click a point on the rim' : 'Drag the centre or the rim handle')
      : (!d.closed ? `Click the vertices (${s.vertices.length} so far); click the first one to close`
        : 'Drag a vertex to move it · Shift+click a vertex to remove it');
    this.map.invalidate();
  }

  end() {
    this.draft = null; this.drag = null;
    $('zone-form').hidden = true;
    this.map.canvas.classList.remove('editing');
    this.map.invalidate();
  }

  // The zone's JSON for PUT /zones/{name} (the scenario added).
  body() {
    const d = this.draft, s = d.shape;
    const shape = s.type === 'circle' ? { type: 'circle', center: s.center || [0, 0], radius_m: s.radius_m }
      : { type: 'polygon', vertices: s.vertices };
    const b = { scenario: this.scenario(), kind: d.kind, shape, breach_action: $('zone-breach').value };
    if (d.kind === 'slow') b.speed_limit_mps = Number($('zone-speed').value);
    return b;
  }

  async save() {
    const d = this.draft; if (!d) return;
    const name = $('zone-name').value.trim();
    try {
      await api('PUT', `/zones/${encodeURIComponent(name)}`, this.body());
      if (d.existing && d.existing !== name) await api('DELETE', `/zones/${encodeURIComponent(d.existing)}`);
      this.end();
      this.notice(`Zone ${name} saved for scenario ${this.scenario()}: it applies to the next dispatch.`);
      await this.load();
    } catch (e) { this.showError(e); }
  }

  async remove() {
    const d = this.draft; if (!d || !d.existing) return;
    try {
      await api('DELETE', `/zones/${encodeURIComponent(d.existing)}`);
      this.notice(`Zone ${d.existing} deleted.`);
      this.end();
      await this.load();
    } catch (e) { this.showError(e); }
  }

  // A refusal: the problem's sentence and each error at its JSON Pointer.
  showError(e) {
    const box = $('zone-error');
    box.hidden = !e;
    if (!e) return;
    const errs = e instanceof ApiError ? e.errors : [];
    const auth = e instanceof ApiError && e.status === 401 ? ' (set the API token with the Token button)' : '';
    box.replaceChildren(el('div', {}, `${e.message}${auth}`),
      ...errs.map((x) => el('div', { class: 'mono' }, `${x.pointer}: ${x.detail}`)));
  }

  // ---- the map's overlay: pointer first, then drawing ---------------------------------------------
  handles() {
    const s = this.draft.shape;
    if (s.type === 'circle') {
      if (!s.center) return [];
      const h = [{ kind: 'center', x: s.center[0], y: s.center[1] }];
      if (s.radius_m > 0) h.push({ kind: 'rim', x: s.center[0] + s.radius_m, y: s.center[1] });
      return h;
    }
    return s.vertices.map(([x, y], index) => ({ kind: 'vertex', index, x, y }));
  }

  hit(px, py) {
    const hs = this.handles();
    for (let i = hs.length - 1; i >= 0; i--)
      if (Math.hypot(this.map.sx(hs[i].x) - px, this.map.sy(hs[i].y) - py) < HANDLE) return hs[i];
    return null;
  }

  // True when the editor takes this press (a draft is open).
  down(px, py) {
    if (!this.draft) return false;
    this.drag = this.hit(px, py);
    this.press = { px, py, moved: false, cx: this.map.view.cx, cy: this.map.view.cy };
    return true;
  }

  move(px, py) {
    if (!this.draft || !this.press) return false;
    if (Math.hypot(px - this.press.px, py - this.press.py) > 4) this.press.moved = true;
    const h = this.drag, s = this.draft.shape, v = this.map.view, pr = this.press;
    if (!pr.moved) return true;
    if (!h) {  // a drag off the handles pans the map, as without a draft
      v.cx = pr.cx - (px - pr.px) / v.s; v.cy = pr.cy + (py - pr.py) / v.s;
      return true;
    }
    const p = [round2(this.map.wx(px)), round2(this.map.wy(py))];
    if (h.kind === 'vertex') s.vertices[h.index] = p;
    else if (h.kind === 'center') s.center = p;
    else s.radius_m = round2(Math.max(0.05, Math.hypot(p[0] - s.center[0], p[1] - s.center[1])));
    this.syncForm();
    return true;
  }

  up(px, py, e) {
    if (!this.draft || !this.press) return false;
    const { moved } = this.press, h = this.drag;
    this.press = null; this.drag = null;
    if (moved) return true;
    const p = [round2(this.map.wx(px)), round2(this.map.wy(py))], d = this.draft, s = d.shape;
    if (s.type === 'circle') {
      if (!s.center) s.center = p;
      else if (!(s.radius_m > 0)) s.radius_m = round2(Math.max(0.05, Math.hypot(p[0] - s.center[0], p[1] - s.center[1])));
    } else if (h && e && e.shiftKey) {
      s.vertices.splice(h.index, 1);
    } else if (!d.closed) {
      if (h && h.index === 0 && s.vertices.length >= 3) d.closed = true;
      else if (!h) s.vertices.push(p);
    }
    this.syncForm();
    return true;
  }

  draw(ctx, map) {
    for (const z of this.shown()) drawZone(ctx, map, z);
    const d = this.draft; if (!d) return;
    const s = d.shape;
    const complete = s.type === 'circle' ? s.center && s.radius_m > 0 : d.closed && s.vertices.length >= 3;
    if (complete) drawZone(ctx, map, { name: $('zone-name').value || d.name, kind: d.kind, speed_limit_mps: Number($('zone-speed').value), shape: s });
    else if (s.type === 'polygon' && s.vertices.length) {  // the open polyline drawn so far
      ctx.save(); ctx.strokeStyle = '#4aa3ff'; ctx.setLineDash([5, 4]); ctx.lineWidth = 1.5; ctx.beginPath();
      s.vertices.forEach(([x, y], i) => (i ? ctx.lineTo(map.sx(x), map.sy(y)) : ctx.moveTo(map.sx(x), map.sy(y))));
      ctx.stroke(); ctx.restore();
    }
    ctx.save();
    for (const h of this.handles()) {
      ctx.fillStyle = h.kind === 'rim' ? '#d29922' : '#4aa3ff'; ctx.strokeStyle = '#0b0f14'; ctx.lineWidth = 2;
      ctx.beginPath(); ctx.arc(map.sx(h.x), map.sy(h.y), 6, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
    }
    ctx.restore();
  }
}
