// The dashboard's one self-contained page (inline CSS and JavaScript, nothing fetched but the
// event stream of the same server).
#pragma once

namespace heed::monitor {

inline constexpr const char* kDashboardPage = R"HTML(<!doctype html>
<html lang="en"><head><meta charset="utf-8">
<title>heed monitor</title>
<style>
body{font:14px system-ui,sans-serif;margin:0;background:#111;color:#ddd}
header{display:flex;gap:1em;align-items:center;padding:.5em 1em;background:#1c1c1c}
#banner{flex:1;padding:.6em 1em;border-radius:6px;font-weight:600;font-size:18px;background:#234;color:#9bd}
#banner[data-level=low]{background:#c80;color:#111}
#banner[data-level=high]{background:#c22;color:#fff}
main{display:grid;grid-template-columns:460px 1fr;gap:1em;padding:1em}
canvas{background:#000;border:1px solid #333;display:block}
h2{font-size:13px;margin:.2em 0;color:#999;font-weight:500}
#log{height:260px;overflow:auto;font:12px ui-monospace,monospace;border:1px solid #333;padding:.3em}
#log div[data-level=low]{color:#fc6} #log div[data-level=high]{color:#f66}
#status{color:#999;font:12px ui-monospace,monospace}
</style></head><body>
<header><div id="banner" data-level="info">connecting…</div><div id="status"></div></header>
<main>
<section><h2>Top-down (vehicle frame): ROI, FV/PV wedge, road users</h2>
<canvas id="top" width="440" height="440"></canvas></section>
<section><h2>Head yaw (blue) and pitch (orange), last 20 s; ±away thresholds dashed</h2>
<canvas id="trace" width="700" height="200"></canvas>
<h2>Events</h2><div id="log"></div></section>
</main>
<script>
'use strict';
const heed = window.__heed = {updates: 0, stateTimes: [], events: 0, config: null, last: null};
const banner = document.getElementById('banner'), statusEl = document.getElementById('status');
const logEl = document.getElementById('log');
const topCtx = document.getElementById('top').getContext('2d');
const trace = document.getElementById('trace').getContext('2d');
const headTrace = [];
let warning = 'attentive';
const deg = Math.PI / 180;
const colours = {vehicle: '#6af', pedestrian: '#fd5', cyclist: '#7e7', unknown: '#888'};

function toCanvas(x, y) { const s = 14; return [220 - y * s, 380 - x * s]; }

function drawTop(st) {
  const c = heed.config; if (!c) return;
  topCtx.clearRect(0, 0, 440, 440);
  const [ex, ey] = toCanvas(c.eye_m[0], c.eye_m[1]);
  // ROI: 0 < x <= ahead, |y| <= side, |bearing from the eye| <= half_fov.
  topCtx.save();
  topCtx.beginPath(); topCtx.moveTo(ex, ey);
  const r = 60, h = c.roi.half_fov_deg * deg;
  for (let a = -h; a <= h + 1e-9; a += h / 20) {
    const [px, py] = toCanvas(c.eye_m[0] + r * Math.cos(a), c.eye_m[1] + r * Math.sin(a));
    topCtx.lineTo(px, py);
  }
  topCtx.closePath(); topCtx.clip();
  const [x0, y0] = toCanvas(c.roi.ahead_m, c.roi.side_m), [x1, y1] = toCanvas(0, -c.roi.side_m);
  topCtx.fillStyle = '#1b2b1b'; topCtx.fillRect(x0, y0, x1 - x0, y1 - y0);
  topCtx.restore();
  // The ego.
  const [cx, cy] = toCanvas(0, 0);
  topCtx.fillStyle = '#555'; topCtx.fillRect(cx - 13, cy - 20, 26, 52);
  // FV/PV wedge at the head yaw.
  if (st.yaw_deg !== null && st.available) {
    const yaw = st.yaw_deg * deg;
    for (const [half, col] of [[c.pv_outer_deg, 'rgba(80,160,255,.18)'],
                               [c.fv_half_deg, 'rgba(80,160,255,.35)']]) {
      topCtx.beginPath(); topCtx.moveTo(ex, ey);
      for (let a = yaw - half * deg; a <= yaw + half * deg + 1e-9; a += half * deg / 10) {
        const [px, py] = toCanvas(c.eye_m[0] + 30 * Math.cos(a), c.eye_m[1] + 30 * Math.sin(a));
        topCtx.lineTo(px, py);
      }
      topCtx.closePath(); topCtx.fillStyle = st.away ? 'rgba(255,90,90,.3)' : col; topCtx.fill();
    }
  }
  for (const u of st.users) {
    const [px, py] = toCanvas(u.x, u.y);
    if (px < -10 || px > 450 || py < -10 || py > 450) continue;
    topCtx.beginPath(); topCtx.arc(px, py, u.cls === 'vehicle' ? 8 : 5, 0, 2 * Math.PI);
    topCtx.fillStyle = u.roi ? colours[u.cls] || '#888' : '#444'; topCtx.fill();
    if (u.glanced) { topCtx.lineWidth = 2; topCtx.strokeStyle = '#0f0'; topCtx.stroke(); }
    if (u.unattended) { topCtx.lineWidth = 3; topCtx.strokeStyle = '#f33'; topCtx.stroke(); }
  }
}

function drawTrace(st) {
  trace.clearRect(0, 0, 700, 200);
  const c = heed.config, tEnd = st.t, span = 20;
  const X = t => 700 - (tEnd - t) / span * 700, Y = d => 100 - d * 1.2;
  trace.strokeStyle = '#333'; trace.setLineDash([4, 4]);
  for (const d of [c.away_yaw_deg, -c.away_yaw_deg, c.away_pitch_deg]) {
    trace.beginPath(); trace.moveTo(0, Y(d)); trace.lineTo(700, Y(d)); trace.stroke();
  }
  trace.setLineDash([]);
  for (const [key, col] of [['yaw_deg', '#5af'], ['pitch_deg', '#fa5']]) {
    trace.beginPath(); trace.strokeStyle = col; let pen = false, last = -1;
    for (const p of headTrace) {
      if (p[key] === null || (last >= 0 && p.head_t - last > 0.5)) { pen = false; }
      if (p[key] === null) continue;
      const x = X(p.head_t), y = Y(p[key]);
      if (pen) trace.lineTo(x, y); else trace.moveTo(x, y);
      pen = true; last = p.head_t;
    }
    trace.stroke();
  }
}

function onState(st) {
  heed.updates++; heed.last = st;
  const now = performance.now();
  heed.stateTimes.push(now);
  while (heed.stateTimes.length && now - heed.stateTimes[0] > 2000) heed.stateTimes.shift();
  if (st.head_t !== null && (!headTrace.length || headTrace[headTrace.length - 1].head_t !== st.head_t)) {
    headTrace.push({head_t: st.head_t, yaw_deg: st.yaw_deg, pitch_deg: st.pitch_deg});
  }
  while (headTrace.length && st.t - headTrace[0].head_t > 20) headTrace.shift();
  banner.dataset.level = st.level;
  banner.textContent = st.level === 'info' ? (st.available ? 'attentive' : 'no head data')
                                           : 'WARNING ' + st.level.toUpperCase() + ': ' +
                                             warning.replace(/^(low|high): /, '');
  const rate = heed.stateTimes.length / 2;
  statusEl.textContent = 't=' + st.t.toFixed(2) + '  ' + rate.toFixed(0) + ' updates/s  ' +
                         st.users.length + ' road users';
  drawTop(st); drawTrace(st);
}

function onLog(e) {
  heed.events++;
  if (e.kind === 'warning') warning = e.detail;
  const div = document.createElement('div');
  div.dataset.level = e.level; div.dataset.kind = e.kind;
  div.textContent = e.t.toFixed(2) + '  ' + e.level.padEnd(4) + '  ' + e.kind + '  ' + e.detail;
  logEl.prepend(div);
  while (logEl.childElementCount > 300) logEl.lastElementChild.remove();
}

const source = new EventSource('/events');
source.addEventListener('config', m => { heed.config = JSON.parse(m.data); });
source.addEventListener('state', m => onState(JSON.parse(m.data)));
source.addEventListener('log', m => onLog(JSON.parse(m.data)));
source.onerror = () => { statusEl.textContent = 'stream closed'; source.close(); };
</script></body></html>
)HTML";

}  // namespace heed::monitor
