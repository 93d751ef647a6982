(function () {
  const C = JSON.parse(document.getElementById("CONFIG_ID").textContent);
  const gd = document.getElementById("SCENE_ID"), map = document.getElementById("MAP_ID");
  const el = (id) => document.getElementById(id);
  const J = C.joints.length, S = C.scale, RANGE = 30;  // the scene box: ±RANGE m around mid
  const P = [];  // streamed view frames: flat world positions (m), J × 3 each
  const live = {
    have: 0, frame: 0, stalls: 0, stalled: false, started: false, errors: 0, drawn: 0,
    sent: 0, command: { heading: 0, speed: C.speed, target: null }, saved: null, lastError: "",
  };
  window.mgLive = live;
  const headParent = C.head >= 0 ? C.bones.find((bn) => bn[1] === C.head)[0] : -1;
  // One pose as the figure trace's vertices, the layout of viewer/figures._figure_vertices, in
  // plotly's axes: (X, Y, Z up) = world (z, x, y) (as viewer/player.js).
  function pose(k) {
    const X = [], Y = [], Z = [], o = k * J * 3;
    const put = (j, ground) => {
      X.push(P[o + 3 * j + 2]); Y.push(P[o + 3 * j]); Z.push(ground ? 0 : P[o + 3 * j + 1]);
    };
    const gap = () => { X.push(null); Y.push(null); Z.push(null); };
    for (const [a, b] of C.bones) { put(a); put(b); gap(); }
    if (C.head >= 0) {
      const h = C.head, p = headParent, mx = (P[o + 3 * p + 2] + P[o + 3 * h + 2]) / 2;
      const my = (P[o + 3 * p] + P[o + 3 * h]) / 2, mz = (P[o + 3 * p + 1] + P[o + 3 * h + 1]) / 2;
      X.push(mx, mx, null); Y.push(my, my, null); Z.push(mz, mz, null);
    }
    for (const [a, b] of C.bones) { put(a, true); put(b, true); gap(); }
    return { X, Y, Z, rx: P[o], rz: P[o + 2] };
  }
  const nBones = C.bones.length;
  const colors = (() => {
    const out = new Array(6 * nBones + (C.head >= 0 ? 3 : 0)).fill(C.shadow_color);
    C.bone_sides.forEach((s, i) => out.fill(C.side_colors[s], 3 * i, 3 * i + 3));
    return out.fill(C.side_colors[0], 3 * nBones, 3 * nBones + (C.head >= 0 ? 3 : 0));
  })();
  const sizes = new Array(3 * nBones).fill(2.5).concat(C.head >= 0 ? [11, 0, 0] : [])
    .concat(new Array(3 * nBones).fill(0));
  let mid = [0, 0];  // world (x, z) at the scene box's centre
  const big = 2 * RANGE, unit = 1 / big, top = 2.4;
  function layout() {
    return {
      margin: { l: 0, r: 0, t: 0, b: 0 }, showlegend: false, uirevision: "live",
      scene: {
        xaxis: { range: [mid[1] - RANGE, mid[1] + RANGE], dtick: 1, title: { text: "z (m)" } },
        yaxis: { range: [mid[0] - RANGE, mid[0] + RANGE], dtick: 1, title: { text: "x (m)" } },
        zaxis: { range: [0, top], dtick: 1, title: { text: "y" } },
        aspectmode: "manual", aspectratio: { x: 1, y: 1, z: top / big },
      },
    };
  }
  // the follow camera: the box's normalised units are (v − mid) / big on every axis
  function camera(rx, rz) {
    const c = { x: (rz - mid[1]) * unit, y: (rx - mid[0]) * unit, z: (0.9 - top / 2) * unit };
    const e = C.follow_eye;
    return { center: c, eye: { x: c.x + e[0] * unit, y: c.y + e[1] * unit, z: c.z + e[2] * unit } };
  }
  const trail = [];  // root (x, z) every view frame shown
  let busy = false, shown = -1;
  // ?view=map: the map alone, no 3D scene (a slow machine, or a software-rendered browser)
  const only2d = new URLSearchParams(location.search).get("view") === "map";
  function drawn(k) {
    const p = pose(k);
    busy = false; shown = k; live.drawn++;
    drawMap(p.rx, p.rz);
    el("mg-time").textContent = ((k * C.step) / C.fps).toFixed(1) + " s";
  }
  function draw(k) {
    if (only2d) { drawn(k); return Promise.resolve(); }
    const p = pose(k);
    busy = true;
    const lay = {};
    if (Math.abs(p.rx - mid[0]) > RANGE / 2 || Math.abs(p.rz - mid[1]) > RANGE / 2) {
      mid = [Math.round(p.rx), Math.round(p.rz)];  // re-centre the box (rarely)
      Object.assign(lay, {
        "scene.xaxis.range": [mid[1] - RANGE, mid[1] + RANGE],
        "scene.yaxis.range": [mid[0] - RANGE, mid[0] + RANGE],
      });
    }
    const cam = camera(p.rx, p.rz);
    lay["scene.camera.center"] = cam.center;
    lay["scene.camera.eye"] = cam.eye;
    return Plotly.update(gd, { x: [p.X], y: [p.Y], z: [p.Z] }, lay, [0]).then(
      () => drawn(k), (err) => { busy = false; fail(String(err)); });
  }
  // The map: top-down, centred on the root, +z up and +x right; a click sets a target.
  const M = 20;  // pixels per metre
  function drawMap(rx, rz) {
    const g = map.getContext("2d"), w = map.width, h = map.height;
    g.clearRect(0, 0, w, h);
    const px = (x, z) => [w / 2 + (x - rx) * M, h / 2 - (z - rz) * M];
    g.strokeStyle = "#eee"; g.beginPath();
    for (let v = Math.ceil(rx - w / 2 / M); v <= rx + w / 2 / M; v++) {
      const [a] = px(v, 0); g.moveTo(a, 0); g.lineTo(a, h);
    }
    for (let v = Math.ceil(rz - h / 2 / M); v <= rz + h / 2 / M; v++) {
      const [, b] = px(0, v); g.moveTo(0, b); g.lineTo(w, b);
    }
    g.stroke();
    g.strokeStyle = "#888"; g.beginPath();
    trail.forEach(([x, z], i) => { const [a, b] = px(x, z); if (i) g.lineTo(a, b); else g.moveTo(a, b); });
    g.stroke();
    const cmd = live.command;
    g.strokeStyle = "#1c7ed6"; g.lineWidth = 2; g.beginPath();
    const [cx, cy] = px(rx, rz);
    g.moveTo(cx, cy);
    g.lineTo(cx + 30 * Math.sin(cmd.heading), cy - 30 * Math.cos(cmd.heading));
    g.stroke(); g.lineWidth = 1;
    if (cmd.target) {
      const [a, b] = px(cmd.target[0], cmd.target[1]);
      g.strokeStyle = "#e8590c"; g.beginPath(); g.arc(a, b, 6, 0, 2 * Math.PI); g.stroke();
    }
    g.fillStyle = "#222"; g.beginPath(); g.arc(cx, cy, 4, 0, 2 * Math.PI); g.fill();
  }
  function fail(msg) {
    live.errors++; live.lastError = msg;
    const s = el("mg-status"); s.textContent = msg; s.className = "error";
  }
  function post(url, body) {
    return fetch(url, { method: "POST", headers: { "Content-Type": "application/json" },
                        body: JSON.stringify(body) })
      .then((r) => r.json().then((d) => { if (!r.ok) throw new Error(d.error); return d; }));
  }
  // ---- steering: held keys give the direction (8 ways), Shift the faster pace ----
  const KEYS = {
    ArrowUp: [0, 1], KeyW: [0, 1], ArrowDown: [0, -1], KeyS: [0, -1],
    ArrowRight: [1, 0], KeyD: [1, 0], ArrowLeft: [-1, 0], KeyA: [-1, 0],
  };
  const held = new Set();
  let pace = C.speed, fast = false;
  function steer() {
    let dx = 0, dz = 0;
    for (const code of held) { dx += KEYS[code][0]; dz += KEYS[code][1]; }
    const cmd = Object.assign({}, live.command);
    if (dx !== 0 || dz !== 0) { cmd.heading = Math.atan2(dx, dz); cmd.target = null; }
    cmd.speed = Math.min(C.max_speed, Math.max(C.min_speed, pace * (fast ? 1.5 : 1)));
    send(cmd);
  }
  function send(cmd) {
    const same = JSON.stringify(cmd) === JSON.stringify(live.command);
    live.command = cmd;
    if (same) return;
    const body = cmd.target ? { target: cmd.target, speed: cmd.speed }
      : { heading: cmd.heading, speed: cmd.speed };
    post("/steer", body).then(() => { live.sent++; show(); }, (e) => fail(String(e.message)));
  }
  function show() {
    const c = live.command;
    el("mg-command").textContent = (c.target ? "to (" + c.target.map((v) => v.toFixed(1)).join(", ")
      + ")" : "heading " + Math.round((c.heading * 180) / Math.PI) + "°") + " at "
      + c.speed.toFixed(2) + " m/s";
  }
  document.addEventListener("keydown", (e) => {
    if (e.code in KEYS) { held.add(e.code); e.preventDefault(); }
    else if (e.key === "+" || e.key === "=") pace = Math.min(C.max_speed, pace + 0.1);
    else if (e.key === "-") pace = Math.max(C.min_speed, pace - 0.1);
    else if (e.key !== "Shift") return;
    fast = e.shiftKey;
    steer();
  });
  document.addEventListener("keyup", (e) => {
    if (e.code in KEYS) held.delete(e.code);
    else if (e.key !== "Shift") return;
    fast = e.shiftKey;
    steer();
  });
  map.addEventListener("click", (e) => {
    if (shown < 0) return;
    const r = map.getBoundingClientRect(), o = shown * J * 3;
    const x = P[o] + (e.clientX - r.left - map.width / 2) / M;
    const z = P[o + 2] - (e.clientY - r.top - map.height / 2) / M;
    send(Object.assign({}, live.command, { target: [x, z] }));
  });
  el("mg-save").onclick = () => {
    post("/save", {}).then((d) => {
      live.saved = d; el("mg-status").className = "";
      el("mg-status").textContent = "saved " + d.frames + " frames to " + d.amc;
    }, (e) => fail(String(e.message)));
  };
  // ---- the stream: poll for frames; play them on the clock; a frame not there yet is a stall ----
  function poll() {
    fetch("/frames?since=" + live.have + "&played=" + live.frame)
      .then((r) => r.json().then((d) => { if (!r.ok) throw new Error(d.error); return d; }))
      .then((d) => {
        for (const v of d.positions) P.push(v * S);
        live.have += d.n;
        live.lead = d.lead_s;
        setTimeout(poll, d.n === 240 ? 0 : 50);
      }, (e) => { fail(String(e.message)); setTimeout(poll, 500); });
  }
  let t0 = 0, k0 = 0;
  function tick(now) {
    if (!live.started && live.have >= C.lead_s * C.fps_view) {
      live.started = true; t0 = now; k0 = 0;
    }
    if (live.started) {
      const kk = k0 + Math.floor((Math.max(0, now - t0) / 1000) * C.fps_view);
      if (kk >= live.have) {  // nothing to play: hold the last frame, count the stall once
        if (!live.stalled) { live.stalls++; live.stalled = true; }
        k0 = live.have - 1; t0 = now;
      } else {
        live.stalled = false;
        live.frame = kk;
      }
    }
    if (live.have > 0 && !busy && live.frame !== shown) {
      const o = live.frame * J * 3;
      trail.push([P[o], P[o + 2]]);
      if (trail.length > 3000) trail.shift();
      draw(live.frame);
    }
    requestAnimationFrame(tick);
  }
  const config = { displaylogo: false, responsive: true, scrollZoom: true, plotGlPixelRatio: 1 };
  const figure = [{
    type: "scatter3d", mode: "lines+markers", x: [], y: [], z: [], hoverinfo: "skip",
    line: { width: 6, color: colors }, marker: { size: sizes, color: colors },
  }];
  const scene = only2d ? Promise.resolve() : Plotly.newPlot(gd, figure, layout(), config);
  live.ready = scene.then(() => {
    show(); poll(); requestAnimationFrame(tick);
  });
})();
