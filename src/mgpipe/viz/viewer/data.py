"""The page's embedded data: frames as 0.1 mm integers, the walk, bones, colours and the scene's
fixed views; and reading it back from a page (what the tests and benchmarks check)."""

from __future__ import annotations

import json

import numpy as np

from ...core.errors import InputError
from ..render.animation import CENTRE, LEFT, RIGHT
from ..render.camera import body_sides
from ..render.canvas import clip_colors
from .motion import ViewerMotion

# The page's element ids (page.html, player.js and viewer.css name them by token, see page.py).
DATA_ID = "mgpipe-viewer-data"
FIGURES_ID = "mgpipe-viewer-figures"
SCENE_ID = "mgpipe-scene"
TIMELINE_ID = "mgpipe-timeline"
SCALE = 1e-4  # metres per stored integer unit
# centre, left, right bones: the GIF's colours (``render.animation``), sides by ``body_sides``
SIDE_COLORS = tuple("#{:02x}{:02x}{:02x}".format(*c) for c in (CENTRE, LEFT, RIGHT))
BLEND_COLOR = "#e8590c"  # the centre bones (spine, head) while a blend is in progress
SEAM_COLOR = "#000000"  # transition marks on the trail and the timeline
SHADOW_COLOR = "#c8c8c8"
SCENE_HEIGHT = 2.4  # m: the scene's vertical range (at least)
FOLLOW_EYE = (3.3, 2.8, 1.5)  # m: the follow camera's eye from its target (plotly X, Y, Z)
FOLLOW_TARGET_HEIGHT = 0.9  # m: the follow camera looks at the root's ground point this high


def frame_step(fps: float, fps_view: float) -> int:
    """Embed every ``step``-th frame: the nearest step giving at most ``fps_view`` frames/s."""
    if fps_view <= 0:
        raise InputError.of_param("fps_view", "expected a number > 0", f"found {fps_view:g}")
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
    sides = body_sides(m.joint_names)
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
        "side_colors": list(SIDE_COLORS),
        "bone_sides": [int(sides[j]) for _, j in bones],  # 0 centre, 1 left, 2 right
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
