// synth play: draws the game the server keeps and sends the person's moves (docs/planner.md).
// The server holds the game: a reload or a new tab fetches it again from /api/state.
"use strict";

const KEYS = { ArrowUp: "up", ArrowDown: "down", ArrowLeft: "left", ArrowRight: "right",
  " ": "stay", ".": "stay" };
const COLOURS = { free: [255, 255, 255], wall: [43, 43, 43], seen: [255, 226, 138] };

let map = null;      // /api/map
let busy = false;    // one move in flight at a time
window.playState = null;  // the last state drawn (read by the browser test)
window.playReady = false;

function bits(b64, n) {
  const raw = atob(b64);
  const out = new Uint8Array(n);
  for (let i = 0; i < n; i++) {
    out[i] = (raw.charCodeAt(i >> 3) >> (7 - (i & 7))) & 1;
  }
  return out;
}

async function api(path, body) {
  const opts = body === undefined ? {} : {
    method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) };
  const res = await fetch(path, opts);
  const data = await res.json();
  if (!res.ok) {
    const err = new Error(data.error || res.statusText);
    err.state = data.state;
    throw err;
  }
  return data;
}

function scale() {
  return Math.max(1, Math.floor(640 / Math.max(map.height, map.width)));
}

function drawMap(s) {
  const canvas = document.getElementById("map");
  const px = scale();
  canvas.width = map.width * px;
  canvas.height = map.height * px;
  const ctx = canvas.getContext("2d");
  const n = map.height * map.width;
  const sees = bits(s.sees, n);
  const img = ctx.createImageData(map.width, map.height);
  for (let i = 0; i < n; i++) {
    const c = !map.freeBits[i] ? COLOURS.wall : (sees[i] ? COLOURS.seen : COLOURS.free);
    img.data.set([c[0], c[1], c[2], 255], 4 * i);
  }
  const off = document.createElement("canvas");
  off.width = map.width;
  off.height = map.height;
  off.getContext("2d").putImageData(img, 0, 0);
  ctx.imageSmoothingEnabled = false;
  ctx.drawImage(off, 0, 0, canvas.width, canvas.height);

  const b = map.block * px;  // one game location on screen
  const fill = (cells, style) => {
    ctx.fillStyle = style;
    for (const [r, c] of cells) ctx.fillRect(c * b, r * b, b, b);
  };
  fill(s.winning, "rgba(40, 160, 70, 0.30)");
  fill(s.belief, s.target_seen ? "rgba(230, 80, 30, 0.25)" : "rgba(230, 80, 30, 0.45)");
  ctx.fillStyle = "#d62728";  // alarm cells, then cameras as triangles (map cells)
  for (const [r, c] of map.alarms || []) ctx.fillRect(c * px, r * px, px, px);
  for (const [r, c] of map.cameras || []) {
    const x = (c + 0.5) * px, y = (r + 0.5) * px, h = Math.max(6, 3 * px);
    ctx.beginPath();
    ctx.moveTo(x, y - h);
    ctx.lineTo(x - h, y + h);
    ctx.lineTo(x + h, y + h);
    ctx.closePath();
    ctx.fillStyle = "#6a3d9a";
    ctx.fill();
    ctx.strokeStyle = "#000";
    ctx.lineWidth = 1;
    ctx.stroke();
  }
  ctx.fillStyle = "#1f5fbf";
  const dot = Math.max(2, b / 4);
  for (const [r, c] of s.reach) ctx.fillRect(c * b + b / 2 - dot / 2, r * b + b / 2 - dot / 2, dot, dot);
  if (s.plan.length > 1) {
    ctx.strokeStyle = "#0b3d91";
    ctx.lineWidth = Math.max(2, px);
    ctx.beginPath();
    s.plan.forEach(([r, c], i) => {
      const x = (c + 0.5) * px, y = (r + 0.5) * px;
      if (i === 0) ctx.moveTo(x, y); else ctx.lineTo(x, y);
    });
    ctx.stroke();
  }
  const disc = (x, y, rad, colour) => {
    ctx.beginPath();
    ctx.arc(x, y, rad, 0, 2 * Math.PI);
    ctx.fillStyle = colour;
    ctx.fill();
    ctx.lineWidth = 2;
    ctx.strokeStyle = "#000";
    ctx.stroke();
  };
  const [tr, tc] = s.target_location;
  const rad = Math.max(5, Math.min(14, 0.4 * b));
  disc((tc + 0.5) * b, (tr + 0.5) * b, rad, s.target_seen ? "#d62728" : "rgba(214, 39, 40, 0.4)");
  const team = ["#0072bd", "#2ca02c", "#9467bd", "#8c564b"];  // a team: one colour per agent
  (s.agents || [s.agent]).forEach(([ar, ac], i) => {
    disc((ac + 0.5) * px, (ar + 0.5) * px, rad, team[i % team.length]);
  });
  canvas.classList.toggle("escaped", s.escaped);
  document.getElementById("escaped").hidden = !s.escaped;
}

function drawGain(s) {
  const canvas = document.getElementById("gain");
  const ctx = canvas.getContext("2d");
  const w = canvas.width, h = canvas.height, pad = 28;
  ctx.clearRect(0, 0, w, h);
  const ys = s.receding;
  const top = Math.max(0.05, ...ys);
  const span = Math.max(60, ys.length - 1);
  ctx.strokeStyle = "#999";
  ctx.lineWidth = 1;
  ctx.strokeRect(pad, 6, w - pad - 6, h - pad - 6);
  ctx.fillStyle = "#444";
  ctx.font = "11px sans-serif";
  ctx.fillText(top.toFixed(2), 0, 14);
  ctx.fillText("0", 14, h - pad);
  ctx.fillText(`receding gain per step: sum ${s.receding_sum.toFixed(3)}`, pad + 4, h - 8);
  ctx.strokeStyle = "#0072bd";
  ctx.lineWidth = 1.5;
  ctx.beginPath();
  ys.forEach((y, i) => {
    const x = pad + (i / span) * (w - pad - 6);
    const yy = h - pad - (y / top) * (h - pad - 12);
    if (i === 0) ctx.moveTo(x, yy); else ctx.lineTo(x, yy);
  });
  ctx.stroke();
}

function show(s) {
  window.playState = s;
  drawMap(s);
  drawGain(s);
  const know = s.target_seen ? "target seen" : `target hidden (belief of ${s.belief.length} locations)`;
  document.getElementById("status").textContent =
    `game ${s.game}, step ${s.step}: ${know}; receding gain ${s.receding_sum.toFixed(3)}; ` +
    `guard violations ${s.guard_violations}; ${s.in_w ? "in W" : "OUTSIDE W"}`;
}

function say(text) {
  document.getElementById("message").textContent = text;
}

async function move(direction) {
  if (busy) return;
  busy = true;
  try {
    show(await api("/api/move", { move: direction }));
    say("");
  } catch (err) {
    if (err.state) show(err.state);
    say(err.message);
  } finally {
    busy = false;
  }
}

document.addEventListener("keydown", (ev) => {
  const dir = KEYS[ev.key];
  if (dir === undefined || map === null) return;
  ev.preventDefault();
  move(dir);
});

document.getElementById("reset").addEventListener("click", async () => {
  try { show(await api("/api/reset", {})); say("new game"); } catch (err) { say(err.message); }
});

(async function start() {
  try {
    map = await api("/api/map");
    map.freeBits = bits(map.free, map.height * map.width);
    document.getElementById("title").textContent =
      `${map.title}: ${map.objective}, K = ${map.K}, ${map.planner} planner`;
    show(await api("/api/state"));
    window.playReady = true;
  } catch (err) {
    say(`cannot reach the game: ${err.message}`);
  }
})();
