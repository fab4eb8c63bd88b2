// cuetrack live viewer: one panel per feed, drawn from the daemon's
// WebSocket (/ws). Each binary message is a 4-byte big-endian JSON length,
// the JSON (a frame message plus width, height, hz, trails; or an end
// message) and then the JPEG, if any (docs/http.md). No framework, and no
// request leaves this daemon.
'use strict';

const feeds = new Map();  // name -> panel state
const conn = document.getElementById('conn');
const only = new URLSearchParams(location.search).get('feed');  // ?feed=NAME watches one feed

function colour(id) { return `hsl(${(id * 137.508) % 360}, 85%, 60%)`; }

function panel(name) {
  let p = feeds.get(name);
  if (p) return p;
  document.getElementById('empty')?.remove();
  const el = document.createElement('section');
  el.className = 'feed';
  el.dataset.feed = name;
  const h = document.createElement('h2');
  const title = document.createElement('span');
  title.textContent = name;
  const badge = document.createElement('span');
  badge.className = 'badge';
  badge.textContent = '…';
  h.append(title, badge);
  const canvas = document.createElement('canvas');
  canvas.width = 640; canvas.height = 360;
  canvas.dataset.frame = '0';
  canvas.dataset.tracks = '0';
  canvas.dataset.drawn = '0';
  const stats = document.createElement('div');
  stats.className = 'stats';
  stats.textContent = 'waiting for frames';
  el.append(h, canvas, stats);
  document.getElementById('feeds').append(el);
  p = { el, badge, canvas, stats, ctx: canvas.getContext('2d'), received: 0, drawn: 0, drawnNo: 0, status: null, last: null };
  feeds.set(name, p);
  return p;
}

function setBadge(p, state, up) {
  p.badge.textContent = state;
  p.badge.className = 'badge ' + (up ? 'ok' : state === 'ended' || state === 'stopped' ? '' :
                                  state === 'failed' ? 'bad' : 'warn');
}

function draw(p, msg, bitmap) {
  const w = msg.width || (bitmap && bitmap.width) || 640;
  const h = msg.height || (bitmap && bitmap.height) || 360;
  if (p.canvas.width !== w || p.canvas.height !== h) { p.canvas.width = w; p.canvas.height = h; }
  const ctx = p.ctx;
  if (bitmap) {
    ctx.drawImage(bitmap, 0, 0, w, h);
    bitmap.close();
  } else {
    ctx.fillStyle = '#0b0d10';
    ctx.fillRect(0, 0, w, h);
    ctx.fillStyle = '#556';
    ctx.font = `${Math.max(12, h / 30)}px sans-serif`;
    ctx.fillText('no pixels (detections only)', 10, h - 10);
  }
  const lw = Math.max(2, w / 400);
  const trails = msg.trails || {};
  for (const [id, pts] of Object.entries(trails)) {
    if (pts.length < 2) continue;
    ctx.strokeStyle = colour(Number(id));
    ctx.globalAlpha = 0.7;
    ctx.lineWidth = lw;
    ctx.setLineDash([]);
    ctx.beginPath();
    ctx.moveTo(pts[0][0], pts[0][1]);
    for (const [x, y] of pts.slice(1)) ctx.lineTo(x, y);
    ctx.stroke();
  }
  ctx.globalAlpha = 1;
  const font = Math.max(12, Math.round(h / 40));
  ctx.font = `bold ${font}px sans-serif`;
  let tracked = 0;
  for (const t of msg.tracks || []) {
    const [x, y, bw, bh] = t.box;
    const c = colour(t.id);
    ctx.strokeStyle = c;
    ctx.lineWidth = t.state === 'tracked' ? lw : lw / 2;
    ctx.setLineDash(t.state === 'tracked' ? [] : [6, 4]);
    ctx.strokeRect(x, y, bw, bh);
    if (t.state === 'tracked') tracked++;
    const label = t.id > 0 ? String(t.id) : '?';  // id 0: tentative, no identity yet
    const tw = ctx.measureText(label).width + 6;
    ctx.setLineDash([]);
    ctx.fillStyle = c;
    ctx.fillRect(x, y - font - 4, tw, font + 4);
    ctx.fillStyle = '#000';
    ctx.fillText(label, x + 3, y - 4);
  }
  const lat = msg.latency_ms || {};
  const hz = typeof msg.hz === 'number' ? msg.hz.toFixed(1) : '?';
  const total = typeof lat.total === 'number' ? lat.total.toFixed(1) : '?';
  const det = typeof lat.detection === 'number' ? lat.detection.toFixed(1) : '?';
  let line = `frame ${msg.frame}  ${hz} Hz  latency ${total} ms (detection ${det} ms)  tracks ${tracked}`;
  const p99 = p.status?.latency?.total?.p99_ms;
  if (p.status) {
    line += `\nprocessed ${p.status.frames}  dropped ${p.status.dropped}`;
    if (typeof p99 === 'number') line += `  p99 ${p99.toFixed(1)} ms`;
  }
  p.stats.textContent = line;
  p.canvas.dataset.frame = String(msg.frame);
  p.canvas.dataset.tracks = String(tracked);
  p.canvas.dataset.drawn = String(++p.drawn);
}

function onMessage(data) {
  if (!(data instanceof ArrayBuffer) || data.byteLength < 4) return;
  const n = new DataView(data).getUint32(0);
  if (4 + n > data.byteLength) return;
  let msg;
  try { msg = JSON.parse(new TextDecoder().decode(new Uint8Array(data, 4, n))); } catch { return; }
  if (!msg || typeof msg.source !== 'string') return;
  const p = panel(msg.source);
  if (msg.type === 'end') {
    setBadge(p, 'ended', false);
    p.stats.textContent = `ended after ${msg.frames} frames`;
    return;
  }
  if (msg.type !== 'frame') return;
  const no = ++p.received;
  const jpeg = data.byteLength > 4 + n ? new Blob([new Uint8Array(data, 4 + n)], { type: 'image/jpeg' }) : null;
  const show = (bmp) => {
    if (no < p.drawnNo) { if (bmp) bmp.close(); return; }  // a newer frame was drawn already
    p.drawnNo = no;
    draw(p, msg, bmp);
  };
  if (jpeg) createImageBitmap(jpeg).then(show, () => show(null));
  else show(null);
}

let delay = 500;
function connect() {
  const url = `${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}/ws` +
              (only ? '/' + encodeURIComponent(only) : '');
  const ws = new WebSocket(url);
  ws.binaryType = 'arraybuffer';
  ws.onopen = () => { delay = 500; conn.textContent = 'live'; conn.className = 'badge ok'; conn.dataset.state = 'open'; };
  ws.onmessage = (e) => onMessage(e.data);
  ws.onclose = () => {
    conn.textContent = 'reconnecting'; conn.className = 'badge warn'; conn.dataset.state = 'closed';
    setTimeout(connect, delay);
    delay = Math.min(delay * 2, 5000);
  };
}

async function refresh() {
  try {
    const r = await fetch('/api/sources', { cache: 'no-store' });
    if (r.ok) {
      for (const s of await r.json()) {
        if (only && s.name !== only) continue;
        const p = panel(s.name);
        p.status = s;
        setBadge(p, s.state, s.up);
      }
    }
  } catch { /* the daemon is restarting: keep the last state */ }
  setTimeout(refresh, 2000);
}

refresh();
connect();
