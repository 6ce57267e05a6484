// radhar drive: the page. Talks to the server over one WebSocket (see radhar/web/protocol.py),
// draws what the server sends, sends the joystick deflection from the keyboard or a gamepad.
// Units: m, s, rad; world frame x right, y up on screen; robot frame x forward, y left.
"use strict";

(function () {
  // Exposed for tests and for curious people: the latest messages and drawing counters.
  const R = (window.radhar = {
    connected: false, hello: null, map: null, state: null, frames: 0, drawnPaths: 0,
    joystick: [0, 0], statesReceived: 0, notices: [], drawnChair: null,
  });
  const $ = (id) => document.getElementById(id);
  const world = $("world"), wctx = world.getContext("2d");
  const polar = $("polar"), pctx = polar.getContext("2d");
  const stick = $("stick"), sctx = stick.getContext("2d");

  // The chair that drives: the map message's (the episode's own footprints), none before it.
  let ws = null, paths = null, chair = null, maxForce = 2.5;
  let mapImage = null, scans = {}, trail = [], events = [], lastMetrics = {};
  let viewWidth = 10, fitMap = false, dirty = true;

  // ------------------------------------------------------------------ decoding
  function bytes(b64) {
    const s = atob(b64), out = new Uint8Array(s.length);
    for (let i = 0; i < s.length; i++) out[i] = s.charCodeAt(i);
    return out;
  }
  function uint16le(b64) {
    const b = bytes(b64), v = new DataView(b.buffer), out = new Uint16Array(b.length >> 1);
    for (let i = 0; i < out.length; i++) out[i] = v.getUint16(2 * i, true);
    return out;
  }

  // --------------------------------------------------------------- connection
  function send(msg) {
    if (ws && ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify(msg));
  }
  R.send = send;
  R.sendRaw = (text) => { if (ws && ws.readyState === WebSocket.OPEN) ws.send(text); };

  function connect() {
    const proto = location.protocol === "https:" ? "wss://" : "ws://";
    ws = new WebSocket(proto + location.host + "/ws");
    ws.onopen = () => { R.connected = true; document.body.dataset.connected = "1"; setStatus("connected"); };
    ws.onclose = () => {
      R.connected = false; document.body.dataset.connected = "0";
      setStatus("disconnected: reload the page to reconnect", true);
    };
    ws.onmessage = (ev) => {
      let msg;
      try { msg = JSON.parse(ev.data); } catch (e) { return; }
      const h = handlers[msg.type];
      if (h) h(msg);
    };
  }

  const handlers = {
    hello(m) {
      R.hello = m;
      paths = m.paths; maxForce = m.max_force || 2.5;
      fillSelect($("scenario"), m.scenarios, m.scenario);
      fillLogs(m.logs, m.logs_refused, null);
      policyBoxes(m.policy_components || []);
      setPolicyBoxes(m.policy);
      $("record").disabled = !m.can_record;
    },
    logs(m) { fillLogs(m.logs, m.logs_refused, $("logs").value); },
    map(m) {
      R.map = m; trail = []; scans = {}; events = []; lastMetrics = {}; renderEvents();
      chair = m.chair || null;
      document.body.dataset.chair = chair ? String(chair.preset) : "";
      mapImage = m.occupancy ? mapCanvas(m) : null;
      if (m.mode === "drive") { $("scenario").value = m.scenario; setPolicyBoxes(m.policy); }
      dirty = true;
    },
    state(m) {
      R.state = m; R.statesReceived++;
      const p = m.pose, last = trail[trail.length - 1];
      if (!last || Math.hypot(p[0] - last[0], p[1] - last[1]) > 0.02) {
        trail.push([p[0], p[1]]);
        if (trail.length > 20000) trail.splice(0, trail.length - 20000);
      }
      if (m.mode === "replay" && last && Math.hypot(p[0] - last[0], p[1] - last[1]) > 2) trail = [[p[0], p[1]]];
      for (const s of m.scans || []) scans[s.name] = { ...s, ranges: uint16le(s.ranges) };
      m.freeBytes = m.free ? bytes(m.free) : null;
      m.postBytes = m.posterior ? bytes(m.posterior) : null;
      if (m.events && m.events.length) { events.push(...m.events); renderEvents(); }
      if (m.metrics) lastMetrics = m.metrics;
      if (m.metrics || R.statesReceived % 5 === 0) renderMetrics(m);
      document.body.dataset.pose = p.map((x) => x.toFixed(3)).join(",");
      const rec = $("record");
      rec.classList.toggle("on", !!m.recording); rec.textContent = m.recording ? "stop recording" : "record";
      const what = m.mode === "replay"
        ? `replay ${m.log}: ${(100 * m.progress).toFixed(0)} %${m.playing ? "" : " (paused)"}`
        : `${m.scenario} under ${m.policy}`;
      setStatus(`${what} · t ${m.t.toFixed(1)} s · ${m.status}`, m.status === "collided");
      rumble(m.force);
      dirty = true;
    },
    recording(m) {
      if (m.on || !m.file) return;
      const text = `recorded ${m.ticks} ticks to ${m.file}`;
      if (m.reason) showNotice({ level: "warning", text: `recording ended: ${m.reason}; ${text}` });
      else showNotice({ level: "info", text });
    },
    notice(m) { showNotice(m); },
    pong() {},
  };

  // Notices stay until the next one or a click on them (the status line changes 25 times a second).
  function showNotice(m) {
    R.notices.push(m);
    const n = $("notice");
    n.textContent = m.text; n.dataset.level = m.level || "info"; n.hidden = false;
  }
  $("notice").addEventListener("click", (e) => { e.currentTarget.hidden = true; });
  // Offered logs, then the folder's logs that are not, disabled, with the reason.
  function fillLogs(names, refused, value) {
    fillSelect($("logs"), names, value);
    for (const r of refused || []) {
      const o = document.createElement("option");
      o.disabled = true; o.value = ""; o.className = "refused";
      o.textContent = `${r.name}: not offered, ${r.reason}`;
      $("logs").append(o);
    }
  }
  function setStatus(text, bad) { const s = $("status"); s.textContent = text; s.classList.toggle("bad", !!bad); }
  function fillSelect(sel, names, value) {
    sel.replaceChildren(...names.map((n) => { const o = document.createElement("option"); o.value = o.textContent = n; return o; }));
    if (value !== null && names.includes(value)) sel.value = value;
  }
  // The policy's checkboxes: one per component the server names (the core's grammar).
  function policyBoxes(components) {
    const group = $("policy");
    group.replaceChildren(...components.map((name) => {
      const label = document.createElement("label"), box = document.createElement("input");
      box.type = "checkbox"; box.value = name;
      box.addEventListener("change", () => send({ type: "policy", policy: policyFromBoxes() }));
      box.addEventListener("keydown", (e) => { if (e.code === "Space") e.preventDefault(); });
      label.append(box, " " + name.replace(/_/g, " "));
      return label;
    }));
  }
  function setPolicyBoxes(policy) {
    const parts = (policy || "none").split("+");
    for (const box of document.querySelectorAll("#policy input")) box.checked = parts.includes(box.value);
  }
  function policyFromBoxes() {
    const on = [...document.querySelectorAll("#policy input")].filter((b) => b.checked).map((b) => b.value);
    return on.length ? on.join("+") : "none";
  }

  function mapCanvas(m) {
    const [ny, nx] = m.shape, bits = bytes(m.occupancy);
    const c = document.createElement("canvas"); c.width = nx; c.height = ny;
    const ctx = c.getContext("2d"), img = ctx.createImageData(nx, ny), d = img.data;
    for (let k = 0; k < nx * ny; k++) {
      const occ = (bits[k >> 3] >> (7 - (k & 7))) & 1, o = 4 * k;
      const g = occ ? 40 : 255;
      d[o] = d[o + 1] = d[o + 2] = g; d[o + 3] = 255;
    }
    ctx.putImageData(img, 0, 0); // image row 0 = lowest y: drawn under the y-up transform
    return c;
  }

  // ------------------------------------------------------------------ drawing
  function arcPoint(v, w, s) {
    if (Math.abs(w) < 1e-6) return [v * s, 0];
    return [(v / w) * Math.sin(w * s), (v / w) * (1 - Math.cos(w * s))];
  }
  function toWorld(pose, lx, ly) {
    const c = Math.cos(pose[2]), s = Math.sin(pose[2]);
    return [pose[0] + c * lx - s * ly, pose[1] + s * lx + c * ly];
  }
  function arc(ctx, pose, k, T) {
    const [v, w] = paths[k], n = 8;
    let [x, y] = toWorld(pose, 0, 0);
    ctx.moveTo(x, y);
    for (let i = 1; i <= n; i++) {
      const [lx, ly] = arcPoint(v, w, (T * i) / n);
      [x, y] = toWorld(pose, lx, ly);
      ctx.lineTo(x, y);
    }
  }

  function drawWorld() {
    const W = world.width, H = world.height, st = R.state, m = R.map;
    wctx.setTransform(1, 0, 0, 1, 0, 0);
    wctx.fillStyle = "#eef0ec"; wctx.fillRect(0, 0, W, H);
    let cx = 0, cy = 0, scale = W / viewWidth;
    if (fitMap && m && m.extent) {
      const [x0, y0, x1, y1] = m.extent;
      cx = (x0 + x1) / 2; cy = (y0 + y1) / 2; scale = Math.min(W / (x1 - x0), H / (y1 - y0)) * 0.96;
    } else if (st) { cx = st.pose[0]; cy = st.pose[1]; }
    wctx.setTransform(scale, 0, 0, -scale, W / 2 - cx * scale, H / 2 + cy * scale);
    const px = 1 / scale;
    if (mapImage && m.extent) {
      const [x0, y0, x1, y1] = m.extent;
      wctx.imageSmoothingEnabled = false;
      wctx.drawImage(mapImage, x0, y0, x1 - x0, y1 - y0);
    }
    if (m && m.goals) {
      for (const g of m.goals) {
        wctx.beginPath(); wctx.arc(g.pose[0], g.pose[1], Math.max(g.tolerance, 0.1), 0, 2 * Math.PI);
        wctx.fillStyle = "rgba(39,174,96,0.25)"; wctx.fill();
        wctx.strokeStyle = "#27ae60"; wctx.lineWidth = 2 * px; wctx.stroke();
      }
    }
    if (trail.length > 1) {
      wctx.beginPath(); wctx.moveTo(trail[0][0], trail[0][1]);
      for (const p of trail) wctx.lineTo(p[0], p[1]);
      wctx.strokeStyle = "rgba(33,102,172,0.6)"; wctx.lineWidth = 2 * px; wctx.stroke();
    }
    R.drawnPaths = 0;
    if (st) {
      drawPaths(st, px);
      drawScans(st, px);
      drawPeople(st, px);
      drawChair(st, px);
    }
    R.frames++;
    document.body.dataset.frames = String(R.frames);
    document.body.dataset.drawnPaths = String(R.drawnPaths);
  }

  function drawPaths(st, px) {
    const shade = $("shade").value;
    if (!paths || !st.freeBytes || shade === "off") return;
    const free = st.freeBytes, post = st.postBytes, n = Math.min(paths.length, free.length);
    const buckets = 8, groups = Array.from({ length: buckets }, () => []);
    for (let k = 0; k < n; k++) {
      if (Math.abs(paths[k][0]) < 1e-6) continue; // turning on the spot: no arc to draw
      let level;
      if (shade === "posterior") {
        if (!post || post[k] < 4) continue;
        level = Math.min(buckets - 1, Math.floor((post[k] / 256) * buckets));
      } else {
        level = Math.min(buckets - 1, Math.floor((free[k] / 256) * buckets));
      }
      groups[level].push(k);
    }
    wctx.lineWidth = (shade === "posterior" ? 2 : 1.2) * px;
    for (let b = 0; b < buckets; b++) {
      if (!groups[b].length) continue;
      const f = (b + 0.5) / buckets;
      wctx.strokeStyle = shade === "posterior"
        ? `rgba(142,68,173,${(0.2 + 0.8 * f).toFixed(3)})`
        : `hsla(${(120 * f).toFixed(0)},75%,42%,0.35)`;
      wctx.beginPath();
      for (const k of groups[b]) { arc(wctx, st.pose, k, (free[k] / 255) * paths[k][2]); R.drawnPaths++; }
      wctx.stroke();
    }
    const k = st.recognised;
    if (k !== undefined && k >= 0 && k < n) {
      wctx.beginPath(); arc(wctx, st.pose, k, paths[k][2]);
      wctx.setLineDash([6 * px, 4 * px]); wctx.strokeStyle = "rgba(33,102,172,0.7)"; wctx.lineWidth = 2 * px; wctx.stroke();
      wctx.setLineDash([]);
      wctx.beginPath(); arc(wctx, st.pose, k, (free[k] / 255) * paths[k][2]);
      wctx.strokeStyle = "#2166ac"; wctx.lineWidth = 4 * px; wctx.stroke();
    }
  }

  function drawScans(st, px) {
    wctx.fillStyle = "rgba(214,39,40,0.85)";
    const d = 3 * px;
    for (const s of Object.values(scans)) {
      const o = toWorld(st.pose, s.mount[0], s.mount[1]), th = st.pose[2] + s.mount[2];
      for (let i = 0; i < s.ranges.length; i++) {
        const r = s.ranges[i];
        if (!r) continue;
        const a = th + s.angle_min + i * s.angle_increment, rm = r / 1000;
        wctx.fillRect(o[0] + rm * Math.cos(a) - d / 2, o[1] + rm * Math.sin(a) - d / 2, d, d);
      }
    }
  }

  function drawPeople(st, px) {
    for (const [x, y, vx, vy] of st.people || []) {
      wctx.beginPath(); wctx.arc(x, y, 0.25, 0, 2 * Math.PI);
      wctx.fillStyle = "rgba(230,126,34,0.7)"; wctx.fill();
      wctx.beginPath(); wctx.moveTo(x, y); wctx.lineTo(x + vx, y + vy);
      wctx.strokeStyle = "#d35400"; wctx.lineWidth = 2 * px; wctx.stroke();
    }
  }

  // The chair as the episode checks it: its footprint for the posture (robot frame, origin
  // at the drive axle, the point the pose follows), the axle, and the heading past its front.
  function drawChair(st, px) {
    if (!chair) return;
    const fps = chair.footprints, polys = fps[st.posture] || fps.upright || [];
    wctx.fillStyle = st.status === "collided" ? "rgba(192,57,43,0.6)" : "rgba(44,62,80,0.35)";
    wctx.strokeStyle = "#2c3e50"; wctx.lineWidth = 1.5 * px;
    let front = 0;
    for (const poly of polys) {
      wctx.beginPath();
      poly.forEach(([lx, ly], i) => {
        front = Math.max(front, lx);
        const [x, y] = toWorld(st.pose, lx, ly); i ? wctx.lineTo(x, y) : wctx.moveTo(x, y);
      });
      wctx.closePath(); wctx.fill(); wctx.stroke();
    }
    const [ax, ay] = chair.axle || [0, 0], [wx, wy] = toWorld(st.pose, ax, ay);
    wctx.beginPath(); wctx.arc(wx, wy, 4 * px, 0, 2 * Math.PI); wctx.fillStyle = "#2c3e50"; wctx.fill();
    const [hx, hy] = toWorld(st.pose, front + 0.15, ay);
    wctx.beginPath(); wctx.moveTo(wx, wy); wctx.lineTo(hx, hy); wctx.lineWidth = 3 * px; wctx.stroke();
    R.drawnChair = { preset: chair.preset, posture: st.posture, polygons: polys, axle: [ax, ay] };
  }

  function drawPolar() {
    const W = polar.width, H = polar.height, c = pctx, st = R.state;
    c.setTransform(1, 0, 0, 1, 0, 0); c.clearRect(0, 0, W, H);
    const cx = W / 2, cy = H / 2, rmax = W / 2 - 8, full = 4.0; // 4 m at the rim
    c.strokeStyle = "#ddd";
    for (let r = 1; r <= 4; r++) { c.beginPath(); c.arc(cx, cy, (rmax * r) / full, 0, 2 * Math.PI); c.stroke(); }
    if (st && st.reach && st.reach.length) {
      const n = st.reach.length;
      c.beginPath();
      for (let k = 0; k <= n; k++) {
        // Sector s covers the bearings [-pi + s 2pi/n, -pi + (s+1) 2pi/n) (0 ahead, left positive).
        const phi = -Math.PI + (((k % n) + 0.5) * 2 * Math.PI) / n, r = (Math.min(st.reach[k % n], full) / full) * rmax;
        const x = cx - r * Math.sin(phi), y = cy - r * Math.cos(phi); // ahead = up, left = left
        k ? c.lineTo(x, y) : c.moveTo(x, y);
      }
      c.closePath(); c.fillStyle = "rgba(39,174,96,0.35)"; c.fill(); c.strokeStyle = "#27ae60"; c.stroke();
    }
    c.fillStyle = "#2c3e50"; c.fillRect(cx - 4, cy - 6, 8, 12);
    c.fillStyle = "#69727a"; c.font = "11px sans-serif"; c.fillText("1 m rings", 4, H - 4);
  }

  function drawStick() {
    const W = stick.width, H = stick.height, c = sctx, st = R.state;
    c.setTransform(1, 0, 0, 1, 0, 0); c.clearRect(0, 0, W, H);
    const cx = W / 2, cy = H / 2, rad = H / 2 - 10;
    c.beginPath(); c.arc(cx, cy, rad, 0, 2 * Math.PI); c.strokeStyle = "#bbb"; c.stroke();
    c.beginPath(); c.moveTo(cx - rad, cy); c.lineTo(cx + rad, cy); c.moveTo(cx, cy - rad); c.lineTo(cx, cy + rad); c.strokeStyle = "#eee"; c.stroke();
    const j = st ? st.joystick : R.joystick, x = cx - j[1] * rad, y = cy - j[0] * rad;
    c.beginPath(); c.arc(x, y, 7, 0, 2 * Math.PI); c.fillStyle = "#2166ac"; c.fill();
    if (st && st.force) {
      const f = st.force, k = (rad * 0.9) / maxForce, fx = x - f[1] * k, fy = y - f[0] * k;
      c.beginPath(); c.moveTo(x, y); c.lineTo(fx, fy); c.strokeStyle = "#c0392b"; c.lineWidth = 3; c.stroke(); c.lineWidth = 1;
      c.fillStyle = "#69727a"; c.font = "11px sans-serif";
      c.fillText(`force ${Math.hypot(f[0], f[1]).toFixed(2)} N`, 4, H - 4);
    }
    c.fillStyle = "#69727a"; c.font = "11px sans-serif";
    c.fillText(`fwd ${j[0].toFixed(2)} turn ${j[1].toFixed(2)}`, 4, 12);
  }

  function renderMetrics(st) {
    const m = lastMetrics, rows = [
      ["t [s]", st.t.toFixed(2)], ["speed [m/s]", st.velocity[0].toFixed(2)],
      ["clearance [m]", st.clearance.toFixed(2)], ["recognised p", st.recognised_p !== undefined ? st.recognised_p.toFixed(2) : "–"],
      ["guidance force [N]", Math.hypot(st.force[0], st.force[1]).toFixed(2)],
    ];
    for (const [k, v] of Object.entries(m)) rows.push([k, v === null ? "–" : typeof v === "number" ? (+v.toFixed(3)).toString() : String(v)]);
    $("metrics").replaceChildren(...rows.map(([k, v]) => {
      const tr = document.createElement("tr"), a = document.createElement("td"), b = document.createElement("td");
      a.textContent = k; b.textContent = v; tr.append(a, b); return tr;
    }));
  }
  function renderEvents() {
    const items = events.slice(-30).map((e) => { const li = document.createElement("li"); li.textContent = `${e.t.toFixed(2)} s ${e.kind} ${e.detail}`; return li; });
    $("events").replaceChildren(...items);
  }

  function frame() {
    if (dirty) { dirty = false; drawWorld(); drawPolar(); drawStick(); }
    requestAnimationFrame(frame);
  }

  // -------------------------------------------------------------------- input
  const keys = new Set();
  const KEYMAP = { ArrowUp: "up", KeyW: "up", ArrowDown: "down", KeyS: "down", ArrowLeft: "left", KeyA: "left", ArrowRight: "right", KeyD: "right", Space: "stop" };
  addEventListener("keydown", (e) => {
    if (e.target && (e.target.tagName === "SELECT" || e.target.tagName === "INPUT") && !KEYMAP[e.code]) return;
    if (KEYMAP[e.code]) { keys.add(KEYMAP[e.code]); e.preventDefault(); if (e.code === "Space") R.joystick = [0, 0]; return; }
    if (e.code === "KeyR") send({ type: "reset" });
    else if (e.code === "KeyM") { fitMap = !fitMap; dirty = true; }
    else if (e.key === "+" || e.key === "=") { viewWidth = Math.max(2, viewWidth / 1.25); dirty = true; }
    else if (e.key === "-") { viewWidth = Math.min(200, viewWidth * 1.25); dirty = true; }
  });
  addEventListener("keyup", (e) => { if (KEYMAP[e.code]) { keys.delete(KEYMAP[e.code]); e.preventDefault(); } });
  addEventListener("blur", () => keys.clear());
  world.addEventListener("wheel", (e) => { e.preventDefault(); viewWidth = Math.min(200, Math.max(2, viewWidth * (e.deltaY > 0 ? 1.15 : 1 / 1.15))); dirty = true; }, { passive: false });

  let gamepadIndex = null, lastRumble = 0;
  addEventListener("gamepadconnected", (e) => { gamepadIndex = e.gamepad.index; $("gamepad").textContent = `gamepad: ${e.gamepad.id.slice(0, 60)}`; });
  addEventListener("gamepaddisconnected", (e) => { if (e.gamepad.index === gamepadIndex) { gamepadIndex = null; $("gamepad").textContent = "gamepad disconnected"; } });
  function gamepad() {
    if (gamepadIndex === null || !navigator.getGamepads) return null;
    const g = navigator.getGamepads()[gamepadIndex];
    return g && g.connected && g.axes.length >= 2 ? g : null;
  }
  function rumble(force) {
    const g = gamepad(), now = performance.now();
    if (!g || !force || !g.vibrationActuator || now - lastRumble < 100) return;
    const s = Math.min(1, Math.abs(force[0]) / maxForce), w = Math.min(1, Math.abs(force[1]) / maxForce);
    if (s < 0.02 && w < 0.02) return;
    lastRumble = now;
    g.vibrationActuator.playEffect("dual-rumble", { duration: 120, strongMagnitude: s, weakMagnitude: w }).catch(() => {});
  }

  // Touch screen (or mouse): drag on the joystick display; let go and it springs back to the centre.
  let touch = null;
  function fromPointer(e) {
    const r = stick.getBoundingClientRect(), rad = (r.height / 2) - 10 * (r.height / stick.height);
    let t = -(e.clientX - (r.left + r.width / 2)) / rad, f = -(e.clientY - (r.top + r.height / 2)) / rad;
    const n = Math.hypot(f, t);
    if (n > 1) { f /= n; t /= n; }
    return [f, t];
  }
  stick.addEventListener("pointerdown", (e) => { stick.setPointerCapture(e.pointerId); touch = fromPointer(e); e.preventDefault(); });
  stick.addEventListener("pointermove", (e) => { if (touch) touch = fromPointer(e); });
  for (const ev of ["pointerup", "pointercancel", "lostpointercapture"]) stick.addEventListener(ev, () => { touch = null; });

  const clamp = (x) => Math.max(-1, Math.min(1, x));
  function ramp(x, target, dt) {
    const rate = Math.abs(target) > Math.abs(x) && Math.sign(target) !== -Math.sign(x) ? 2.0 : 4.0; // [1/s]
    const step = rate * dt;
    return Math.abs(target - x) <= step ? target : x + Math.sign(target - x) * step;
  }
  let lastInput = performance.now();
  function input() {
    const now = performance.now(), dt = Math.min(0.1, (now - lastInput) / 1000);
    lastInput = now;
    const gain = parseFloat($("gain").value) || 0.7;
    let [f, t] = R.joystick;
    const g = gamepad();
    if (keys.has("stop") || (g && g.buttons[1] && g.buttons[1].pressed)) { f = 0; t = 0; }
    else if (touch) { [f, t] = touch; }
    else if (keys.size) {
      const tf = gain * ((keys.has("up") ? 1 : 0) - (keys.has("down") ? 1 : 0));
      const tt = gain * ((keys.has("left") ? 1 : 0) - (keys.has("right") ? 1 : 0));
      f = ramp(f, tf, dt); t = ramp(t, tt, dt);
    } else if (g) {
      const x = g.axes[0], y = g.axes[1], r = Math.hypot(x, y);
      if (r < 0.12) { f = 0; t = 0; } else { const k = (r - 0.12) / (0.88 * r); f = -y * k; t = -x * k; }
    } else { f = ramp(f, 0, dt); t = ramp(t, 0, dt); }
    R.joystick = [clamp(f), clamp(t)];
    if (!R.state || R.state.mode === "drive") send({ type: "joystick", forward: R.joystick[0], turn: R.joystick[1] });
  }

  // ------------------------------------------------------------------ controls
  $("scenario").addEventListener("change", (e) => { send({ type: "scenario", scenario: e.target.value }); e.target.blur(); });
  $("reset").addEventListener("click", () => send({ type: "reset" }));
  $("shade").addEventListener("change", (e) => { dirty = true; e.target.blur(); });
  $("record").addEventListener("click", () => send({ type: "record", on: !(R.state && R.state.recording) }));
  $("replay").addEventListener("click", () => { const v = $("logs").value; if (v) send({ type: "replay", log: v, speed: parseFloat($("speed").value) }); });
  $("pause").addEventListener("click", () => send({ type: "replay_control", action: R.state && R.state.playing ? "pause" : "play" }));
  $("speed").addEventListener("change", (e) => send({ type: "replay_control", action: "play", speed: parseFloat(e.target.value) }));
  $("drive").addEventListener("click", () => send({ type: "drive" }));
  // Controls give the keyboard back to driving once used (space must not press a button again).
  document.querySelector("header").addEventListener("click", (e) => {
    const el = e.target;
    if (el.tagName === "BUTTON" || (el.tagName === "INPUT" && el.type === "checkbox")) el.blur();
  });
  for (const b of document.querySelectorAll("button, input[type=checkbox]")) b.addEventListener("keydown", (e) => { if (e.code === "Space") e.preventDefault(); });

  connect();
  setInterval(input, 33);
  requestAnimationFrame(frame);
})();
