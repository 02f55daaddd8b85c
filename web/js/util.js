// Small shared helpers: colours, number formatting, slots placed around a leader pose (the slots
// themselves come from the server: POST /api/v1/formations/preview), topology edges, moving
// obstacles.
export const ROLE_COLORS = { leader: '#ffb347', follower: '#4aa3ff', idle: '#9aa5b4' };
export const SERIES_COLORS = ['#ffb347', '#4aa3ff', '#3fb950', '#ff7b72', '#d2a8ff', '#56d4dd', '#e3b341', '#f778ba'];

export function niceStep(raw) {
  if (!(raw > 0) || !isFinite(raw)) return 1;
  const p = Math.pow(10, Math.floor(Math.log10(raw))), f = raw / p;
  return (f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10) * p;
}

export function fmt(v, dec = 2) {
  if (v == null || !isFinite(v)) return '—';
  const s = v.toFixed(dec);
  return s === '-0' || /^-0\.0*$/.test(s) ? s.slice(1) : s;
}

export function fmtDuration(ms) {
  if (ms == null || !isFinite(ms)) return '—';
  const s = ms / 1000;
  if (s < 60) return `${s.toFixed(1)} s`;
  return `${Math.floor(s / 60)} min ${Math.round(s % 60)} s`;
}

export function fmtTime(ms) {
  if (!ms) return '—';
  const d = new Date(ms);
  const p = (n) => String(n).padStart(2, '0');
  return `${d.getFullYear()}-${p(d.getMonth() + 1)}-${p(d.getDate())} ${p(d.getHours())}:${p(d.getMinutes())}:${p(d.getSeconds())}`;
}

export function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v == null || v === false) continue;
    if (k === 'class') e.className = v;
    else if (k.startsWith('on')) e.addEventListener(k.slice(2), v);
    else if (k === 'text') e.textContent = v;
    else e.setAttribute(k, v === true ? '' : v);
  }
  for (const c of children) if (c != null) e.append(c);
  return e;
}

/// World positions of the slots around a leader pose.
export function slotsInWorld(leader, offsets) {
  const c = Math.cos(leader.theta), s = Math.sin(leader.theta);
  return offsets.map(([ox, oy]) => ({ x: leader.x + c * ox - s * oy, y: leader.y + s * ox + c * oy }));
}

/// Topology edges [from, to] ("to receives from from") from a mission's adjacency matrix over
/// [leader, ...followers]; a star when absent.
export function topologyEdges(mission) {
  const ids = [mission.leader, ...(mission.followers || [])];
  const a = mission.topology && mission.topology.adjacency;
  const out = [];
  if (a && a.length === ids.length) {
    for (let i = 0; i < ids.length; i++) for (let j = 0; j < ids.length; j++) if (a[i][j] > 0) out.push([ids[j], ids[i]]);
  } else {
    for (const f of mission.followers || []) out.push([mission.leader, f]);
  }
  return out;
}

/// Binary search: the last index with xs[i] <= x (0 when x is before the first).
export function lowerIndex(xs, x) {
  let lo = 0, hi = xs.length - 1;
  if (hi < 0) return -1;
  while (lo < hi) { const mid = (lo + hi + 1) >> 1; if (xs[mid] <= x) lo = mid; else hi = mid - 1; }
  return lo;
}

/// Where a moving obstacle is at time t: sim/world.cpp's DynamicObstacle::position_at (constant
/// speed along the polyline from start_time_s; loop adds the closing segment, else ping-pong).
export function dynamicPosition(o, t) {
  const path = o.path || [];
  if (!path.length) return null;
  const start = path[0];
  const speed = o.speed_mps ?? 0.5, t0 = o.start_time_s ?? 0;
  if (path.length === 1 || !(speed > 0) || !(t > t0)) return start;
  const segs = o.loop ? path.length : path.length - 1;
  const end = (k) => path[(k + 1) % path.length];
  let length = 0;
  for (let k = 0; k < segs; k++) length += Math.hypot(end(k)[0] - path[k][0], end(k)[1] - path[k][1]);
  if (!(length > 0)) return start;
  let s = speed * (t - t0);
  if (o.loop) s %= length;
  else { s %= 2 * length; if (s > length) s = 2 * length - s; }
  for (let k = 0; k < segs; k++) {
    const a = path[k], b = end(k), len = Math.hypot(b[0] - a[0], b[1] - a[1]);
    if (len === 0) continue;
    if (s <= len) return [a[0] + (s / len) * (b[0] - a[0]), a[1] + (s / len) * (b[1] - a[1])];
    s -= len;
  }
  return o.loop ? start : path[path.length - 1];
}
