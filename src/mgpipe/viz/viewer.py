"""A self-contained HTML viewer of a synthesized motion: the skeleton in 3D, orbit, play, scrub.

One file, no network: plotly.js (shipped inside the ``plotly`` Python package) is inlined, the
motion is embedded once as JSON (``<script type="application/json" id="mgpipe-viewer-data">``)
and a small player script moves the skeleton with ``Plotly.update`` on the browser's animation
clock. The clock decides the frame (frame = elapsed real time × embedded fps), so playback runs at
real speed however fast the machine draws; a slow machine shows fewer frames, never slower motion.
Plotly's own animation frames play every frame in turn, so slow drawing slows the motion; they
were measured slower and larger (docs/formats.md, benchmarks/bench_viewer.py).

Frames are subsampled to ``fps_view`` (every ``step``-th output frame), and positions are stored
as integers of 0.1 mm (``scale`` = 1e-4 m), so the file stays small and parsing the data back
gives the FK positions to 5e-5 m. Equal inputs give byte-identical files (fixed element ids,
no timestamps).
"""

from __future__ import annotations

import html
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.errors import InputError
from ..graph.segments import read_segments
from ..io.amc import parse_amc
from ..io.atomic import write_text
from ..motion.kinematics import motion_positions
from .render import read_path_table
from .render.canvas import clip_colors

DATA_ID = "mgpipe-viewer-data"
FIGURES_ID = "mgpipe-viewer-figures"
SCENE_ID = "mgpipe-scene"
TIMELINE_ID = "mgpipe-timeline"
SCALE = 1e-4  # metres per stored integer unit
SKELETON_COLOR = "#1b2a4a"  # dark navy: stands out on white and against every clip colour
BLEND_COLOR = "#e8590c"  # the skeleton while a blend is in progress
SEAM_COLOR = "#000000"  # transition marks on the trail and the timeline
SHADOW_COLOR = "#c8c8c8"
SCENE_HEIGHT = 2.4  # m: the scene's vertical range (at least)
FOLLOW_EYE = (3.3, 2.8, 1.5)  # m: the follow camera's eye from its target (plotly X, Y, Z)
FOLLOW_TARGET_HEIGHT = 0.9  # m: the follow camera looks at the root's ground point this high


@dataclass
class ViewerMotion:
    """What the page shows, in SI units: the whole output motion and its walk."""

    title: str
    positions: np.ndarray  # (F, J, 3) global joint positions, metres, Y up
    fps: float
    joint_names: list[str]
    parents: np.ndarray  # (J,)
    clip_names: list[str]  # the dataset's clips (colour index = position here)
    row_start: np.ndarray  # (S,) output frame where each path row starts
    row_stop: np.ndarray  # (S,)
    row_clip: np.ndarray  # (S,) index into clip_names
    row_transition: np.ndarray  # (S,) bool: entered through a blend of Nb frames
    blend: int  # Nb


def load_motion(
    segments: str | os.PathLike,
    amc: str | os.PathLike,
    path: str | os.PathLike,
    title: str = "",
) -> ViewerMotion:
    """Read the skeleton and clip names (segments.h5), the AMC (through FK) and its path.tsv."""
    seg = read_segments(segments, frames=False)
    motion = parse_amc(amc, seg.skeleton)
    pos = motion_positions(seg.skeleton, motion, seg.rig) * seg.meters_per_unit
    table = read_path_table(path)
    n = pos.shape[0]
    if table.output_start[0] != 0 or np.any(table.output_start[1:] != table.output_stop[:-1]):
        raise InputError(path, None, "expected rows tiling the output frames from 0", "found gaps")
    if table.output_stop[-1] != n:
        raise InputError(
            path,
            None,
            f"expected rows covering the AMC's {n} frames ({amc})",
            f"found output_stop {int(table.output_stop[-1])}",
        )
    index = {c: k for k, c in enumerate(seg.clip_names)}
    unknown = sorted(set(table.clip) - set(index))
    if unknown:
        raise InputError(
            path,
            None,
            f"expected clips of {segments} ({', '.join(seg.clip_names[:4])}, …)",
            f"found {unknown[0]!r}",
        )
    return ViewerMotion(
        title=title or Path(amc).stem,
        positions=pos,
        fps=seg.fps,
        joint_names=list(seg.rig.names),
        parents=np.asarray(seg.rig.parents),
        clip_names=list(seg.clip_names),
        row_start=table.output_start,
        row_stop=table.output_stop,
        row_clip=np.array([index[c] for c in table.clip], dtype=np.int64),
        row_transition=table.transition,
        blend=seg.blend,
    )


def frame_step(fps: float, fps_view: float) -> int:
    """Embed every ``step``-th frame: the nearest step giving at most ``fps_view`` frames/s."""
    if fps_view <= 0:
        raise InputError.of_option("--fps-view", "expected a number > 0", f"found {fps_view:g}")
    return max(1, int(np.ceil(fps / fps_view - 1e-9)))


def _hex(rgb: np.ndarray) -> list[str]:
    return ["#{:02x}{:02x}{:02x}".format(*c) for c in np.round(np.asarray(rgb) * 255).astype(int)]


def viewer_data(m: ViewerMotion, fps_view: float = 30.0) -> dict:
    """The embedded JSON: frames (0.1 mm integers, flat), the walk, bones and colours."""
    step = frame_step(m.fps, fps_view)
    frames = np.arange(0, m.positions.shape[0], step)
    q = np.round(m.positions[frames] / SCALE).astype(np.int64)  # (K, J, 3)
    bones = [[int(p), j] for j, p in enumerate(m.parents.tolist()) if p >= 0]
    head = m.joint_names.index("head") if "head" in m.joint_names else -1
    colors = _hex(clip_colors(len(m.clip_names)))
    nb = m.blend
    windows = [
        [int(s), int(min(s + nb, e))]
        for s, e, t in zip(m.row_start, m.row_stop, m.row_transition)
        if t
    ]
    return {
        "format": "mgpipe-viewer",
        "version": 1,
        "title": m.title,
        "fps": m.fps,
        "n_frames": int(m.positions.shape[0]),
        "step": step,
        "fps_view": m.fps / step,
        "frames": [int(f) for f in frames],
        "scale": SCALE,
        "joints": m.joint_names,
        "bones": bones,
        "head": head,
        "positions": q.reshape(-1).tolist(),
        "clips": m.clip_names,
        "clip_colors": colors,
        "skeleton_color": SKELETON_COLOR,
        "blend_color": BLEND_COLOR,
        "shadow_color": SHADOW_COLOR,
        "blend": nb,
        "rows": [
            [int(a), int(b), int(c), int(t)]
            for a, b, c, t in zip(m.row_start, m.row_stop, m.row_clip, m.row_transition)
        ],
        "windows": windows,
        "views": views(m),
    }


def read_viewer_data(html_text: str) -> dict:
    """The embedded JSON back from a viewer page, with ``positions`` as (K, J, 3) metres."""
    start_tag = f'<script type="application/json" id="{DATA_ID}">'
    a = html_text.find(start_tag)
    if a < 0:
        raise InputError(
            "<viewer page>", None, f"expected a {DATA_ID} script in the page", "found none"
        )
    b = html_text.find("</script>", a)
    data = json.loads(html_text[a + len(start_tag) : b])
    k, j = len(data["frames"]), len(data["joints"])
    data["positions"] = np.asarray(data["positions"], dtype=float).reshape(k, j, 3) * data["scale"]
    return data


# --------------------------------------------------------------------------------------------
# the plotly figure (static parts; the player script fills in the skeleton)


def _plotly_xyz(p: np.ndarray) -> tuple[list, list, list]:
    """World (x, y up, z) → plotly's (X, Y, Z up) = (z, x, y), rounded to 0.1 mm.

    Plotly's turntable orbits about its Z axis whatever ``camera.up`` says, so the world's up
    must be plotly's Z; the cyclic swap is a rotation, so the figure is not mirrored.
    """
    p = np.round(np.asarray(p, dtype=float).reshape(-1, 3), 4)
    return p[:, 2].tolist(), p[:, 0].tolist(), p[:, 1].tolist()


def views(m: ViewerMotion) -> dict:
    """The scene's fixed ranges and aspect (plotly axes: the whole walk, metres at equal scale,
    1 m grid on the ground) and the cameras.

    Plotly's camera works in the scene's normalised box: a point v sits at
    ``(v − mid) / span · aspect`` per axis (checked in a browser). With the aspect proportional to
    the spans that is ``(v − mid) / big`` on every axis, so the follow camera (its centre on the
    root, its eye ``FOLLOW_EYE`` metres away) is a camera move, which plotly draws without
    recomputing the scene (half the cost of moving the axis ranges, measured).
    """
    root = m.positions[:, 0]
    lo = np.floor(root[:, [0, 2]].min(axis=0) - 1.0)  # (x, z)
    hi = np.ceil(root[:, [0, 2]].max(axis=0) + 1.0)
    top = max(SCENE_HEIGHT, float(np.ceil(m.positions[..., 1].max() * 10) / 10))
    lo3 = np.array([lo[1], lo[0], 0.0])  # plotly X, Y, Z = world z, x, y
    hi3 = np.array([hi[1], hi[0], top])
    span = hi3 - lo3
    big = float(span.max())
    aspect = np.round(span / big, 6)
    return {
        "x": [float(lo3[0]), float(hi3[0])],
        "y": [float(lo3[1]), float(hi3[1])],
        "z": [0.0, top],
        "aspect": dict(zip("xyz", aspect.tolist())),
        "mid": ((lo3 + hi3) / 2).tolist(),
        "unit": 1.0 / big,  # normalised box units per metre
        "follow_eye": (np.round(np.asarray(FOLLOW_EYE) / big, 6)).tolist(),
        "follow_height": FOLLOW_TARGET_HEIGHT,
        "overview": {"eye": {"x": 0.9, "y": 0.75, "z": 0.55}, "center": {"x": 0, "y": 0, "z": 0}},
    }


def _figure_vertices(q: np.ndarray, bones: np.ndarray, head: int) -> np.ndarray:
    """(V, 3) vertices of the figure trace for one pose ``q`` (J, 3), NaN between pieces: each
    bone, a zero-length piece at the middle of the head bone (its ball), then each bone's
    shadow on the ground. The player builds the same layout in JavaScript."""
    gap = np.full((len(bones), 1, 3), np.nan)
    sk = np.concatenate([q[bones], gap], axis=1).reshape(-1, 3)
    shadow = np.concatenate([q[bones] * [1.0, 0.0, 1.0], gap], axis=1).reshape(-1, 3)
    parts = [sk]
    if head >= 0:
        mid = (q[head] + q[bones[bones[:, 1] == head, 0][0]]) / 2
        parts.append(np.stack([mid, mid, np.full(3, np.nan)]))
    return np.concatenate(parts + [shadow])


def _none(values: list) -> list:
    """NaN → None (JSON null: a gap in a plotly line)."""
    return [None if v != v else v for v in values]


def _follow_target(data: dict, v: dict) -> list[float]:
    """The follow camera's centre at frame 0 in the normalised box (the player does the same)."""
    q = np.asarray(data["positions"][:3], dtype=float) * data["scale"]  # root, world x y z
    p = np.array([q[2], q[0], v["follow_height"]])
    return np.round((p - v["mid"]) * v["unit"], 6).tolist()


def scene_figure(data: dict, m: ViewerMotion) -> dict:
    """The 3D plot: traces 0 root trail, 1 transitions on the trail, 2 the figure (skeleton, head,
    shadow: one trace, so a frame is one restyle), drawn at frame 0, seen by the follow camera."""
    root = m.positions[:, 0]
    v = data["views"]
    colors = data["clip_colors"]
    fr = np.asarray(data["frames"])
    row_of = np.searchsorted(m.row_start, fr, side="right") - 1
    seam = np.array([w[0] for w in data["windows"]], dtype=np.int64)
    ground = np.array([1.0, 0.0, 1.0])
    tx, ty, tz = _plotly_xyz(root[fr] * ground)
    sx, sy, sz = _plotly_xyz(root[seam] * ground)
    bones = np.asarray(data["bones"], dtype=np.int64).reshape(-1, 2)
    q0 = np.asarray(data["positions"][: 3 * len(data["joints"])], dtype=float) * data["scale"]
    fx, fy, fz = _plotly_xyz(_figure_vertices(q0.reshape(-1, 3), bones, data["head"]))
    n_sk = 3 * len(bones) + (3 if data["head"] >= 0 else 0)
    sizes = [2.5] * (3 * len(bones)) + ([11, 0, 0] if data["head"] >= 0 else [])
    sizes += [0] * (3 * len(bones))
    vertex_colors = [
        SKELETON_COLOR
    ] * n_sk  # frame 0 is never a blend + [SHADOW_COLOR] * (3 * len(bones))
    traces = [
        dict(
            type="scatter3d",
            mode="lines",
            x=tx,
            y=ty,
            z=tz,
            line=dict(color=[colors[c] for c in m.row_clip[row_of]], width=4),
            hoverinfo="skip",
            name="root trail (colour: source clip)",
        ),
        dict(
            type="scatter3d",
            mode="markers",
            x=sx,
            y=sy,
            z=sz,
            marker=dict(color=SEAM_COLOR, size=3, symbol="diamond"),
            text=[f"blend at {s / m.fps:.2f} s" for s in seam],
            hoverinfo="text",
            name="transitions (blend starts)",
        ),
        dict(
            type="scatter3d",
            mode="lines+markers",
            x=_none(fx),
            y=_none(fy),
            z=_none(fz),
            line=dict(color=vertex_colors, width=7),
            marker=dict(color=vertex_colors, size=sizes, line=dict(width=0)),
            hoverinfo="skip",
            connectgaps=False,
            name="skeleton (orange while blending)",
        ),
    ]
    # the axes' 1 m grid lines on the bottom of the box are the ground grid
    axis = dict(
        showbackground=False, gridcolor="#dcdcdc", zeroline=False, showspikes=False, dtick=1
    )
    target = _follow_target(data, v)
    layout = dict(
        margin=dict(l=0, r=0, t=0, b=0),
        paper_bgcolor="#ffffff",
        showlegend=True,
        legend=dict(x=0.01, y=0.99, bgcolor="rgba(255,255,255,0.7)", font=dict(size=11)),
        uirevision="keep",  # updates keep the user's orbit and zoom
        scene=dict(
            # plotly X, Y, Z = world z, x, y (see _plotly_xyz)
            xaxis=dict(title=dict(text="z (m)"), range=v["x"], **axis),
            yaxis=dict(title=dict(text="x (m)"), range=v["y"], **axis),
            zaxis=dict(title=dict(text="y (m), up"), range=v["z"], **{**axis, "dtick": 0.5}),
            aspectmode="manual",
            aspectratio=v["aspect"],
            camera=dict(
                center=dict(zip("xyz", target)),
                eye=dict(zip("xyz", (np.asarray(target) + v["follow_eye"]).tolist())),
            ),
            dragmode="turntable",
        ),
    )
    return dict(data=traces, layout=layout)


def timeline_figure(data: dict, m: ViewerMotion) -> dict:
    """The timeline under the scene: one bar per path row coloured by its clip, ▼ at each
    transition (blend start), and a cursor line (shape 0) the player moves."""
    colors = data["clip_colors"]
    seam = np.array([w[0] for w in data["windows"]], dtype=np.int64)
    traces = [
        dict(
            type="bar",
            orientation="h",
            base=(m.row_start / m.fps).round(4).tolist(),
            x=((m.row_stop - m.row_start) / m.fps).round(4).tolist(),
            y=[0] * len(m.row_start),
            width=1.0,
            marker=dict(color=[colors[c] for c in m.row_clip], line=dict(width=0)),
            text=[m.clip_names[c] for c in m.row_clip],
            hovertemplate="%{text} from %{base:.2f} s<extra></extra>",
            textposition="none",
            showlegend=False,
            name="source clips",
        ),
        dict(
            type="scatter",
            mode="markers",
            x=(seam / m.fps).round(4).tolist(),
            y=[0.75] * seam.size,
            marker=dict(color=SEAM_COLOR, size=8, symbol="triangle-down"),
            text=[f"blend {s / m.fps:.2f}–{(s + m.blend) / m.fps:.2f} s" for s in seam],
            hovertemplate="%{text}<extra></extra>",
            showlegend=False,
            name="transitions",
        ),
    ]
    layout = dict(
        margin=dict(l=16, r=16, t=4, b=34),
        paper_bgcolor="#ffffff",
        plot_bgcolor="#ffffff",
        xaxis=dict(
            range=[0, m.positions.shape[0] / m.fps],
            title=dict(
                text="time (s) — bars: source clip; ▼ transitions (blends); click to jump",
                standoff=2,
                font=dict(size=11),
            ),
            fixedrange=True,
            ticks="outside",
        ),
        yaxis=dict(range=[-0.55, 1.0], visible=False, fixedrange=True),
        shapes=[
            dict(
                type="line",
                x0=0,
                x1=0,
                yref="paper",
                y0=0,
                y1=1,
                line=dict(color="#d00000", width=2),
            )
        ],
        hovermode="closest",
        bargap=0,
    )
    return dict(data=traces, layout=layout)


# --------------------------------------------------------------------------------------------
# the page

PLAYER_JS = r"""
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
  function colors(c) {
    const out = new Array(nSkeleton + 3 * D.bones.length).fill(D.shadow_color);
    return out.fill(c, 0, nSkeleton);
  }
  function status(k) {
    const f = D.frames[k], r = D.rows[rowOf(f)];
    const blending = r[3] === 1 && f < r[0] + D.blend;
    const from = blending ? D.clips[D.rows[rowOf(r[0] - 1)][2]] : "";
    return { f, clip: D.clips[r[2]], color: D.clip_colors[r[2]], blending, from, i: f - r[0] + 1 };
  }
  let k = 0, shown = -1, busy = false, playing = false, t0 = 0, k0 = 0;
  const stats = { drawn: 0, draw_ms: [], intervals: [], last: null, skipped: 0 };
  function draw(k) {
    const p = pose(k), s = status(k), c = colors(s.blending ? D.blend_color : D.skeleton_color);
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
"""

PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="generator" content="mgpipe viewer">
<title>{title}</title>
<style>
html, body {{ margin: 0; height: 100%; font: 14px system-ui, sans-serif; color: #222; }}
body {{ display: flex; flex-direction: column; overflow: hidden; }}
header {{ padding: 6px 10px 4px; border-bottom: 1px solid #ddd; }}
header h1 {{ font-size: 16px; margin: 0 0 2px 0; }}
header p {{ margin: 0; color: #555; font-size: 12px; }}
#controls {{ display: flex; gap: 12px; align-items: center; padding: 5px 10px; flex-wrap: wrap; }}
#mg-slider {{ flex: 1; min-width: 160px; }}
#mg-swatch {{ display: inline-block; width: 12px; height: 12px; border-radius: 2px;
  vertical-align: middle; margin-right: 4px; }}
#mg-blend {{ padding: 1px 6px; border-radius: 3px; color: #888; border: 1px solid #ccc; }}
#mg-blend.on {{ background: {blend}; color: #fff; border-color: {blend}; }}
#{scene_id} {{ flex: 1; min-height: 300px; }}
#{timeline_id} {{ height: 92px; flex: none; }}
</style>
<script>{plotlyjs}</script>
</head>
<body>
<header>
<h1>{title}</h1>
<p>{summary}</p>
</header>
<div id="controls">
<button id="mg-play" type="button">▶ play</button>
<input id="mg-slider" type="range" min="0" max="0" value="0" step="1" aria-label="time">
<span id="mg-time"></span>
<span id="mg-frame"></span>
<span><span id="mg-swatch"></span>clip <b id="mg-clip"></b></span>
<span id="mg-blend">no blend</span>
<label>speed <select id="mg-speed">
<option value="0.25">0.25×</option><option value="0.5">0.5×</option>
<option value="1" selected>1× (real time)</option><option value="2">2×</option>
</select></label>
<label><input id="mg-follow" type="checkbox" checked> follow</label>
</div>
<div id="{scene_id}"></div>
<div id="{timeline_id}"></div>
<script type="application/json" id="{data_id}">{data}</script>
<script type="application/json" id="{figures_id}">{figures}</script>
<script>{player}</script>
</body>
</html>
"""


def _json(obj) -> str:
    """Compact JSON that is safe inside a <script> element."""
    text = json.dumps(obj, separators=(",", ":"), ensure_ascii=False, allow_nan=False)
    return text.replace("<", "\\u003c")


def _checked(fig: dict) -> dict:
    """The figure through plotly's validators (a misspelt attribute fails here, not silently in
    the browser), as plain JSON-ready data."""
    import plotly.graph_objects as go

    return json.loads(go.Figure(fig).to_json(validate=False))


def build_html(m: ViewerMotion, fps_view: float = 30.0) -> tuple[str, dict]:
    """The page and its embedded data."""
    from plotly.offline import get_plotlyjs

    data = viewer_data(m, fps_view)
    figures = {
        "scene": _checked(scene_figure(data, m)),
        "timeline": _checked(timeline_figure(data, m)),
    }
    player = (
        PLAYER_JS.replace("DATA_ID", DATA_ID)
        .replace("FIGURES_ID", FIGURES_ID)
        .replace("SCENE_ID", SCENE_ID)
        .replace("TIMELINE_ID", TIMELINE_ID)
    )
    title = f"mgpipe viewer — {m.title}"
    page = PAGE.format(
        title=html.escape(title),
        summary=html.escape(summary_text(data)),
        plotlyjs=get_plotlyjs(),
        scene_id=SCENE_ID,
        timeline_id=TIMELINE_ID,
        data_id=DATA_ID,
        data=_json(data),
        figures_id=FIGURES_ID,
        figures=_json(figures),
        player=player,
        blend=BLEND_COLOR,
    )
    return page, data


def every(step: int) -> str:
    """'every frame', 'every 2nd frame', 'every 4th frame'."""
    if step == 1:
        return "every frame"
    suffix = {1: "st", 2: "nd", 3: "rd"}.get(step % 10 if step % 100 not in (11, 12, 13) else 0)
    return f"every {step}{suffix or 'th'} frame"


def summary_text(data: dict) -> str:
    n, k = data["n_frames"], len(data["frames"])
    return (
        f"{n} frames at {data['fps']:g} fps ({n / data['fps']:.1f} s), {len(data['windows'])} "
        f"transitions; {k} frames embedded ({every(data['step'])}: {data['fps_view']:g} per "
        "second), played at real speed. Drag to orbit, scroll to zoom; space: play/pause, "
        "←/→: step; click the timeline to jump."
    )


def write_viewer(
    out: str | os.PathLike,
    segments: str | os.PathLike,
    amc: str | os.PathLike,
    path: str | os.PathLike,
    title: str = "",
    fps_view: float = 30.0,
) -> dict:
    """Build and atomically write the viewer; returns figures for the command's summary."""
    t0 = time.perf_counter()
    m = load_motion(segments, amc, path, title)
    page, data = build_html(m, fps_view)
    write_text(out, page)
    return {
        "frames": data["n_frames"],
        "embedded": len(data["frames"]),
        "step": data["step"],
        "fps_view": data["fps_view"],
        "bytes": len(page.encode("utf-8")),
        "seconds": time.perf_counter() - t0,
    }
