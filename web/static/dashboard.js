// The carga dashboard: telemetry over the WebSocket, commands over REST, the scene in an iframe.
// Plain JavaScript, no build step. The token is kept in sessionStorage (this tab only).
"use strict";

const $ = (id) => document.getElementById(id);
const state = { config: null, token: sessionStorage.getItem("carga.token") || "", role: null,
                ws: null, retry: null, stations: {} };
const DRIVE = new Set(["operator", "admin"]);
const errorChart = new RollingChart($("chart-error"), [{ label: "error", color: "#d9480f" }]);
const wheelChart = new RollingChart($("chart-wheels"), [
  { label: "left", color: "#1c7ed6" }, { label: "right", color: "#37b24d" }]);

function headers(extra = {}) {
  const h = { ...extra };
  if (state.token) h.Authorization = `Bearer ${state.token}`;
  return h;
}

async function api(method, path, body) {
  const init = { method, headers: headers(body ? { "Content-Type": "application/json" } : {}) };
  if (body) init.body = JSON.stringify(body);
  const reply = await fetch(`/api/v1${path}`, init);
  let data = null;
  try { data = await reply.json(); } catch (_) { /* no body */ }
  if (!reply.ok) {
    const detail = data && (data.detail || data.error || data.message);
    throw new Error(`${reply.status}: ${typeof detail === "string" ? detail : JSON.stringify(detail)}`);
  }
  return data;
}

function say(text, ok = false) {
  const m = $("message");
  m.textContent = text;
  m.style.color = ok ? "#2b8a3e" : "#c92a2a";
}

function fmt(v, digits = 2) { return v == null || !isFinite(v) ? "–" : Number(v).toFixed(digits); }
function deg(rad) { return fmt((rad * 180) / Math.PI, 0); }

// -- login and roles ---------------------------------------------------------------------

async function whoami() {
  if (state.config.auth === "open") return "admin";
  if (!state.token) return null;
  const reply = await fetch("/dashboard/whoami", { headers: headers() });
  if (!reply.ok) return null;
  return (await reply.json()).role;
}

function applyRole() {
  const open = state.config.auth === "open";
  const login = $("login");
  if (open) login.dataset.open = ""; else delete login.dataset.open;
  $("who").textContent = open ? "open mode (no login)" :
    state.role ? `signed in: ${state.role}` : "not signed in";
  $("login-form").hidden = open || !!state.role;
  $("logout").hidden = open || !state.role;
  const drive = DRIVE.has(state.role);
  document.querySelectorAll(".drive button, .drive select, #reset").forEach((b) => {
    b.disabled = !drive;
    b.title = drive ? "" : "needs an operator token";
  });
  $("estop").disabled = !state.role;
  document.body.dataset.role = state.role || "";
}

async function signIn(token) {
  state.token = token;
  state.role = await whoami();
  if (state.role) sessionStorage.setItem("carga.token", token);
  else { sessionStorage.removeItem("carga.token"); state.token = ""; }
  applyRole();
  if (!state.role && token) say("unknown token");
  embedScene();
  connect();
  loadStations();
}

// -- the scene ---------------------------------------------------------------------------

function embedScene() {
  const scene = state.config.scene;
  const frame = $("scene");
  if (!scene) { frame.hidden = true; $("scene-off").hidden = false; return; }
  const secure = location.protocol === "https:";
  const q = state.token ? `?token=${encodeURIComponent(state.token)}` : "";
  let src;
  if (scene.mode === "relay") {
    const ws = `${secure ? "wss" : "ws"}://${location.host}/viser${q}`;
    src = `/viser/?websocket=${encodeURIComponent(ws)}`;
  } else {
    const base = `${location.protocol}//${location.hostname}:${scene.port}`;
    const ws = `${secure ? "wss" : "ws"}://${location.hostname}:${scene.port}/${q}`;
    src = q ? `${base}/?websocket=${encodeURIComponent(ws)}` : `${base}/`;
  }
  if (frame.dataset.src !== src) { frame.dataset.src = src; frame.src = src; }
}

// -- telemetry ---------------------------------------------------------------------------

function connect() {
  if (state.ws) { state.ws.onclose = null; state.ws.close(); }
  if (state.config.auth !== "open" && !state.role) return;
  const proto = location.protocol === "https:" ? "wss" : "ws";
  const q = new URLSearchParams({ rate_hz: "5" });
  if (state.token) q.set("token", state.token);
  const ws = new WebSocket(`${proto}://${location.host}/api/v1/telemetry?${q}`);
  state.ws = ws;
  ws.onmessage = (e) => {
    const m = JSON.parse(e.data);
    if (m.type === "tick") tick(m);
    else if (m.type === "event") event(m);
    else if (m.type === "job") {
      const j = m.job || {};
      event({ t_s: m.t_s, kind: `job #${j.id}`,
              detail: `${m.kind} ${j.pickup} → ${j.dropoff} ${m.detail || ""}` });
      loadJobs();
    }
  };
  ws.onclose = () => {
    $("link-pill").textContent = "console offline";
    $("link-pill").className = "pill bad";
    clearTimeout(state.retry);
    state.retry = setTimeout(connect, 2000);
  };
}

function tick(m) {
  const pill = $("status-pill");
  pill.textContent = m.estopped ? "E-STOP" : m.status;
  pill.className = `pill ${m.estopped ? "estop" : m.status}`;
  $("link-pill").textContent = m.link_ok ? "link ok" : "link lost";
  $("link-pill").className = `pill ${m.link_ok ? "ok" : "bad"}`;
  $("m-status").textContent = m.status + (m.mode && m.mode !== "none" ? ` (${m.mode})` : "");
  $("m-reason").textContent = m.reason || "–";
  $("m-goal").textContent = m.goal ? `(${fmt(m.goal.x)}, ${fmt(m.goal.y)}) m, ${deg(m.goal.theta)}°` : "–";
  $("m-error").textContent = `${fmt(m.error_m, 3)} m`;
  $("m-zone").textContent = `${m.zone} · ${m.replans}`;
  const p = m.pose;
  $("r-pose").textContent = `(${fmt(p.x)}, ${fmt(p.y)}) m, ${deg(p.theta)}°`;
  $("r-pose").dataset.x = p.x; $("r-pose").dataset.y = p.y;
  $("r-speed").textContent = `${fmt(m.v_mps)} m/s · ${fmt(m.omega_radps)} rad/s`;
  $("r-wheels").textContent = `L ${fmt(m.left_mps)} · R ${fmt(m.right_mps)} m/s`;
  $("r-battery").textContent = `${fmt(m.battery_v, 1)} V`;
  $("r-time").textContent = `${fmt(m.t_s, 1)} s`;
  if (m.status === "moving") errorChart.add(m.t_s, [m.error_m]);
  wheelChart.add(m.t_s, [m.left_mps, m.right_mps]);
}

function event(m) {
  const li = document.createElement("li");
  li.textContent = `${fmt(m.t_s, 1)} s  ${m.kind}: ${m.detail}`;
  if (["failed", "estop", "watchdog"].includes(m.kind)) li.className = "red";
  if (m.kind === "arrived") li.className = "green";
  const list = $("events");
  list.prepend(li);
  while (list.children.length > 50) list.lastChild.remove();
}

function redraw() { errorChart.draw(); wheelChart.draw(); requestAnimationFrame(redraw); }

// -- stations, commands and jobs ---------------------------------------------------------

async function loadStations() {
  if (state.config.auth !== "open" && !state.role) return;
  try {
    const maps = await api("GET", "/maps");
    const active = maps.find((m) => m.active) || maps[0];
    state.stations = active ? active.stations : {};
  } catch (_) { state.stations = {}; }
  const sel = $("station");
  sel.replaceChildren(...Object.keys(state.stations).map((n) => new Option(n, n)));
}

async function command(label, method, path, body) {
  try {
    await api(method, path, body);
    say(`${label}: ok`, true);
  } catch (err) {
    say(`${label} refused: ${err.message}`);
  }
}

async function loadJobs() {
  if (state.config.auth !== "open" && !state.role) return;
  let reply;
  try { reply = await fetch("/api/v1/jobs", { headers: headers() }); } catch (_) { return; }
  if (reply.status === 404) { $("jobs-note").textContent = "no jobs service on this console"; return false; }
  if (!reply.ok) { $("jobs-note").textContent = `jobs: ${reply.status}`; return; }
  let rows = await reply.json();
  if (!Array.isArray(rows)) rows = rows.items || rows.jobs || [];
  const cols = ["id", "state", "pickup", "dropoff", "payload_kg", "priority", "robot", "reason",
    "updated_at"].filter((c) => rows.some((r) => c in r));
  const show = cols.length ? cols : Object.keys(rows[0] || {}).slice(0, 5);
  const cell = (v) => (Array.isArray(v) ? `${v.length}` :
    v && typeof v === "object" ? (v.name || JSON.stringify(v)) : v ?? "");
  $("jobs").tHead.replaceChildren(row(show.map((c) => c), "th"));
  $("jobs").tBodies[0].replaceChildren(...rows.slice(0, 30).map((r) => row(show.map((c) => cell(r[c])), "td")));
  $("jobs-note").textContent = rows.length ? `${rows.length} jobs` : "no jobs";
  return true;
}

function row(values, tag) {
  const tr = document.createElement("tr");
  values.forEach((v) => { const c = document.createElement(tag); c.textContent = String(v); tr.append(c); });
  return tr;
}

function wire() {
  $("login-form").addEventListener("submit", (e) => { e.preventDefault(); signIn($("token").value.trim()); });
  $("logout").addEventListener("click", () => { sessionStorage.removeItem("carga.token"); signIn(""); });
  $("go-station").addEventListener("click", () => {
    const s = state.stations[$("station").value];
    if (!s) { say("this map has no stations"); return; }
    command("Go", "POST", "/navigation/goal", { goal: { x: s.x, y: s.y, theta: s.theta } });
  });
  $("cancel").addEventListener("click", () => command("Cancel", "POST", "/navigation/cancel"));
  $("stop").addEventListener("click", () => command("Stop", "POST", "/robot/stop"));
  $("reset").addEventListener("click", () => command("Reset", "POST", "/robot/reset"));
  $("estop").addEventListener("click", () => command("E-stop", "POST", "/robot/estop"));
}

async function main() {
  // `carga serve` may print a link with the token in the fragment (never sent to a server)
  const fragment = new URLSearchParams(location.hash.slice(1));
  if (fragment.get("token")) {
    state.token = fragment.get("token");
    history.replaceState(null, "", location.pathname + location.search);
  }
  state.config = await (await fetch("/dashboard/config.json")).json();
  wire();
  await signIn(state.token);
  requestAnimationFrame(redraw);
  const poll = async () => { if ((await loadJobs()) !== false) setTimeout(poll, 3000); };
  poll();
}

main();
