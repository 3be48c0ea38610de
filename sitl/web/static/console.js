// sitl fault console: one WebSocket to the emulator (frames described in
// sitl/web/console.py), canvases drawn from what it sends. No libraries, nothing fetched.
"use strict";

const WINDOW_S = 30;          // strip charts: last 30 s of sim time
const TRAIL_MAX = 3000;       // track points kept
const N = 4;
const $ = (id) => document.getElementById(id);

const sitl = {                // the page's state, also read by the browser tests
  ws: null, sysid: null, state: null, geo: null, replies: [], charts: [], trail: [],
  nextId: 1, ftc: null, failsafe: null, errors: 0,
};
window.sitl = sitl;

// --- strip chart of one motor ------------------------------------------------------
class Chart {
  constructor(canvas) { this.c = canvas; this.pts = []; }
  clear() { this.pts = []; }
  add(t, fcmd, fact, lam, hat) {
    const p = this.pts;
    if (p.length && t < p[p.length - 1][0]) p.length = 0;   // sim time went back: new run
    p.push([t, fcmd, fact, lam, hat]);
    while (p.length && p[0][0] < t - WINDOW_S) p.shift();
  }
  last(key) {   // the last value plotted of "f_cmd" | "f_act" | "lam" | "lam_hat"
    const k = { f_cmd: 1, f_act: 2, lam: 3, lam_hat: 4 }[key];
    return this.pts.length ? this.pts[this.pts.length - 1][k] : undefined;
  }
  draw(fmax) {
    const g = this.c.getContext("2d"), w = this.c.width, h = this.c.height, p = this.pts;
    g.clearRect(0, 0, w, h);
    const top = 6, bot = h - 14, L = 30, R = w - 26;
    g.strokeStyle = "#eee"; g.fillStyle = "#777"; g.font = "10px sans-serif";
    for (let k = 0; k <= 4; k++) {
      const y = bot - (bot - top) * k / 4;
      g.beginPath(); g.moveTo(L, y); g.lineTo(R, y); g.stroke();
      g.fillText((fmax * k / 4).toFixed(1), 2, y + 3);
      g.fillText((k / 4).toFixed(2), R + 2, y + 3);
    }
    if (!p.length) return;
    const t1 = p[p.length - 1][0], t0 = t1 - WINDOW_S;
    g.fillText(`-${WINDOW_S} s`, L, h - 2); g.fillText(`t = ${t1.toFixed(1)} s`, R - 60, h - 2);
    const X = (t) => L + (R - L) * (t - t0) / WINDOW_S;
    const series = [[1, fmax, "#1565c0"], [2, fmax, "#2e7d32"], [3, 1, "#c62828"], [4, 1, "#8e24aa"]];
    for (const [k, scale, col] of series) {
      g.strokeStyle = col; g.lineWidth = k >= 3 ? 2 : 1.3; g.beginPath();
      let pen = false;
      for (const q of p) {
        if (q[k] === null || q[k] === undefined) { pen = false; continue; }
        const y = bot - (bot - top) * Math.max(0, Math.min(1.05, q[k] / scale));
        if (pen) g.lineTo(X(q[0]), y); else g.moveTo(X(q[0]), y);
        pen = true;
      }
      g.stroke();
    }
    g.lineWidth = 1;
  }
}

// --- requests ----------------------------------------------------------------------
function send(op, fields) {
  if (!sitl.ws || sitl.ws.readyState !== WebSocket.OPEN) { showReply(false, "not connected"); return; }
  const req = Object.assign({ op: op, id: sitl.nextId++, sysid: sitl.sysid }, fields || {});
  sitl.ws.send(JSON.stringify(req));
}
function showReply(ok, text) {
  const r = $("reply");
  r.textContent = (ok ? "" : "refused: ").concat(text.replace(/^refused: /, ""));
  r.className = "reply " + (ok ? "ok" : "err");
  sitl.replies.push({ ok: ok, text: text });
  logLine(null, ok ? 6 : 4, "console: " + text, "console" + (ok ? "" : " err"));
}

// --- the event log -----------------------------------------------------------------
function logLine(t, sev, text, cls) {
  const log = $("log"), d = document.createElement("div");
  const stick = log.scrollTop + log.clientHeight >= log.scrollHeight - 4;
  d.className = cls || ("s" + sev);
  d.textContent = (t === null ? "        " : t.toFixed(2).padStart(8)) + "  " + text;
  log.appendChild(d);
  while (log.childNodes.length > 500) log.removeChild(log.firstChild);
  if (stick) log.scrollTop = log.scrollHeight;
}
function onEvents(evs) {
  for (const e of evs) {
    logLine(e.t, e.sev, e.text || e.kind);
    if (e.kind === "fault" && "ftc" in e.data) sitl.ftc = e.data.ftc ? e.text : null;
    // a failsafe banner stays until its "regained" (INFO) or the next arming
    if (e.kind === "failsafe") sitl.failsafe = e.sev <= 4 ? e.text : null;
    if (e.kind === "arm") sitl.failsafe = null;
  }
  banner("b-ftc", sitl.ftc ? "rotor-loss mode: " + sitl.ftc : null);
  banner("b-failsafe", sitl.failsafe ? "failsafe: " + sitl.failsafe : null);
}
function banner(id, text) {
  const b = $(id);
  b.hidden = !text;
  if (text) b.textContent = text;
}

// --- drawing -----------------------------------------------------------------------
const deg = (r) => r * 180 / Math.PI;
const fmt = (x, d) => (x === null || x === undefined) ? "-" : x.toFixed(d);

function onState(s) {
  sitl.state = s;
  $("simtime").textContent = s.t.toFixed(2);
  $("speed").textContent = s.speed === null ? "max" : s.speed + "x";
  $("mode").textContent = s.mode;
  $("armed").textContent = s.armed ? "ARMED" : "disarmed";
  $("landed").textContent = s.landed;
  $("battery").textContent = `${fmt(s.battery.v, 2)} V ${fmt(100 * s.battery.remaining, 0)} %`;
  const ws = Math.hypot(s.wind[0], s.wind[1]);   // NED, the direction it blows from
  $("wind").textContent = `${fmt(ws, 1)} m/s` +
    (ws > 0 ? ` from ${fmt((deg(Math.atan2(-s.wind[1], -s.wind[0])) + 360) % 360, 0)} deg` : "");
  $("failures").textContent = s.failures.length ? s.failures.join(", ") : "none";
  $("alt").textContent = fmt(s.alt, 2);
  $("hspeed").textContent = fmt(s.hspeed, 2);
  $("vspeed").textContent = fmt(s.vspeed, 2);
  $("rp").textContent = `${fmt(deg(s.euler[0]), 1)} / ${fmt(deg(s.euler[1]), 1)}`;
  $("yaw").textContent = fmt((deg(s.euler[2]) + 360) % 360, 0);
  $("ne").textContent = `${fmt(s.pos[0], 1)}, ${fmt(s.pos[1], 1)}`;
  banner("b-crash", s.crashed ? "CRASH: " + s.crash_reason : null);
  $("b-fence").hidden = !s.fence.breached;
  const tr = sitl.trail, last = tr[tr.length - 1];
  if (!last || Math.hypot(last[0] - s.pos[0], last[1] - s.pos[1]) > 0.05) tr.push([s.pos[0], s.pos[1]]);
  if (tr.length > TRAIL_MAX) tr.splice(0, tr.length - TRAIL_MAX);
  sitl.charts.forEach((ch, i) => {
    ch.add(s.t, s.f_cmd[i], s.f_act[i], s.lam[i], s.lam_hat ? s.lam_hat[i] : null);
    const m = document.querySelectorAll(".motor")[i];
    const hat = s.lam_hat ? `  est. λ ${fmt(s.lam_hat[i], 2)} ± ${fmt(s.lam_sigma[i], 2)}`
                          : "  est. λ -";
    m.querySelector(".mvals").textContent =
      `f_cmd ${fmt(s.f_cmd[i], 2)} N  f_act ${fmt(s.f_act[i], 2)} N  λ ${fmt(s.lam[i], 2)}${hat}`;
    const sl = m.querySelector(".lam");
    if (document.activeElement !== sl) { sl.value = s.lam_set[i]; m.querySelector(".lamv").value = fmt(s.lam_set[i], 2); }
  });
  if (!sitl.pending) { sitl.pending = true; requestAnimationFrame(redraw); }
}

function redraw() {
  sitl.pending = false;
  const s = sitl.state;
  if (!s) return;
  sitl.charts.forEach((ch) => ch.draw(s.f_max));
  drawTrack(s);
  drawAttitude(s.euler[0], s.euler[1]);
}

function drawTrack(s) {
  const c = $("track"), g = c.getContext("2d"), w = c.width, h = c.height, geo = sitl.geo;
  g.clearRect(0, 0, w, h);
  const pts = [[0, 0], [s.pos[0], s.pos[1]]].concat(sitl.trail.slice(-600));
  if (geo) pts.push(geo.home, ...geo.waypoints, ...geo.rally);
  let r = 5;   // [m] half-size of the view, around the centre of what is shown
  let cn = 0, ce = 0;
  const ns = pts.map((p) => p[0]), es = pts.map((p) => p[1]);
  cn = (Math.max(...ns) + Math.min(...ns)) / 2; ce = (Math.max(...es) + Math.min(...es)) / 2;
  r = Math.max(r, (Math.max(...ns) - Math.min(...ns)) / 2 * 1.2, (Math.max(...es) - Math.min(...es)) / 2 * 1.2);
  if (geo && geo.fence_r > 0 && geo.fence_r < 3 * r) { r = Math.max(r, geo.fence_r * 1.1); cn = geo.home[0]; ce = geo.home[1]; }
  const k = (Math.min(w, h) / 2) / r;
  const P = (n, e) => [w / 2 + (e - ce) * k, h / 2 - (n - cn) * k];   // north up, east right
  // grid with a metre scale
  const step = Math.pow(10, Math.floor(Math.log10(r))) * (r / Math.pow(10, Math.floor(Math.log10(r))) > 5 ? 2 : 1);
  g.strokeStyle = "#eee"; g.fillStyle = "#999"; g.font = "10px sans-serif";
  for (let v = Math.ceil((ce - r) / step) * step; v <= ce + r; v += step) {
    const [x] = P(0, v); g.beginPath(); g.moveTo(x, 0); g.lineTo(x, h); g.stroke();
  }
  for (let v = Math.ceil((cn - r) / step) * step; v <= cn + r; v += step) {
    const [, y] = P(v, 0); g.beginPath(); g.moveTo(0, y); g.lineTo(w, y); g.stroke();
  }
  g.fillText(`grid ${step} m   N up, E right`, 4, h - 4);
  if (geo && geo.fence_r > 0) {
    const [x, y] = P(geo.home[0], geo.home[1]);
    g.strokeStyle = "#ef6c00"; g.setLineDash([6, 4]); g.beginPath();
    g.arc(x, y, geo.fence_r * k, 0, 2 * Math.PI); g.stroke(); g.setLineDash([]);
  }
  if (geo && geo.waypoints.length) {
    g.strokeStyle = "#90a4ae"; g.beginPath();
    geo.waypoints.forEach((p, i) => { const [x, y] = P(p[0], p[1]); if (i) g.lineTo(x, y); else g.moveTo(x, y); });
    g.stroke();
    for (const p of geo.waypoints) {
      const [x, y] = P(p[0], p[1]);
      g.fillStyle = p[2] === geo.current ? "#ff6f00" : "#546e7a";
      g.beginPath(); g.arc(x, y, 4, 0, 2 * Math.PI); g.fill(); g.fillText(String(p[2]), x + 5, y - 5);
    }
  }
  if (geo) for (const p of geo.rally) {
    const [x, y] = P(p[0], p[1]); g.fillStyle = "#6a1b9a"; g.fillRect(x - 4, y - 4, 8, 8); g.fillText("R", x + 5, y - 5);
  }
  if (geo) { const [x, y] = P(geo.home[0], geo.home[1]); g.fillStyle = "#2e7d32"; g.font = "bold 12px sans-serif"; g.fillText("H", x - 4, y + 4); g.font = "10px sans-serif"; }
  g.strokeStyle = "#1e88e5"; g.beginPath();
  sitl.trail.forEach((p, i) => { const [x, y] = P(p[0], p[1]); if (i) g.lineTo(x, y); else g.moveTo(x, y); });
  g.stroke();
  const [x, y] = P(s.pos[0], s.pos[1]), yaw = s.euler[2];
  g.save(); g.translate(x, y); g.rotate(yaw); g.fillStyle = s.crashed ? "#c62828" : "#0d47a1";
  g.beginPath(); g.moveTo(0, -11); g.lineTo(7, 8); g.lineTo(0, 4); g.lineTo(-7, 8); g.closePath(); g.fill();
  g.restore();
}

function drawAttitude(roll, pitch) {
  const c = $("attitude"), g = c.getContext("2d"), w = c.width, h = c.height;
  g.save(); g.clearRect(0, 0, w, h);
  g.beginPath(); g.arc(w / 2, h / 2, w / 2 - 2, 0, 2 * Math.PI); g.clip();
  g.translate(w / 2, h / 2); g.rotate(-roll);
  const off = deg(pitch) * 2;   // 2 px per degree of pitch
  g.fillStyle = "#64b5f6"; g.fillRect(-w, -h * 2 + off, 2 * w, 2 * h);
  g.fillStyle = "#8d6e63"; g.fillRect(-w, off, 2 * w, 2 * h);
  g.strokeStyle = "#fff"; g.beginPath(); g.moveTo(-w, off); g.lineTo(w, off); g.stroke();
  g.restore();
  g.strokeStyle = "#ffeb3b"; g.lineWidth = 3; g.beginPath();
  g.moveTo(w / 2 - 35, h / 2); g.lineTo(w / 2 - 10, h / 2); g.moveTo(w / 2 + 10, h / 2); g.lineTo(w / 2 + 35, h / 2);
  g.stroke(); g.lineWidth = 1;
}

// --- set-up ------------------------------------------------------------------------
function buildMotors() {
  const tpl = $("motor-tpl");
  for (let i = 1; i <= N; i++) {
    const node = tpl.content.firstElementChild.cloneNode(true);
    node.querySelector(".mname").textContent = `motor ${i}`;
    const sl = node.querySelector(".lam"), out = node.querySelector(".lamv");
    sl.id = `lam${i}`;
    sl.addEventListener("input", () => { out.value = Number(sl.value).toFixed(2); });
    sl.addEventListener("change", () => { send("lambda", { motor: i, value: Number(sl.value) }); sl.blur(); });
    node.querySelector(".off").id = `off${i}`;
    node.querySelector(".off").addEventListener("click", () => send("motor_off", { motor: i }));
    node.querySelector(".glitch").id = `glitch${i}`;
    node.querySelector(".gdur").id = `gdur${i}`;
    node.querySelector(".glitch").addEventListener("click", () =>
      send("glitch", { motor: i, duration: Number(node.querySelector(".gdur").value) }));
    node.querySelector(".restore").addEventListener("click", () => send("motor_ok", { motor: i }));
    $("motors").appendChild(node);
    sitl.charts.push(new Chart(node.querySelector(".chart")));
  }
  document.querySelectorAll("button[data-op]").forEach((b) => b.addEventListener("click", () => {
    const op = b.dataset.op;
    send(op, op === "takeoff" ? { alt: Number($("to-alt").value) } : {});
  }));
  $("wind-set").addEventListener("click", () =>
    send("wind", { speed: Number($("wind-spd").value), dir: Number($("wind-dir").value) }));
  $("sensor-set").addEventListener("click", () =>
    send("sensor", { sensor: $("sensor").value, failure: $("sensor-failure").value }));
  $("vehicle").addEventListener("change", () => select(Number($("vehicle").value)));
}

function select(sysid) {
  sitl.sysid = sysid; sitl.trail = []; sitl.geo = null; sitl.ftc = null; sitl.failsafe = null;
  sitl.charts.forEach((c) => c.clear());
  $("log").textContent = "";
  send("select", { sysid: sysid });
}

function connect() {
  const token = new URLSearchParams(location.search).get("token") || "";
  const ws = new WebSocket(`ws://${location.host}/ws?token=${encodeURIComponent(token)}`);
  sitl.ws = ws;
  ws.onopen = () => { $("link").textContent = "connected"; $("link").className = "good"; };
  ws.onclose = () => {
    $("link").textContent = "disconnected: retrying"; $("link").className = "bad";
    setTimeout(connect, 2000);
  };
  ws.onmessage = (m) => {
    const f = JSON.parse(m.data);
    if (f.type === "hello") {
      const sel = $("vehicle"); sel.textContent = "";
      for (const id of f.vehicles) { const o = document.createElement("option"); o.value = id; o.textContent = `sysid ${id}`; sel.appendChild(o); }
      const keep = f.vehicles.includes(sitl.sysid) ? sitl.sysid : f.vehicles[0];
      sel.value = keep; select(keep);
    } else if (f.sysid !== undefined && f.sysid !== sitl.sysid) {
      return;   // a frame of the vehicle shown before the last selection
    } else if (f.type === "state") onState(f);
    else if (f.type === "geo") sitl.geo = f;
    else if (f.type === "events") onEvents(f.events);
    if (f.type === "reply") showReply(f.ok, f.text);
  };
}

buildMotors();
connect();
