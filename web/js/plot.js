// A small canvas line plot: axes with units, legend, min/max decimation per pixel column (so
// runs with tens of thousands of samples draw in one pass), a cursor linked to the replay time and
// click-to-seek. Series: {name, color, xs, ys, dash}. Mode 'xy' plots ys against xs with equal axes.
import { niceStep, fmt, el } from './util.js';

const ML = 52, MR = 10, MT = 8, MB = 26;

export class Plot {
  constructor(parent, { title, sub = '', xLabel = 't [s]', yLabel = '', mode = 't', onSeek, id } = {}) {
    this.mode = mode; this.xLabel = xLabel; this.yLabel = yLabel; this.onSeek = onSeek;
    this.canvas = el('canvas', { 'data-plot': id || title });
    this.legend = el('div', { class: 'legend' });
    this.root = el('div', { class: 'panel plot' }, el('h3', {}, title + ' ', el('span', { class: 'muted', text: sub })),
      this.canvas, this.legend);
    parent.append(this.root);
    this.series = []; this.cursor = null; this.points = 0;
    this.canvas.addEventListener('click', (e) => {
      if (this.mode !== 't' || !this.onSeek || !this.range) return;
      const r = this.canvas.getBoundingClientRect();
      this.onSeek(this._ix(e.clientX - r.left));
    });
    new ResizeObserver(() => this.draw()).observe(this.canvas);
  }

  setSeries(series) {
    this.series = series.filter((s) => s.xs.length > 0);
    this.points = this.series.reduce((n, s) => n + s.xs.length, 0);
    this.canvas.dataset.points = String(this.points);
    let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
    for (const s of this.series) for (let i = 0; i < s.xs.length; i++) {
      const x = s.xs[i], y = s.ys[i];
      if (!isFinite(y) || !isFinite(x)) continue;
      if (x < x0) x0 = x; if (x > x1) x1 = x; if (y < y0) y0 = y; if (y > y1) y1 = y;
    }
    if (!isFinite(x0)) { this.range = null; this.draw(); return; }
    if (y1 - y0 < 1e-9) { y0 -= 1; y1 += 1; }
    const pad = (y1 - y0) * 0.06; y0 -= pad; y1 += pad;
    if (this.mode === 'xy') { const px = (x1 - x0) * 0.04 + 0.5; x0 -= px; x1 += px; }
    this.range = { x0, x1, y0, y1 };
    this.legend.replaceChildren(...this.series.map((s) => el('span', {}, el('i', { style: `background:${s.color}` }), s.name)));
    this.draw();
  }

  setCursor(t) { this.cursor = t; this.draw(); }

  _ix(px) { const r = this.range; return r.x0 + (px - ML) / (this.w - ML - MR) * (r.x1 - r.x0); }

  draw() {
    const c = this.canvas, rect = c.getBoundingClientRect(), dpr = window.devicePixelRatio || 1;
    if (rect.width < 10) return;
    const W = rect.width, H = rect.height;
    if (c.width !== Math.round(W * dpr)) { c.width = Math.round(W * dpr); c.height = Math.round(H * dpr); }
    this.w = W;
    const ctx = c.getContext('2d');
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.clearRect(0, 0, W, H);
    ctx.font = '11px ui-monospace, monospace';
    if (!this.range) {
      ctx.fillStyle = '#8a96a6'; ctx.textAlign = 'center'; ctx.fillText('no data', W / 2, H / 2); return;
    }
    let { x0, x1, y0, y1 } = this.range;
    const pw = W - ML - MR, ph = H - MT - MB;
    if (this.mode === 'xy') {  // equal scales: widen whichever axis is short
      const s = Math.min(pw / (x1 - x0), ph / (y1 - y0));
      const cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
      x0 = cx - pw / s / 2; x1 = cx + pw / s / 2; y0 = cy - ph / s / 2; y1 = cy + ph / s / 2;
    }
    this.range.dx0 = x0; this.range.dx1 = x1;
    const X = (x) => ML + (x - x0) / (x1 - x0) * pw, Y = (y) => MT + (1 - (y - y0) / (y1 - y0)) * ph;
    // grid + ticks
    ctx.strokeStyle = '#1f2731'; ctx.fillStyle = '#8a96a6'; ctx.lineWidth = 1;
    const xs = niceStep((x1 - x0) / Math.max(2, pw / 80)), ys = niceStep((y1 - y0) / Math.max(2, ph / 40));
    const xd = xs < 1 ? 1 : 0, yd = ys < 0.1 ? 2 : ys < 1 ? 1 : 0;
    ctx.beginPath(); ctx.textAlign = 'center'; ctx.textBaseline = 'top';
    for (let x = Math.ceil(x0 / xs) * xs; x <= x1 + 1e-9; x += xs) {
      const p = Math.round(X(x)) + .5; ctx.moveTo(p, MT); ctx.lineTo(p, MT + ph); ctx.fillText(fmt(x, xd), p, MT + ph + 4);
    }
    ctx.textAlign = 'right'; ctx.textBaseline = 'middle';
    for (let y = Math.ceil(y0 / ys) * ys; y <= y1 + 1e-9; y += ys) {
      const p = Math.round(Y(y)) + .5; ctx.moveTo(ML, p); ctx.lineTo(ML + pw, p); ctx.fillText(fmt(y, yd), ML - 5, p);
    }
    ctx.stroke();
    ctx.strokeStyle = '#3a4554'; ctx.strokeRect(ML + .5, MT + .5, pw, ph);
    ctx.fillStyle = '#c3ccd7'; ctx.textAlign = 'right'; ctx.textBaseline = 'bottom';
    ctx.fillText(this.xLabel, ML + pw, H - 1);
    ctx.save(); ctx.translate(11, MT + ph / 2); ctx.rotate(-Math.PI / 2); ctx.textAlign = 'center'; ctx.textBaseline = 'middle';
    ctx.fillText(this.yLabel, 0, 0); ctx.restore();
    // series
    ctx.save(); ctx.beginPath(); ctx.rect(ML, MT, pw, ph); ctx.clip();
    ctx.lineWidth = 1.5; ctx.lineJoin = 'round';
    for (const s of this.series) {
      ctx.strokeStyle = s.color; ctx.setLineDash(s.dash || []);
      ctx.beginPath();
      if (this.mode === 'xy' || s.xs.length < pw * 3) {
        let pen = false;
        for (let i = 0; i < s.xs.length; i++) {
          const y = s.ys[i]; if (!isFinite(y)) { pen = false; continue; }
          if (pen) ctx.lineTo(X(s.xs[i]), Y(y)); else { ctx.moveTo(X(s.xs[i]), Y(y)); pen = true; }
        }
      } else {
        // Min/max per pixel column keeps spikes (collisions, repulsion peaks) visible.
        let col = -1, mn = 0, mx = 0, pen = false;
        const flush = () => { if (col < 0) return; if (pen) ctx.lineTo(col, Y(mn)); else { ctx.moveTo(col, Y(mn)); pen = true; } ctx.lineTo(col, Y(mx)); };
        for (let i = 0; i < s.xs.length; i++) {
          const y = s.ys[i]; if (!isFinite(y)) continue;
          const p = Math.round(X(s.xs[i]));
          if (p !== col) { flush(); col = p; mn = mx = y; } else { if (y < mn) mn = y; if (y > mx) mx = y; }
        }
        flush();
      }
      ctx.stroke();
      if (this.mode === 'xy' && s.xs.length) {  // start ring, end dot
        ctx.setLineDash([]); ctx.fillStyle = s.color;
        ctx.beginPath(); ctx.arc(X(s.xs[0]), Y(s.ys[0]), 3, 0, 2 * Math.PI); ctx.stroke();
        const n = s.xs.length - 1; ctx.beginPath(); ctx.arc(X(s.xs[n]), Y(s.ys[n]), 3, 0, 2 * Math.PI); ctx.fill();
      }
    }
    ctx.restore();
    if (this.cursor != null && this.mode === 't') {
      const p = Math.round(X(this.cursor)) + .5;
      ctx.strokeStyle = '#e6edf3aa'; ctx.setLineDash([3, 3]); ctx.beginPath(); ctx.moveTo(p, MT); ctx.lineTo(p, MT + ph); ctx.stroke();
      ctx.setLineDash([]);
    }
    if (this.cursor != null && this.mode === 'xy' && this.cursorPoints) {
      for (const [x, y, color] of this.cursorPoints) {
        ctx.fillStyle = color; ctx.strokeStyle = '#0b0f14'; ctx.beginPath(); ctx.arc(X(x), Y(y), 4.5, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
      }
    }
  }
}
