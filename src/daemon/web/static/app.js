// The commissioning page: draws the last scan's view and keeps the history, from /events
// (server-sent events "cycle" and "view"), /api/history, /api/status and /api/config. Plain
// JavaScript: it has to work on a crane PC with no internet.
'use strict';

const state = { cycle: null, view: null, history: [], images: {} };
const $ = (id) => document.getElementById(id);
const SIDES = ['x_min', 'x_max', 'y_min', 'y_max'];
const WALL_COLOURS = { x_min: '#2471a3', x_max: '#17a2b8', y_min: '#e67e22', y_max: '#c2185b' };

// ------------------------------------------------------------ drawing helpers

// A depth level 1..255 (shallow → deep) as a colour: yellow near the PT, through red, to blue.
function depthColour(level) {
  const t = (level - 1) / 254;
  const stops = [[253, 231, 37], [245, 100, 50], [180, 30, 110], [60, 40, 150], [20, 70, 160]];
  const f = t * (stops.length - 1);
  const i = Math.min(Math.floor(f), stops.length - 2);
  const u = f - i;
  return stops[i].map((c, k) => Math.round(c + (stops[i + 1][k] - c) * u));
}

// A raster's PNG decoded into an offscreen canvas (async: the browser decodes it).
function decodeRaster(raster) {
  return new Promise((resolve, reject) => {
    const img = new Image();
    img.onload = () => {
      const c = document.createElement('canvas');
      c.width = raster.width;
      c.height = raster.height;
      const g = c.getContext('2d');
      g.drawImage(img, 0, 0);
      resolve(g.getImageData(0, 0, c.width, c.height));
    };
    img.onerror = () => reject(new Error('cannot decode a raster'));
    img.src = 'data:image/png;base64,' + raster.png;
  });
}

// Grey levels recoloured: by depth (top view), by count (side views), or set/unset (PM images).
function colourise(data, mode) {
  const out = new ImageData(data.width, data.height);
  for (let i = 0; i < data.data.length; i += 4) {
    const v = data.data[i];
    let rgb = null;
    if (mode === 'depth' && v > 0) rgb = depthColour(v);
    if (mode === 'count' && v > 0) rgb = [40, 40 + (255 - v) * 0.6, 120 + v / 2];
    if (mode === 'bits' && v > 0) rgb = [30, 30, 30];
    if (rgb) {
      out.data[i] = rgb[0]; out.data[i + 1] = rgb[1]; out.data[i + 2] = rgb[2]; out.data[i + 3] = 255;
    }
  }
  const c = document.createElement('canvas');
  c.width = data.width;
  c.height = data.height;
  c.getContext('2d').putImageData(out, 0, 0);
  return c;
}

// P (x, y) → canvas pixels, for a canvas that shows the whole geofence (y downwards).
function planTransform(canvas, gf) {
  const sx = canvas.width / (gf.x_max_m - gf.x_min_m);
  const sy = canvas.height / (gf.y_max_m - gf.y_min_m);
  return (p) => [(p[0] - gf.x_min_m) * sx, (p[1] - gf.y_min_m) * sy];
}

function polyline(g, tf, pts, colour, width, dash, closed) {
  if (!pts || pts.length < 2) return;
  g.save();
  g.strokeStyle = colour;
  g.lineWidth = width;
  g.setLineDash(dash || []);
  g.beginPath();
  pts.forEach((p, i) => { const [x, y] = tf(p); if (i) g.lineTo(x, y); else g.moveTo(x, y); });
  if (closed) g.closePath();
  g.stroke();
  g.restore();
}

// Eq. (2)'s line ρ = x cos θ + y sin θ, clipped to the geofence.
function lineInFence(rho, thetaDeg, gf) {
  const t = thetaDeg * Math.PI / 180, c = Math.cos(t), s = Math.sin(t);
  if (Math.abs(c) > Math.abs(s)) {
    return [[(rho - gf.y_min_m * s) / c, gf.y_min_m], [(rho - gf.y_max_m * s) / c, gf.y_max_m]];
  }
  return [[gf.x_min_m, (rho - gf.x_min_m * c) / s], [gf.x_max_m, (rho - gf.x_max_m * c) / s]];
}

function drawLines(g, tf, view, family) {
  for (const c of view.candidates || []) {
    if (family && c.side[0] !== family) continue;
    const colour = c.accepted ? '#e67e22' : '#9aa3ad';
    polyline(g, tf, [c.start, c.end], colour, c.accepted ? 2 : 1, c.accepted ? [] : [4, 3]);
  }
  for (const side of SIDES) {
    const e = (view.chosen || {})[side];
    if (!e || (family && side[0] !== family)) continue;
    polyline(g, tf, lineInFence(e.rho_m, e.theta_deg, view.geofence), '#2471a3', 1.5, [8, 4]);
  }
}

// ------------------------------------------------------------ the views

async function drawTop(view) {
  const canvas = $('top'), g = canvas.getContext('2d');
  const gf = view.geofence, tf = planTransform(canvas, gf);
  g.clearRect(0, 0, canvas.width, canvas.height);
  if (view.top) {
    const img = colourise(await decodeRaster(view.top), 'depth');
    g.imageSmoothingEnabled = false;
    const [x0, y0] = tf([view.top.x0_m, view.top.y0_m]);
    const w = view.top.width * view.top.pixel_m * canvas.width / (gf.x_max_m - gf.x_min_m);
    const h = view.top.height * view.top.pixel_m * canvas.height / (gf.y_max_m - gf.y_min_m);
    g.drawImage(img, x0, y0, w, h);
    $('depth-scale').textContent = `depth ${view.top.depth_of_level_1_m.toFixed(1)} m (yellow)` +
      ` … ${view.top.depth_of_level_255_m.toFixed(1)} m (blue)`;
  }
  drawLines(g, tf, view, null);
  const m = view.measured || {};
  if (m.corners_p) polyline(g, tf, m.corners_p, '#17a2b8', 1.5, [2, 2], true);
  const t = view.track || {};
  if (t.corners_p) polyline(g, tf, t.corners_p, '#c2185b', 1.5, [6, 3], true);
  const a = view.answer || {};
  if (a.corners_p) {
    polyline(g, tf, a.corners_p, '#1f8a4c', 2.5, [], true);
    if (a.corners_safe_p) polyline(g, tf, a.corners_safe_p, '#82c91e', 1.5, [5, 3], true);
    g.fillStyle = '#1d2430';
    g.font = '12px system-ui, sans-serif';
    a.corners_p.forEach((p, i) => {
      const [x, y] = tf(p);
      g.beginPath(); g.arc(x, y, 3.5, 0, 2 * Math.PI); g.fill();
      g.fillText(`${a.corner_edges[i]} (${p[0].toFixed(2)}, ${p[1].toFixed(2)})`, x + 5, y - 5);
    });
  }
  // The P origin, under the PT.
  const [ox, oy] = tf([0, 0]);
  g.strokeStyle = '#000';
  g.beginPath(); g.moveTo(ox - 8, oy); g.lineTo(ox + 8, oy); g.moveTo(ox, oy - 8); g.lineTo(ox, oy + 8);
  g.stroke();
}

async function drawSide(canvasId, raster, view, across) {
  const canvas = $(canvasId), g = canvas.getContext('2d');
  g.clearRect(0, 0, canvas.width, canvas.height);
  if (!raster) return;
  const gf = view.geofence;
  const lo = across === 'x' ? gf.x_min_m : gf.y_min_m, hi = across === 'x' ? gf.x_max_m : gf.y_max_m;
  const sx = canvas.width / (hi - lo), sz = canvas.height / (gf.z_max_m - gf.z_min_m);
  const img = colourise(await decodeRaster(raster), 'count');
  g.imageSmoothingEnabled = false;
  g.drawImage(img, 0, 0, raster.width * raster.pixel_m * sx, raster.height * raster.pixel_m * sz);
  g.strokeStyle = '#2471a3';
  g.strokeRect(0.5, 0.5, canvas.width - 1, canvas.height - 1);
  const tops = (view.depth_band || {}).wall_tops_m || {};
  g.strokeStyle = '#e67e22';
  for (const side of SIDES) {
    if (tops[side] === undefined) continue;
    const z = (tops[side] - gf.z_min_m) * sz;
    g.beginPath(); g.moveTo(0, z); g.lineTo(canvas.width, z); g.stroke();
  }
  g.fillStyle = '#1d2430';
  g.fillText(`${across} ${lo}…${hi} m, depth ${gf.z_min_m}…${gf.z_max_m} m`, 4, 12);
}

async function drawImage(canvasId, raster, view, family) {
  const canvas = $(canvasId), g = canvas.getContext('2d');
  g.clearRect(0, 0, canvas.width, canvas.height);
  if (!raster) return;
  const tf = planTransform(canvas, view.geofence);
  g.imageSmoothingEnabled = false;
  g.drawImage(colourise(await decodeRaster(raster), 'bits'), 0, 0, canvas.width, canvas.height);
  drawLines(g, tf, view, family);
}

async function drawView(view) {
  if (!view || view.empty) return;
  state.view = view;
  await drawTop(view);
  await drawSide('side-x', view.side_x, view, 'x');
  await drawSide('side-y', view.side_y, view, 'y');
  await drawImage('pmx', view.pmx, view, 'y');
  await drawImage('pmy', view.pmy, view, 'x');
}

// ------------------------------------------------------------ the answer and the history

function cell(row, text) { const td = row.insertCell(); td.textContent = text; return td; }

function showCycle(c) {
  state.cycle = c;
  $('cycle-seq').textContent = c.seq;
  const r = c.result || {};
  const badge = $('answer-state');
  badge.textContent = r.valid ? 'answer valid' : 'answer not valid';
  badge.className = 'badge ' + (r.valid ? 'ok' : 'bad');
  $('answer-reason').textContent = r.valid ? '' : (r.reason || c.reason || '');
  const body = $('corners').tBodies[0];
  body.innerHTML = '';
  (r.corners_p || []).forEach((p, i) => {
    const row = body.insertRow();
    row.dataset.edge = r.corner_edges[i];
    cell(row, r.corner_edges[i]);
    cell(row, p[0].toFixed(3)).className = 'x';
    cell(row, p[1].toFixed(3)).className = 'y';
    cell(row, (r.corner_sigma_m || [])[i] !== undefined ? r.corner_sigma_m[i].toFixed(4) : '');
  });
  $('answer-size').textContent = r.size_m ?
    `size ${r.size_m[0].toFixed(3)} × ${r.size_m[1].toFixed(3)} m, yaw ${(r.yaw_deg || 0).toFixed(3)}°, ` +
    `source ${r.source}, T2 ${c.t2_ms !== undefined ? c.t2_ms.toFixed(3) : '?'} ms` : 'no corners';
  const walls = $('walls').tBodies[0];
  walls.innerHTML = '';
  for (const side of SIDES) {
    const w = (r.walls || {})[side];
    if (!w) continue;
    const row = walls.insertRow();
    cell(row, side); cell(row, w.state); cell(row, w.rho_m.toFixed(3));
    cell(row, w.theta_deg !== undefined ? w.theta_deg.toFixed(3) : '');
  }
}

function summary(c) {
  const r = c.result || {};
  const walls = {};
  for (const side of SIDES) {
    const w = (r.walls || {})[side];
    if (w) walls[side] = { rho_m: w.rho_m, state: w.state };
  }
  return { seq: c.seq, found: c.found, valid: r.valid, reason: r.reason, size_m: r.size_m,
           walls, t2_ms: c.t2_ms, end_known_after_ms: c.end_known_after_ms };
}

function plotSeries(canvasId, series, unit) {
  const canvas = $(canvasId), g = canvas.getContext('2d');
  g.clearRect(0, 0, canvas.width, canvas.height);
  const h = state.history;
  if (h.length === 0) return;
  const pad = 40;
  const seq0 = h[0].seq, seq1 = Math.max(h[h.length - 1].seq, seq0 + 1);
  const x = (s) => pad + (s - seq0) / (seq1 - seq0) * (canvas.width - pad - 10);
  g.font = '11px system-ui, sans-serif';
  let row = 0;
  for (const { name, colour, value } of series) {
    const pts = h.map((e) => [e.seq, value(e)]).filter((p) => typeof p[1] === 'number');
    if (pts.length === 0) continue;
    // Each series on its own scale around its mean: a wall moves by centimetres, not metres.
    const vs = pts.map((p) => p[1]);
    const mean = vs.reduce((a, b) => a + b, 0) / vs.length;
    const half = Math.max(0.02, ...vs.map((v) => Math.abs(v - mean)));
    const band = (canvas.height - 10) / series.length;
    const y = (v) => 5 + band * row + band / 2 - (v - mean) / half * (band / 2 - 4);
    g.strokeStyle = colour;
    g.beginPath();
    pts.forEach((p, i) => { if (i) g.lineTo(x(p[0]), y(p[1])); else g.moveTo(x(p[0]), y(p[1])); });
    g.stroke();
    g.fillStyle = colour;
    g.fillText(`${name} ${mean.toFixed(3)} ±${half.toFixed(3)} ${unit}`, 2, 5 + band * row + 11);
    row += 1;
  }
}

function histogram(canvasId, values, bounds) {
  const canvas = $(canvasId), g = canvas.getContext('2d');
  g.clearRect(0, 0, canvas.width, canvas.height);
  const counts = new Array(bounds.length + 1).fill(0);
  for (const v of values) {
    let i = bounds.findIndex((b) => v <= b);
    counts[i < 0 ? bounds.length : i] += 1;
  }
  const top = Math.max(1, ...counts), w = canvas.width / counts.length;
  g.font = '10px system-ui, sans-serif';
  counts.forEach((n, i) => {
    const h = n / top * (canvas.height - 24);
    g.fillStyle = '#2471a3';
    g.fillRect(i * w + 2, canvas.height - 14 - h, w - 4, h);
    g.fillStyle = '#1d2430';
    g.fillText(i < bounds.length ? '≤' + bounds[i] : '>', i * w + 2, canvas.height - 3);
    if (n) g.fillText(String(n), i * w + 3, canvas.height - 16 - h);
  });
}

function drawHistory() {
  plotSeries('history-walls', SIDES.map((side) => ({
    name: side, colour: WALL_COLOURS[side], value: (e) => e.walls && e.walls[side] && e.walls[side].rho_m,
  })), 'm');
  plotSeries('history-size', [
    { name: 'size x', colour: '#1f8a4c', value: (e) => e.size_m && e.size_m[0] },
    { name: 'size y', colour: '#c2185b', value: (e) => e.size_m && e.size_m[1] },
  ], 'm');
  const body = $('history-table').tBodies[0];
  body.innerHTML = '';
  for (const e of state.history.slice(-50).reverse()) {
    const row = body.insertRow();
    cell(row, e.seq); cell(row, e.valid ? 'yes' : 'no');
    cell(row, e.size_m ? `${e.size_m[0].toFixed(3)} × ${e.size_m[1].toFixed(3)}` : '–');
    cell(row, e.reason || '');
  }
  histogram('hist-t2', state.history.map((e) => e.t2_ms).filter((v) => typeof v === 'number'),
            [0.1, 0.25, 0.5, 1, 2.5, 5]);
  histogram('hist-eka', state.history.map((e) => e.end_known_after_ms)
                          .filter((v) => typeof v === 'number'), [25, 50, 100, 250, 500, 1000]);
}

function addToHistory(s) {
  if (state.history.length && state.history[state.history.length - 1].seq >= s.seq) return;
  state.history.push(s);
  if (state.history.length > 500) state.history.shift();
  drawHistory();
}

// ------------------------------------------------------------ health and config

function badge(id, label, ok, text) {
  const b = $(id);
  b.textContent = text || `${label} ${ok ? 'up' : 'down'}`;
  b.className = 'badge ' + (ok ? 'ok' : 'bad');
}

function showStatus(s) {
  const m8 = s.m8 || {}, pt = s.pt || {}, p = s.pipeline || {}, loss = m8.loss || {};
  if (s.mode === 'replay') {
    // A replay has no links: the capture is the source, not a sensor that is down.
    badge('link-m8', 'M8', true, 'M8 from a capture');
    badge('link-pt', 'PT', true, 'PT from a capture');
  } else {
    badge('link-m8', 'M8', !!m8.connected);
    badge('link-pt', 'PT', !!pt.connected);
  }
  const rows = [
    ['M8 packets / s', m8.packets_per_s !== undefined ? Number(m8.packets_per_s).toFixed(0) : '–'],
    ['M8 packets lost', loss.missing_packets !== undefined ? loss.missing_packets : '–'],
    ['M8 stream gaps', m8.stream_gaps !== undefined ? m8.stream_gaps : '–'],
    ['PT state', pt.state || '–'],
    ['PT polls / timeouts', `${pt.polls !== undefined ? pt.polls : '–'} / ${pt.timeouts !== undefined ? pt.timeouts : '–'}`],
    ['PT round trip p99', pt.rtt_p99_ms !== undefined ? pt.rtt_p99_ms.toFixed(2) + ' ms' : '–'],
    ['cycles (found / valid)', `${p.cycles !== undefined ? p.cycles : '–'} (${p.cycles_found !== undefined ? p.cycles_found : '–'} / ${p.cycles_valid !== undefined ? p.cycles_valid : '–'})`],
    ['scans not evaluated', p.scans_not_evaluated !== undefined ? p.scans_not_evaluated : '–'],
    ['last problem', p.last_result_reason || p.last_reason || 'none'],
    ['scan controller', (s.scan || {}).state || '–'],
    ['uptime', s.uptime_s !== undefined ? (s.uptime_s / 3600).toFixed(2) + ' h' : '–'],
  ];
  const body = $('health').tBodies[0];
  body.innerHTML = '';
  for (const [k, v] of rows) { const r = body.insertRow(); cell(r, k); cell(r, String(v)); }
}

async function getJson(path) {
  const r = await fetch(path, { cache: 'no-store' });
  if (!r.ok) throw new Error(`${path}: HTTP ${r.status}`);
  return r.json();
}

async function pollStatus() {
  try { showStatus(await getJson('/api/status')); } catch (e) { /* shown as links down */ }
  setTimeout(pollStatus, 2000);
}

// ------------------------------------------------------------ actions

async function act(name) {
  const out = $('action-result');
  const token = $('token').value;
  sessionStorage.setItem('hatchd-token', token);
  const headers = { 'Content-Type': 'application/json' };
  if (token) headers['X-Hatch-Token'] = token;
  try {
    const r = await fetch('/api/actions/' + name, { method: 'POST', headers, body: '{}' });
    const body = await r.json();
    out.textContent = r.ok ? `${name}: done ${JSON.stringify(body.data)}` :
      `${name}: refused (${r.status} ${body.code}): ${body.message}`;
    out.className = r.ok ? 'done' : 'refused';
  } catch (e) {
    out.textContent = `${name}: ${e.message}`;
    out.className = 'refused';
  }
}

// ------------------------------------------------------------ start

function connect() {
  const es = new EventSource('/events');
  es.onopen = () => badge('link-events', 'events', true);
  es.onerror = () => badge('link-events', 'events', false);
  es.addEventListener('cycle', (ev) => {
    const c = JSON.parse(ev.data);
    showCycle(c);
    addToHistory(summary(c));
  });
  es.addEventListener('view', (ev) => { drawView(JSON.parse(ev.data)); });
}

async function start() {
  $('token').value = sessionStorage.getItem('hatchd-token') || '';
  $('btn-scan').onclick = () => act('scan');
  $('btn-stop').onclick = () => act('stop');
  $('btn-save').onclick = () => act('save_ring');
  try {
    state.history = (await getJson('/api/history')).filter((e) => e && typeof e.seq === 'number');
    drawHistory();
  } catch (e) { /* the live cycles fill it */ }
  try {
    const cfg = await getJson('/api/config');
    $('config').textContent = cfg.yaml !== undefined ? cfg.yaml : JSON.stringify(cfg, null, 2);
  } catch (e) { $('config').textContent = 'config not available'; }
  connect();
  pollStatus();
}

start();
