(function () {
  const D = JSON.parse(document.getElementById("DATA_ID").textContent);
  const gd = document.getElementById("SCENE_ID"), tl = document.getElementById("TIMELINE_ID");
  const F = JSON.parse(document.getElementById("FIGURES_ID").textContent);
  const K = D.frames.length, J = D.joints.length, S = D.scale, V = D.views;
  const P = Float64Array.from(D.positions, (v) => v * S);
  const el = (id) => document.getElementById(id);
  const slider = el("mg-slider"), play = el("mg-play"), follow = el("mg-follow");
  slider.max = K - 1;
  const rowStart = D.rows.map((r) => r[0]);
  const headParent = D.head >= 0 ? D.bones.find((bn) => bn[1] === D.head)[0] : -1;
  function rowOf(f) {  // the last path row starting at or before output frame f
    let lo = 0, hi = rowStart.length - 1;
    while (lo < hi) {
      const mid = (lo + hi + 1) >> 1;
      if (rowStart[mid] <= f) lo = mid; else hi = mid - 1;
    }
    return lo;
  }
  // One pose as the figure trace's vertices (the layout of viewer._figure_vertices), in plotly's
  // axes: (X, Y, Z up) = world (z, x, y).
  function pose(k) {
    const X = [], Y = [], Z = [], o = k * J * 3;
    const put = (j, ground) => {
      X.push(P[o + 3 * j + 2]); Y.push(P[o + 3 * j]); Z.push(ground ? 0 : P[o + 3 * j + 1]);
    };
    const gap = () => { X.push(null); Y.push(null); Z.push(null); };
    for (const [a, b] of D.bones) { put(a); put(b); gap(); }
    if (D.head >= 0) {
      const h = D.head, p = headParent, mx = (P[o + 3 * p + 2] + P[o + 3 * h + 2]) / 2;
      const my = (P[o + 3 * p] + P[o + 3 * h]) / 2, mz = (P[o + 3 * p + 1] + P[o + 3 * h + 1]) / 2;
      X.push(mx, mx, null); Y.push(my, my, null); Z.push(mz, mz, null);
    }
    for (const [a, b] of D.bones) { put(a, true); put(b, true); gap(); }
    return { X, Y, Z, rx: P[o], rz: P[o + 2] };
  }
  const nSkeleton = 3 * D.bones.length + (D.head >= 0 ? 3 : 0);
  // per vertex: each bone in its side's colour, the centre orange while blending (figures.py)
  function colors(blending) {
    const side = [blending ? D.blend_color : D.side_colors[0], ...D.side_colors.slice(1)];
    const out = new Array(nSkeleton + 3 * D.bones.length).fill(D.shadow_color);
    D.bone_sides.forEach((s, i) => out.fill(side[s], 3 * i, 3 * i + 3));
    return out.fill(side[0], 3 * D.bones.length, nSkeleton);
  }
  const restColors = colors(false), blendColors = colors(true);
  function status(k) {
    const f = D.frames[k], r = D.rows[rowOf(f)];
    const blending = r[3] === 1 && f < r[0] + D.blend;
    const from = blending ? D.clips[D.rows[rowOf(r[0] - 1)][2]] : "";
    return { f, clip: D.clips[r[2]], color: D.clip_colors[r[2]], blending, from, i: f - r[0] + 1 };
  }
  let k = 0, shown = -1, busy = false, playing = false, t0 = 0, k0 = 0;
  const stats = { drawn: 0, draw_ms: [], intervals: [], last: null, skipped: 0 };
  function draw(k) {
    const p = pose(k), s = status(k), c = s.blending ? blendColors : restColors;
    const lay = {};
    if (follow.checked && !dragging) {  // centre on the root, keep the user's eye offset
      const c = { x: (p.rz - V.mid[0]) * V.unit, y: (p.rx - V.mid[1]) * V.unit,
                  z: (V.follow_height - V.mid[2]) * V.unit };
      lay["scene.camera.center"] = c;
      lay["scene.camera.eye"] = { x: c.x + eyeOffset[0], y: c.y + eyeOffset[1],
                                  z: c.z + eyeOffset[2] };
    }
    busy = true;
    const t = performance.now(), x = D.frames[k] / D.fps;
    return Promise.all([
      Plotly.update(gd, { x: [p.X], y: [p.Y], z: [p.Z], "line.color": [c], "marker.color": [c] },
                    lay, [2]),
      Plotly.relayout(tl, { "shapes[0].x0": x, "shapes[0].x1": x }),
    ]).then(() => {
      const now = performance.now();
      if (shown >= 0 && playing) stats.skipped += Math.max(0, k - shown - 1);
      busy = false; shown = k; stats.drawn++; stats.draw_ms.push(now - t);
      if (stats.last !== null) stats.intervals.push(now - stats.last);
      stats.last = now;
      el("mg-time").textContent =
        (s.f / D.fps).toFixed(2) + " / " + (D.n_frames / D.fps).toFixed(2) + " s";
      el("mg-frame").textContent = "frame " + s.f + " (" + (k + 1) + " of " + K + " embedded)";
      el("mg-clip").textContent = s.clip;
      el("mg-swatch").style.background = s.color;
      const b = el("mg-blend");
      b.textContent = s.blending
        ? "BLEND " + s.from + " → " + s.clip + " " + s.i + "/" + D.blend : "no blend";
      b.className = s.blending ? "on" : "";
      slider.value = k;
    });
  }
  function seek(kk) { k = Math.max(0, Math.min(K - 1, kk)); t0 = performance.now(); k0 = k; }
  function tick(now) {
    if (playing) {  // the clock picks the frame: real speed, however long a frame takes to draw
      // max(0, …): the frame's timestamp can precede the jump that set t0
      const dt = Math.max(0, now - t0) / 1000;
      const kk = k0 + Math.floor(dt * D.fps_view * Number(el("mg-speed").value));
      if (kk >= K) seek(0); else k = kk;
    }
    if (!busy && k !== shown) draw(k);
    requestAnimationFrame(tick);
  }
  function setPlaying(on) {
    playing = on; play.textContent = on ? "❚❚ pause" : "▶ play"; seek(k);
    stats.intervals = []; stats.draw_ms = []; stats.last = null; stats.skipped = 0; stats.drawn = 0;
  }
  play.onclick = () => setPlaying(!playing);
  slider.oninput = () => seek(Number(slider.value));
  el("mg-speed").onchange = () => seek(k);
  follow.onchange = () => {  // a camera that moves with the root, or the whole walk
    if (follow.checked) { shown = -1; return; }
    busy = true;
    Plotly.relayout(gd, { "scene.camera.center": V.overview.center,
                          "scene.camera.eye": V.overview.eye })
      .then(() => { busy = false; });
  };
  // The user's orbit and zoom in follow mode: kept as the eye's offset from the centre; no
  // camera moves while a button is down, so a drag is not fought.
  let eyeOffset = V.follow_eye.slice(), dragging = false;
  gd.addEventListener("pointerdown", () => { dragging = true; });
  window.addEventListener("pointerup", () => { dragging = false; });
  document.addEventListener("keydown", (e) => {
    if (e.target.tagName === "SELECT") return;
    if (e.key === " ") { setPlaying(!playing); e.preventDefault(); }
    else if (e.key === "ArrowRight") seek(k + 1);
    else if (e.key === "ArrowLeft") seek(k - 1);
  });
  const config = { displaylogo: false, responsive: true, scrollZoom: true, plotGlPixelRatio: 1 };
  window.mgpipeViewer = {
    data: D, stats, seek, setPlaying, shown: () => shown, playing: () => playing,
    ready: Promise.all([
      Plotly.newPlot(gd, F.scene.data, F.scene.layout, config),
      Plotly.newPlot(tl, F.timeline.data, F.timeline.layout,
                     Object.assign({}, config, { displayModeBar: false, scrollZoom: false })),
    ]).then(() => {
      gd.on("plotly_relayout", (ev) => {
        const cam = ev["scene.camera"];
        if (cam && follow.checked) {
          eyeOffset = [cam.eye.x - cam.center.x, cam.eye.y - cam.center.y,
                       cam.eye.z - cam.center.z];
        }
      });
      tl.on("plotly_click", (ev) => {  // jump to the clicked bar's start or transition
        const pt = ev.points && ev.points[0];
        if (pt) seek(Math.round(((pt.data.type === "bar" ? pt.base : pt.x) * D.fps) / D.step));
      });
      draw(0);
      requestAnimationFrame(tick);
    }),
  };
})();
