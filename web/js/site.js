// The site under the live view: a scenario's site map as an image (GET /maps/{name} and its
// image.pgm, fetched once per map and decoded here), and the leader's planned route previewed
// before dispatch (POST /routes/preview, asked once per distinct mission body; the answer, or the
// 422's detail for the form to show).
import { get, post, ApiError } from './api.js';

// map_server's colours in the PGM (occupied 0, free 254, unknown 205) drawn as the map layer.
const FLOOR = [24, 32, 42, 255], WALL = [107, 118, 134, 255], UNKNOWN = [52, 44, 30, 255];

const maps = new Map();  // map name -> Promise of the decoded map (or null when it failed)

// A binary PGM (P5, maxval 255) as {width, height, pixels}; null when it is not one.
export function decodePgm(buf) {
  const bytes = new Uint8Array(buf);
  const fields = [];
  let i = 0;
  while (fields.length < 4 && i < bytes.length) {
    while (i < bytes.length && /\s/.test(String.fromCharCode(bytes[i]))) i++;
    if (bytes[i] === 35) { while (i < bytes.length && bytes[i] !== 10) i++; continue; }  // '#' comment
    let s = '';
    while (i < bytes.length && !/\s/.test(String.fromCharCode(bytes[i]))) s += String.fromCharCode(bytes[i++]);
    fields.push(s);
  }
  i++;  // the one whitespace byte after maxval
  const [magic, w, h, max] = [fields[0], Number(fields[1]), Number(fields[2]), Number(fields[3])];
  if (magic !== 'P5' || !(w > 0) || !(h > 0) || max !== 255 || bytes.length - i < w * h) return null;
  return { width: w, height: h, pixels: bytes.subarray(i, i + w * h) };
}

// The map as a canvas, one pixel per cell, row 0 at the top (as the PGM is).
function mapCanvas(pgm) {
  const c = Object.assign(document.createElement('canvas'), { width: pgm.width, height: pgm.height });
  const cx = c.getContext('2d'), img = cx.createImageData(pgm.width, pgm.height), d = img.data;
  for (let k = 0; k < pgm.pixels.length; k++) {
    const v = pgm.pixels[k], col = v === 0 ? WALL : v === 205 ? UNKNOWN : FLOOR;
    d.set(col, k * 4);
  }
  cx.putImageData(img, 0, 0);
  return c;
}

async function fetchMap(name) {
  const meta = await get(`/maps/${encodeURIComponent(name)}`);
  const res = await fetch(meta.image);
  if (!res.ok) throw new Error(`${meta.image}: HTTP ${res.status}`);
  const pgm = decodePgm(await res.arrayBuffer());
  if (!pgm) throw new Error(`${meta.image} is not a binary PGM`);
  return { name, canvas: mapCanvas(pgm), resolution_m: meta.resolution_m, origin: meta.origin,
    width: pgm.width, height: pgm.height };
}

// The decoded site map `name` (fetched on the first call only), or null when it cannot be had.
export function siteMap(name) {
  if (!maps.has(name)) maps.set(name, fetchMap(name).catch(() => { maps.delete(name); return null; }));
  return maps.get(name);
}

// Previews of the leader's route, one request per distinct body at a time: the newest body asked
// wins; `onResult({points, length_m, ...} | null, error | null)` is called with its answer.
export class RoutePreview {
  constructor(onResult) { this.onResult = onResult; this.key = null; this.pending = null; this.timer = 0; }

  // Asks for `body`'s route after a short pause (typing, dragging), unless it was the last asked.
  request(body) {
    const key = body ? JSON.stringify(body) : null;
    if (key === this.key) return;
    this.key = key;
    clearTimeout(this.timer);
    if (!body) { this.pending = null; this.onResult(null, null); return; }
    this.timer = setTimeout(() => this.send(key, body), 150);
  }

  async send(key, body) {
    this.pending = key;
    try {
      const r = await post('/routes/preview', body);
      if (this.pending === key) this.onResult(r, null);
    } catch (e) {
      if (this.pending === key) this.onResult(null, e instanceof ApiError ? e : new ApiError(0, { detail: String(e.message || e) }));
    }
  }

  // Forget the last body, so the same one is asked again (the scenario or a map changed).
  reset() { this.key = null; }
}
