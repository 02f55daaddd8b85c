// The VFH+ polar panel for the selected vehicle (the paper's Fig. 14, live): the primary polar
// histogram as radial bars, the binary and masked histograms as two rings of sectors (blocked =
// filled), and the target, current-heading and chosen steering directions.
export function drawVfh(canvas, data, heading) {
  const r = canvas.getBoundingClientRect(), dpr = window.devicePixelRatio || 1;
  if (r.width < 10) return;
  if (canvas.width !== Math.round(r.width * dpr)) { canvas.width = Math.round(r.width * dpr); canvas.height = Math.round(r.height * dpr); }
  const ctx = canvas.getContext('2d');
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  const W = r.width, H = r.height, cx = W / 2, cy = H / 2, R = Math.min(W, H) / 2 - 16;
  ctx.clearRect(0, 0, W, H);
  ctx.strokeStyle = '#26303b'; ctx.lineWidth = 1;
  for (const f of [0.33, 0.66, 1]) { ctx.beginPath(); ctx.arc(cx, cy, R * 0.62 * f, 0, 2 * Math.PI); ctx.stroke(); }
  ctx.fillStyle = '#8a96a6'; ctx.font = '10px ui-monospace, monospace'; ctx.textAlign = 'center'; ctx.textBaseline = 'middle';
  for (const [a, t] of [[0, '0°'], [90, '90°'], [180, '180°'], [270, '270°']]) {
    const q = a * Math.PI / 180; ctx.fillText(t, cx + Math.cos(q) * (R + 9), cy - Math.sin(q) * (R + 9));
  }
  const polar = data && data.polar || [];
  const n = polar.length;
  if (!n) { ctx.textAlign = 'right'; ctx.textBaseline = 'top'; ctx.fillText(data ? 'no histogram (vehicle idle)' : 'select a vehicle', W - 4, 4); return; }
  const max = Math.max(1e-9, ...polar), w = 2 * Math.PI / n;
  // Sector k covers [k·w, (k+1)·w) counter-clockwise from +x (world frame).
  for (let k = 0; k < n; k++) {
    const a0 = k * w, a1 = a0 + w, len = R * 0.62 * polar[k] / max;
    if (len > 0.5) {
      ctx.fillStyle = 'rgba(74,163,255,.75)'; ctx.beginPath(); ctx.moveTo(cx, cy);
      ctx.arc(cx, cy, len, -a1, -a0); ctx.closePath(); ctx.fill();
    }
    const ring = (v, r0, r1, color) => {
      ctx.fillStyle = v ? color : '#1a222c'; ctx.beginPath(); ctx.arc(cx, cy, r1, -a1, -a0); ctx.arc(cx, cy, r0, -a0, -a1, true); ctx.closePath(); ctx.fill();
    };
    ring(data.binary && data.binary[k], R * 0.68, R * 0.8, '#d29922');
    ring(data.masked && data.masked[k], R * 0.84, R * 0.96, '#f85149');
  }
  const ray = (a, color, width) => {
    if (a == null || !isFinite(a)) return;
    ctx.strokeStyle = color; ctx.lineWidth = width; ctx.beginPath(); ctx.moveTo(cx, cy);
    ctx.lineTo(cx + Math.cos(a) * R, cy - Math.sin(a) * R); ctx.stroke();
  };
  ray(data.target_rad, '#3fb950', 2);
  ray(heading, '#d7dee7', 1.5);
  ray(data.steering_rad, '#ff7b72', 2.5);
  ctx.fillStyle = '#8a96a6'; ctx.textAlign = 'left'; ctx.textBaseline = 'top';
  ctx.fillText('inner: polar', 4, 4);
  ctx.fillStyle = '#d29922'; ctx.fillText('binary', 4, 16);
  ctx.fillStyle = '#f85149'; ctx.fillText('masked', 4, 28);
  if (data.steering_rad == null) { ctx.fillStyle = '#f85149'; ctx.textAlign = 'right'; ctx.fillText('no free direction', W - 4, 4); }
}
