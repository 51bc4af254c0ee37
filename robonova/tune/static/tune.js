// robonova tune: the page. Sliders -> POST /api/plan (one in flight, the latest values next)
// -> readouts; then GET /api/walk -> the scene, replayed at the table's real time.
// docs/tuner.md tells the endpoints.
"use strict";

const boot = JSON.parse(document.querySelector('meta[name="robonova-boot"]').content);
const $ = (id) => document.getElementById(id);

// what tests and bench/tune.py read
const tune = window.tune = {
  ready: false, revision: 0, sceneRevision: 0, sceneDigest: "", planned: 0, errors: 0,
  lastLatencyMs: null, lastError: "", readouts: {}, inputAt: null,
};

async function api(path, body) {
  const opts = { headers: { "X-Robonova-Token": boot.token }, cache: "no-store" };
  if (body !== undefined) {
    opts.method = "POST";
    opts.headers["Content-Type"] = "application/json";
    opts.body = JSON.stringify(body);
  }
  const r = await fetch(path, opts);
  let data = {};
  try { data = await r.json(); } catch (e) { data = { error: `${r.status} ${r.statusText}` }; }
  return { ok: r.ok, status: r.status, data };
}

// the header: the walk on screen, then the outcome of the last action (or what is running)
let walkLine = "loading…", outcome = null;

function setStatus() {
  const st = $("status");
  const text = outcome ? `${walkLine} · ${outcome.text}` : walkLine;
  st.textContent = text;
  st.title = text;
  st.className = "status" + (outcome && outcome.kind ? " " + outcome.kind : "");
  tune.status = text;
}

function setOutcome(text, kind) {
  outcome = text ? { text, kind } : null;
  setStatus();
}

function setMessage(text, error) {
  const m = $("message");
  m.textContent = text || "";
  m.className = "message" + (error ? " error" : "");
}

// --- sliders ------------------------------------------------------------------------------

let config = null;
const fields = {};  // name -> {kind, range, number, select, auto, box}

function fmt(v, step) {
  if (v === null || v === undefined) return "";
  const d = step >= 1 ? 0 : Math.max(0, Math.ceil(-Math.log10(step)) + 1);
  return Number(v).toFixed(d).replace(/(\.\d*?)0+$/, "$1").replace(/\.$/, "");
}

function buildSliders() {
  const form = $("sliders");
  for (const p of config.parameters) {
    const box = document.createElement("div");
    box.className = "param";
    box.id = "param-" + p.name;
    // the label shows the slider's own range; the box beside it takes any value the planner accepts
    const unit = p.unit && p.unit !== "side" ? p.unit : "";
    const span = p.slider ? `${p.slider[0]}…${p.slider[1]} ${unit}` : unit;
    const hard = p.lo !== null ? `; the box takes ${p.lo}…${p.hi} ${unit}` : "";
    box.innerHTML = `<label title="${p.meaning}${hard}"><span class="name">${p.name}${p.symbol ? " (" + p.symbol + ")" : ""}</span>` +
      `<span class="unit">${span}</span></label><div class="row"></div>`;
    const row = box.querySelector(".row");
    const f = { kind: p.kind, box, step: p.step, optional: p.optional };
    if (p.kind === "side") {
      const s = document.createElement("select");
      s.name = p.name;
      for (const side of ["left", "right"]) s.add(new Option(side, side));
      s.addEventListener("change", changed);
      row.appendChild(s);
      f.select = s;
    } else {
      const r = document.createElement("input");
      r.type = "range"; r.name = p.name; r.min = p.slider[0]; r.max = p.slider[1]; r.step = p.step;
      r.setAttribute("aria-label", p.name);
      const n = document.createElement("input");
      n.type = "number"; n.step = p.step; n.name = p.name + "-number";
      n.setAttribute("aria-label", p.name + " value");
      const edited = () => { f.exact = null; f.unset = false; if (f.auto) f.auto.checked = false; changed(); };
      r.addEventListener("input", () => { n.value = r.value; edited(); });
      n.addEventListener("input", () => { r.value = n.value; edited(); });
      row.appendChild(r); row.appendChild(n);
      f.range = r; f.number = n;
      if (p.optional) {
        const a = document.createElement("label");
        a.className = "auto";
        a.innerHTML = '<input type="checkbox"> t_p / 2';
        f.auto = a.querySelector("input");
        f.auto.addEventListener("change", () => { f.unset = f.auto.checked; changed(); });
        row.appendChild(a);
      }
    }
    fields[p.name] = f;
    form.appendChild(box);
  }
}

function setValues(values) {
  for (const [name, v] of Object.entries(values)) {
    const f = fields[name];
    if (!f) continue;
    if (f.select) { f.select.value = v; continue; }
    if (v === null) {
      f.unset = true;
      if (f.auto) f.auto.checked = true;
      continue;
    }
    f.unset = false;
    if (f.auto) f.auto.checked = false;
    f.range.value = v;
    f.number.value = fmt(v, f.step / 100);
    f.exact = v;  // sent as it came (an optimum's digits), until the user edits the field
  }
}

function values() {
  const out = {};
  for (const [name, f] of Object.entries(fields)) {
    if (f.select) out[name] = f.select.value;
    else if (f.unset) out[name] = null;
    else if (f.exact !== null && f.exact !== undefined) out[name] = f.exact;
    else {
      const v = f.number.value.trim() === "" ? NaN : Number(f.number.value);
      out[name] = Number.isFinite(v) ? v : f.number.value;
    }
  }
  return out;
}

function markBad(message) {
  for (const [name, f] of Object.entries(fields)) {
    f.box.classList.toggle("bad", !!message && message.includes(`parameter ${name} `));
  }
}

// --- planning: one request in flight, the latest values next --------------------------------

let seq = 0, inFlight = false, again = false;

function changed() {
  tune.inputAt = performance.now();
  if (inFlight) { again = true; return; }
  plan();
}

async function plan() {
  inFlight = true;
  again = false;
  const mySeq = ++seq;
  const started = tune.inputAt;
  const { ok, data } = await api("/api/plan", { values: values(), seq: mySeq });
  inFlight = false;
  if (again) { plan(); }
  if (ok) {
    if (data.revision !== tune.revision) setOutcome(null);  // a new walk: the last action's outcome was the old one's
    show(data);
    markBad("");
    setMessage(data.ok ? "" : "this walk fails a check (red)", false);
  } else {
    tune.errors += 1;
    tune.lastError = data.error || "error";
    markBad(tune.lastError);
    setMessage("error: " + tune.lastError + " (the last good walk is shown)", true);
  }
  if (started !== null) tune.lastLatencyMs = performance.now() - started;
  if (ok) { tune.lastServerMs = data.server_ms; tune.lastServerCpuMs = data.server_cpu_ms; }
  tune.planned += 1;
}

function show(state) {
  tune.revision = state.revision;
  const box = $("readouts");
  box.innerHTML = "";
  for (const r of state.readouts) {
    const d = document.createElement("div");
    d.className = "readout" + (r.fail ? " fail" : "");
    d.id = "readout-" + r.key;
    d.innerHTML = `<div class="label">${r.label}</div><div class="value">${r.value.toFixed(r.digits)} ` +
      `<small>${r.unit}</small></div><div class="detail">${r.detail}</div>`;
    box.appendChild(d);
    tune.readouts[r.key] = { value: r.value, fail: r.fail };
  }
  const ul = $("failures");
  ul.innerHTML = "";
  for (const f of state.failures) {
    const li = document.createElement("li");
    li.textContent = f;
    ul.appendChild(li);
  }
  walkLine = `walk ${state.revision}: ${state.samples} samples, ${state.duration.toFixed(2)} s` +
    (state.ok ? ", passes check" : ", FAILS check");
  setStatus();
  showVerdict();
  loadWalk();
}

// --- the scene ----------------------------------------------------------------------------

const viewer = new MeshCat.Viewer($("scene"));
// meshcat makes its canvas as tall as the window (window.innerHeight), and resizes it with the
// window only: here it is as large as its box, which also changes with what is below it
const paneSize = viewer.set_3d_pane_size.bind(viewer);
viewer.set_3d_pane_size = (w, h) => paneSize(w === undefined ? $("scene").clientWidth : w,
  h === undefined ? $("scene").clientHeight : h);
new ResizeObserver(() => viewer.set_3d_pane_size()).observe($("scene-box"));
const splitPath = (p) => p.split("/").filter((x) => x.length > 0);
let walk = null, walkLoading = false, t0 = performance.now(), lastFrame = -1;

function b64bytes(s) {
  const bin = atob(s);
  const out = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
  return out;
}

function digest(parts) {  // FNV-1a over the walk's commands and placements: "did the scene change"
  let h = 0x811c9dc5;
  for (const s of parts) for (let i = 0; i < s.length; i += 7) { h ^= s.charCodeAt(i); h = Math.imul(h, 0x01000193) >>> 0; }
  return h.toString(16);
}

// the camera follows the walk's ground only when it outgrows the view framed last (or shrinks to
// less than half of it): a slider's small change leaves the camera, and the user's orbit, alone
let framed = null;

function outgrown(frame) {
  if (!framed) return true;
  const size = (f) => Math.max(f[1][0] - f[0][0], f[1][1] - f[0][1]);
  const inside = frame[0][0] >= framed[0][0] - 0.01 && frame[0][1] >= framed[0][1] - 0.01 &&
    frame[1][0] <= framed[1][0] + 0.01 && frame[1][1] <= framed[1][1] + 0.01;
  return !inside || size(frame) < 0.5 * size(framed);
}

async function loadWalk() {
  if (walkLoading || tune.sceneRevision === tune.revision) return;
  walkLoading = true;
  const { ok, data } = await api("/api/walk");
  walkLoading = false;
  if (!ok) return;
  for (const c of data.overlays) viewer.handle_command_bytearray(b64bytes(c));
  if (outgrown(data.frame)) {
    for (const c of data.view) viewer.handle_command_bytearray(b64bytes(c));
    framed = data.frame;
    tune.framed = framed;
  }
  const bytes = b64bytes(data.placements);
  walk = {
    ...data,
    paths: data.paths.map(splitPath),
    m: new Float32Array(bytes.buffer, bytes.byteOffset, bytes.byteLength / 4),
  };
  t0 = performance.now();
  lastFrame = -1;
  tune.sceneRevision = data.revision;
  tune.sceneDigest = digest([data.placements, ...data.overlays]);
  if (tune.sceneRevision !== tune.revision) loadWalk();
}

const translation = (x, y, z) => [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, x, y, z, 1];

function frame(now) {
  requestAnimationFrame(frame);
  // no new frame while a walk is being planned: a software renderer's frame (100 ms and more
  // in headless Chromium) would hold the answer's readouts back
  if (!walk || inFlight || walkLoading) return;
  const n = walk.samples;
  // (requestAnimationFrame's time is the frame's start: it may precede t0, set since)
  const i = Math.floor(Math.max(0, now - t0) / 1000 / walk.sample_period) % n;
  if (i === lastFrame) return;
  const G = walk.paths.length;
  for (let g = 0; g < G; g++) viewer.set_transform(walk.paths[g], walk.m.subarray((i * G + g) * 16, (i * G + g + 1) * 16));
  if (walk.com) {
    const c = walk.com[i];
    viewer.set_transform(["overlays", "com", "point"], translation(c[0], c[1], c[2]));
    viewer.set_transform(["overlays", "com", "ground"], translation(c[0], c[1], 0.001));
  }
  if (walk.zmp) {
    const z = walk.zmp[i];
    viewer.set_transform(["overlays", "zmp", "point"], translation(z[0], z[1], 0.001));
  }
  if (walk.support && (lastFrame < 0 || walk.support[i] !== walk.support[lastFrame])) {
    for (let k = 0; k < walk.polygons; k++) {
      viewer.set_property(["overlays", "support", "polygon_" + k], "visible", k === walk.support[i]);
    }
  }
  lastFrame = i;
  tune.frame = i;
  tune.frameRevision = tune.sceneRevision;  // the new walk is on screen
  viewer.set_dirty();
}

// --- the buttons --------------------------------------------------------------------------

let running = false;

function busy(on, what) {
  running = on;
  for (const id of ["opt-margin", "opt-speed", "simulate", "save"]) $(id).disabled = on;
  if (on) setOutcome(what + "…", "busy");
}

// Simulate's verdict: its own box, kept until the next Simulate (marked when the walk changed since)
function showVerdict() {
  const d = tune.simulated, box = $("verdict");
  if (!d) { box.hidden = true; return; }
  const stale = d.revision !== tune.revision;
  const head = d.walked ? "WALKED" : "DID NOT WALK";
  box.hidden = false;
  box.className = "verdict " + (stale ? "stale" : d.walked ? "walked" : "fell");
  box.innerHTML = "";
  box.append(`Simulated walk ${d.revision}: ${head}` + (stale ? ` (walk ${tune.revision} is on screen: Simulate again)` : ""));
  const detail = document.createElement("span");
  detail.className = "detail";
  detail.textContent = `as robonova send streams it: feet ${d.feet_flat ? "flat" : "NOT flat"}; ` +
    `${(d.distance * 100).toFixed(1)} of ${(d.planned_distance * 100).toFixed(1)} cm, peak tilt ${d.peak_tilt_deg.toFixed(1)}°` +
    (d.fell ? `; fell at t = ${d.fall_time.toFixed(2)} s: ${d.fall_cause}` : "") +
    (d.reasons.length ? " — " + d.reasons.join("; ") : "");
  box.appendChild(detail);
}

async function optimise(objective) {
  busy(true, "optimising (" + objective + ")");
  setMessage("optimising: " + objective, false);
  let r;
  try { r = await api("/api/optimize", { objective }); } finally { busy(false); }
  const { ok, data } = r;
  if (!ok) {
    setOutcome(`optimise (${objective}) failed: ${data.error}`, "bad");
    setMessage("optimise failed: " + data.error + " (the sliders are as they were)", true);
    return;
  }
  setValues(data.values);
  show(data);
  const o = data.optimizer;
  $("result").textContent = `optimised (${o.objective}): ${o.status} in ${o.iterations} iterations, ` +
    `${o.solve_time.toFixed(2)} s; verified ZMP margin ${(o.verified_zmp_margin * 1000).toFixed(1)} mm\n` +
    `active: ${o.active.join(", ") || "none"}`;
  setOutcome(`optimised (${o.objective}): ZMP margin ${(o.verified_zmp_margin * 1000).toFixed(1)} mm`, "good");
  setMessage("the sliders moved to the optimum", false);
}

async function simulate() {
  busy(true, "simulating");
  setMessage("simulating (MuJoCo)…", false);
  let r;
  try { r = await api("/api/simulate", {}); } finally { busy(false); }
  const { ok, data } = r;
  if (!ok) {
    setOutcome("simulate failed: " + data.error, "bad");
    setMessage("simulate failed: " + data.error, true);
    return;
  }
  tune.simulated = data;
  showVerdict();
  setOutcome(`simulated: ${data.walked ? "WALKED" : "DID NOT WALK"}`, data.walked ? "good" : "bad");
  setMessage("", false);
}

async function save() {
  busy(true, "saving");
  let r;
  try { r = await api("/api/save", { name: $("save-name").value }); } finally { busy(false); }
  const { ok, data } = r;
  if (!ok) {
    setOutcome("save failed: " + data.error, "bad");
    setMessage("save failed: " + data.error, true);
    return;
  }
  $("result").textContent = "wrote " + data.wrote.join(", ");
  setOutcome("saved " + data.wrote.map((w) => w.split("/").pop()).join(", "), "good");
  setMessage("", false);
  tune.saved = data;
}

async function send() {
  const { ok, data } = await api("/api/send", {});
  if (!ok) {
    setOutcome("send refused: " + data.error, "bad");
    setMessage("send refused: " + data.error, true);
    return;
  }
  $("result").textContent = "sending: " + data.message;
  setOutcome("sending…", "busy");
  pollSend();
}

async function stop() {
  const { data } = await api("/api/stop", {});
  $("result").textContent = data.error || ("send " + data.state + ": " + data.message);
  setOutcome(data.error ? "stop: " + data.error : "send " + data.state, data.error ? "bad" : "");
}

async function pollSend() {
  const { data } = await api("/api/send");
  $("result").textContent = "send " + data.state + ": " + data.message;
  if (data.state === "sending") { setTimeout(pollSend, 250); return; }
  setOutcome("send " + data.state, data.state === "done" ? "good" : data.state === "failed" ? "bad" : "");
}

// --- start --------------------------------------------------------------------------------

async function start() {
  const [c, scene, state] = await Promise.all([api("/api/config"), api("/api/scene"), api("/api/state")]);
  config = c.data;
  $("preset").textContent = "preset " + config.preset;
  buildSliders();
  for (const cmd of scene.data.commands) viewer.handle_command_bytearray(b64bytes(cmd));
  setValues(state.data.values);
  show(state.data);
  if (!config.serial) {
    $("send").disabled = true; $("stop").disabled = true;
    $("send-group").title = "Send needs robonova tune --serial PORT";
    $("send-hint").hidden = false;
  }
  $("opt-margin").onclick = () => optimise("margin");
  $("opt-speed").onclick = () => optimise("speed");
  $("simulate").onclick = simulate;
  $("save").onclick = save;
  $("send").onclick = send;
  $("stop").onclick = stop;
  $("reset").onclick = () => { setValues(config.base); changed(); };
  requestAnimationFrame(frame);
  tune.ready = true;
}

start().catch((e) => { setMessage("error: " + e, true); });
