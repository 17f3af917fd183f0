// The demo pages' shared code: poll the graph's state, post controls, draw canvas plots.
// Hand-written (no library, no network): lines on a linear or log axis, and a scatter.
'use strict';

const Demo = {
  state: null,
  render: null,
  async poll() {
    try {
      const r = await fetch('/api/state', {cache: 'no-store'});
      if (r.ok) {
        Demo.state = await r.json();
        const t = document.getElementById('sim-time');
        t.dataset.tS = Demo.state.t_s;
        t.dataset.run = Demo.state.run_index;
        t.textContent = `t = ${Demo.state.t_s.toFixed(1)} s (simulation time)`;
        const ph = document.getElementById('phase');
        ph.dataset.phase = Demo.state.phase;
        ph.textContent = Demo.state.phase + (Demo.state.message ? ' - ' + Demo.state.message : '');
        if (Demo.render) Demo.render(Demo.state);
        Demo.renderStatuses(Demo.state.statuses);
      }
    } catch (e) { /* the server restarts the graph: keep polling */ }
    setTimeout(Demo.poll, 300);
  },
  async act(body) {
    const out = document.getElementById('action-result');
    const r = await fetch('/api/action', {method: 'POST', headers: {'Content-Type': 'application/json'},
                                           body: JSON.stringify(body)});
    const j = await r.json();
    out.dataset.ok = r.ok ? '1' : '0';
    out.textContent = r.ok ? ('sent: ' + (j.done || '')) + (j.message ? ' - ' + j.message : '') : ('refused: ' + j.error);
    return j;
  },
  renderStatuses(list) {
    const el = document.getElementById('statuses');
    if (!el) return;
    el.innerHTML = '';
    for (const s of list.slice().reverse()) {
      const li = document.createElement('li');
      li.dataset.status = s.status;
      li.textContent = `${s.kind} ${s.action} ${s.name}: ${s.status}` + (s.role ? ` (${s.role})` : '') +
        (s.t_s !== undefined ? ` at t = ${Number(s.t_s).toFixed(1)} s` : '') + (s.reason ? ` - ${s.reason}` : '');
      el.appendChild(li);
    }
  },
};

// Plot: series = [{t: [...], v: [...], color, label}], opts = {logY, title, yLabel, hlines: [{y, color, label}]}
function plotLines(canvas, series, opts = {}) {
  const ctx = canvas.getContext('2d');
  const W = canvas.width, H = canvas.height, L = 62, R = 10, T = 22, B = 26;
  ctx.clearRect(0, 0, W, H);
  ctx.fillStyle = '#fff'; ctx.fillRect(0, 0, W, H);
  const f = opts.logY ? (v => (v > 0 ? Math.log10(v) : NaN)) : (v => v);
  let tmin = Infinity, tmax = -Infinity, ymin = Infinity, ymax = -Infinity;
  const all = series.concat((opts.hlines || []).map(h => ({t: [], v: [h.y]})));
  for (const s of series) for (const t of s.t) { tmin = Math.min(tmin, t); tmax = Math.max(tmax, t); }
  for (const s of all) for (const v of s.v) { const y = f(v); if (isFinite(y)) { ymin = Math.min(ymin, y); ymax = Math.max(ymax, y); } }
  ctx.fillStyle = '#222'; ctx.font = '13px sans-serif'; ctx.fillText(opts.title || '', L, 15);
  if (!isFinite(tmin) || !isFinite(ymin)) { ctx.fillText('waiting for samples...', L + 10, H / 2); return; }
  if (tmax - tmin < 1e-9) tmax = tmin + 1;
  if (ymax - ymin < 1e-12) { ymax += opts.logY ? 0.5 : Math.max(1e-6, Math.abs(ymax) * 0.05); ymin -= opts.logY ? 0.5 : Math.max(1e-6, Math.abs(ymin) * 0.05); }
  const pad = (ymax - ymin) * 0.05; ymin -= pad; ymax += pad;
  const X = t => L + (t - tmin) / (tmax - tmin) * (W - L - R);
  const Y = y => T + (1 - (y - ymin) / (ymax - ymin)) * (H - T - B);
  ctx.strokeStyle = '#ccc'; ctx.lineWidth = 1; ctx.font = '11px sans-serif'; ctx.fillStyle = '#444';
  for (let k = 0; k <= 4; k++) {
    const y = ymin + (ymax - ymin) * k / 4, py = Y(y);
    ctx.beginPath(); ctx.moveTo(L, py); ctx.lineTo(W - R, py); ctx.stroke();
    ctx.fillText(opts.logY ? Math.pow(10, y).toExponential(1) : (Math.abs(y) >= 1000 ? y.toExponential(1) : y.toPrecision(3)), 2, py + 4);
  }
  for (let k = 0; k <= 4; k++) {
    const t = tmin + (tmax - tmin) * k / 4;
    ctx.fillText(t.toFixed(1) + ' s', X(t) - 14, H - 8);
  }
  for (const h of opts.hlines || []) {
    const y = f(h.y); if (!isFinite(y)) continue;
    ctx.strokeStyle = h.color; ctx.setLineDash([6, 4]); ctx.beginPath(); ctx.moveTo(L, Y(y)); ctx.lineTo(W - R, Y(y)); ctx.stroke();
    ctx.setLineDash([]); ctx.fillStyle = h.color; ctx.fillText(h.label, W - R - 60, Y(y) - 3);
  }
  let lx = L + 220;
  for (const s of series) {
    ctx.strokeStyle = s.color; ctx.lineWidth = s.width || 1.5; ctx.beginPath();
    let pen = false;
    for (let i = 0; i < s.t.length; i++) {
      const y = f(s.v[i]);
      if (!isFinite(y)) { pen = false; continue; }
      if (pen) ctx.lineTo(X(s.t[i]), Y(y)); else ctx.moveTo(X(s.t[i]), Y(y));
      pen = true;
    }
    ctx.stroke();
    if (s.label) { ctx.fillStyle = s.color; ctx.fillText(s.label, lx, 15); lx += ctx.measureText(s.label).width + 14; }
  }
  if (opts.yLabel) { ctx.fillStyle = '#444'; ctx.fillText(opts.yLabel, L + 2, T + 10); }
}

function plotScatter(canvas, points, opts = {}) {
  const ctx = canvas.getContext('2d');
  const W = canvas.width, H = canvas.height, M = 28;
  ctx.fillStyle = '#fff'; ctx.fillRect(0, 0, W, H);
  ctx.fillStyle = '#222'; ctx.font = '13px sans-serif'; ctx.fillText(opts.title || '', 8, 15);
  if (!points || points.length < 2) { ctx.fillText('waiting for samples...', M, H / 2); return; }
  const lim = opts.limit || 3;
  const X = x => M + (x + lim) / (2 * lim) * (W - 2 * M), Y = y => H - M - (y + lim) / (2 * lim) * (H - 2 * M);
  ctx.strokeStyle = '#ddd'; ctx.beginPath(); ctx.moveTo(X(-lim), Y(0)); ctx.lineTo(X(lim), Y(0));
  ctx.moveTo(X(0), Y(-lim)); ctx.lineTo(X(0), Y(lim)); ctx.stroke();
  ctx.strokeStyle = opts.color || '#7b3294'; ctx.lineWidth = 0.8; ctx.beginPath();
  ctx.moveTo(X(points[0][0]), Y(points[0][1]));
  for (const [x, y] of points) ctx.lineTo(X(x), Y(y));
  ctx.stroke();
  ctx.fillStyle = '#444'; ctx.font = '11px sans-serif';
  ctx.fillText(opts.xLabel || '', W - M - 40, Y(0) - 4); ctx.fillText(opts.yLabel || '', X(0) + 4, M - 4);
}

window.addEventListener('load', () => Demo.poll());
