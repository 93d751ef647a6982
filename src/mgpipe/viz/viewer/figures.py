"""The two plotly figures of the page (static parts; the player script moves the skeleton and
the cursor): the 3D scene and the timeline under it."""

from __future__ import annotations

import numpy as np

from .data import SEAM_COLOR
from .motion import ViewerMotion


def _plotly_xyz(p: np.ndarray) -> tuple[list, list, list]:
    """World (x, y up, z) → plotly's (X, Y, Z up) = (z, x, y), rounded to 0.1 mm.

    Plotly's turntable orbits about its Z axis whatever ``camera.up`` says, so the world's up
    must be plotly's Z; the cyclic swap is a rotation, so the figure is not mirrored.
    """
    p = np.round(np.asarray(p, dtype=float).reshape(-1, 3), 4)
    return p[:, 2].tolist(), p[:, 0].tolist(), p[:, 1].tolist()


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


def skeleton_colors(data: dict, blending: bool) -> list[str]:
    """Per vertex of the figure trace: each bone's side colour (its two points and the gap), the
    head's ball as the centre, the shadow grey; the centre turns ``blend_color`` while blending
    (the limbs keep their sides). ``player.js`` builds the same list per frame."""
    centre = data["blend_color"] if blending else data["side_colors"][0]
    side = [centre, *data["side_colors"][1:]]
    out = [side[s] for s in data["bone_sides"] for _ in range(3)]
    out += [centre] * 3 if data["head"] >= 0 else []
    return out + [data["shadow_color"]] * (3 * len(data["bone_sides"]))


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
    sizes = [2.5] * (3 * len(bones)) + ([11, 0, 0] if data["head"] >= 0 else [])
    sizes += [0] * (3 * len(bones))
    vertex_colors = skeleton_colors(data, blending=False)  # frame 0 is never a blend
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
            showlegend=False,  # per-vertex colours: its legend entry is trace 3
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
            name="skeleton",
            showlegend=False,  # per-vertex colours: its legend entries are traces 4-6
        ),
    ]
    # Legend entries of the traces coloured per vertex, which plotly's legend cannot draw (it
    # warns "Invalid color specifier" once per entry and draws black): one colour, no points.
    centre, left, right = data["side_colors"]
    for name, color, mode in (
        ("root trail (colour: source clip)", colors[int(m.row_clip[0])], "lines"),
        ("left limbs", left, "lines+markers"),
        ("right limbs", right, "lines+markers"),
        ("spine and head (orange while blending)", centre, "lines+markers"),
    ):
        line = dict(color=color, width=4)
        traces.append(
            dict(
                type="scatter3d",
                mode=mode,
                x=[None],
                y=[None],
                z=[None],
                line=line,
                marker=dict(color=color, size=3),
                hoverinfo="skip",
                name=name,
            )
        )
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
