"""``graph.png``: is the graph well connected? Clips as rows of nodes in time order, natural
edges along the rows, transitions as curves, the walk's own transitions on top."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.lines import Line2D

from ....graph.segments import Segments
from ..canvas import clip_colors, new_figure, save_figure
from ..inputs import RenderInputs

#: Transitions drawn as curves at most: beyond it a seeded random sample of this many is drawn
#: and the title says so (Agg's time grows with the curves: 3.2 M took 158 s; 20 000 take ~2 s,
#: and at the alpha floor the shade still reads as density).
MAX_CURVES = 20_000


def graph_layout(seg: Segments) -> np.ndarray:
    """(N, 2) deterministic positions: x = segment start time in its clip (s), y = clip row."""
    return np.stack([seg.seg_start / seg.fps, seg.seg_clip.astype(float)], axis=1)


def graph_figsize(n_clips: int) -> tuple[float, float]:
    return (12.0, float(np.clip(3.0 + 0.55 * n_clips, 5.5, 12.0)))


def bezier(p0: np.ndarray, p1: np.ndarray, p2: np.ndarray, k: int = 16) -> np.ndarray:
    """(E, k, 2) points on quadratic Bézier curves, vectorized over edges."""
    s = np.linspace(0.0, 1.0, k)[None, :, None]
    return (1 - s) ** 2 * p0[:, None] + 2 * (1 - s) * s * p1[:, None] + s**2 * p2[:, None]


def arc_ctrl(p0: np.ndarray, p2: np.ndarray, span: float) -> np.ndarray:
    """Control points of within-row arcs: up (screen) for forward jumps, down for backward, ≤ 0.4
    rows high."""
    dx = np.abs(p2[:, 0] - p0[:, 0])
    h = 0.8 * np.sqrt(dx / span) * np.where(p2[:, 0] >= p0[:, 0], -1.0, 1.0)
    return np.stack([(p0[:, 0] + p2[:, 0]) / 2, p0[:, 1] + h], axis=1)


def cross_ctrl(p0: np.ndarray, p2: np.ndarray, span: float, centre: float) -> np.ndarray:
    """Control points of between-row curves: bowed towards the middle of the plot, so they stay
    inside it."""
    mid = (p0 + p2) / 2
    bow = (
        0.04
        * span
        * np.sqrt(np.abs(p2[:, 1] - p0[:, 1]))
        * np.where(mid[:, 0] <= centre, 1.0, -1.0)
    )
    return np.stack([mid[:, 0] + bow, mid[:, 1]], axis=1)


def plot_graph(inp: RenderInputs, out: str | os.PathLike) -> Path:
    """Clips as rows of nodes in time order, natural edges along rows, transitions as curves."""
    seg, graph = inp.seg, inp.graph
    xy = graph_layout(seg)
    n_clips = len(seg.clip_names)
    colors = clip_colors(n_clips)
    pairs = np.stack([graph.src, graph.dst], axis=1).astype(np.int64).reshape(-1, 2)
    natural = pairs[graph.natural]
    transitions = pairs[~graph.natural]
    same = seg.seg_clip[transitions[:, 0]] == seg.seg_clip[transitions[:, 1]]
    drawn = curve_sample(transitions.shape[0])
    fig = new_figure(graph_figsize(n_clips))
    ax = fig.subplots()
    span = float(xy[:, 0].max() - xy[:, 0].min()) or 1.0
    centre = float(xy[:, 0].min() + xy[:, 0].max()) / 2
    _draw_edges(ax, inp, xy, natural, transitions[drawn], same[drawn], span, centre, colors)
    taken = _draw_walk(ax, inp, xy, span, centre)
    visited = _draw_nodes(ax, inp, xy, colors)
    ax.set_ylim(n_clips - 0.5, -0.5)
    ax.set_xlim(xy[:, 0].min() - 0.01 * span, xy[:, 0].max() + 0.01 * span)
    step = max(1, int(np.ceil(n_clips / 40)))
    ax.set_yticks(
        np.arange(0, n_clips, step),
        [seg.clip_names[k] for k in range(0, n_clips, step)],
        fontsize=9 if n_clips <= 12 else 8,  # at most 40 labels: 8 pt still fits a row
    )
    ax.set_xlabel("segment start time within its clip (s)")
    ax.set_ylabel("source clip (one row per clip)")
    handles = _legend_handles(inp, colors, same, taken, visited)
    fig.legend(handles=handles, loc="outside lower center", ncol=3, fontsize=8, frameon=False)
    frac = inp.graph_summary.get("scc_fraction")
    frac_txt = f", largest SCC {float(frac):.1%} of nodes" if frac is not None else ""
    sample_txt = (
        f"\n(transition curves drawn: a random {drawn.size:,} of the {transitions.shape[0]:,})"
        if drawn.size < transitions.shape[0]
        else ""
    )
    ax.set_title(
        f"Motion graph — dataset {inp.dataset}: {graph.n_nodes} nodes kept of {seg.n}, "
        f"{transitions.shape[0]} transitions at t = {inp.threshold:.3g}{frac_txt}{sample_txt}",
        fontsize=11,
    )
    return save_figure(fig, out)


def curve_sample(n: int, limit: int = MAX_CURVES) -> np.ndarray:
    """Sorted indices of the transitions drawn: all ``n`` up to ``limit``, else a seeded random
    ``limit`` of them (the same figure on every run)."""
    if n <= limit:
        return np.arange(n)
    return np.sort(np.random.default_rng(0).choice(n, size=limit, replace=False))


def _draw_edges(ax, inp, xy, natural, transitions, same, span, centre, colors) -> None:
    """Transitions faded by their number (within-clip arcs, cross-clip curves), then the natural
    edges along each row in the clip's colour."""
    # within-clip transitions: arcs above the row for forward jumps, below for backward ones
    within = transitions[same]
    p0, p2 = xy[within[:, 0]], xy[within[:, 1]]
    curves_in = bezier(p0, arc_ctrl(p0, p2, span), p2)
    # cross-clip transitions: bent sideways (in proportion to the rows crossed), between the rows
    cross = transitions[~same]
    q0, q2 = xy[cross[:, 0]], xy[cross[:, 1]]
    curves_x = bezier(q0, cross_ctrl(q0, q2, span, centre), q2)
    # Dense graphs have thousands of transitions: fade each line so density reads as shade.
    alpha = float(np.clip(60.0 / max(transitions.shape[0], 1), 0.03, 0.5))
    ax.add_collection(
        LineCollection(curves_x, colors="#6a3d9a", linewidths=0.5, alpha=alpha, zorder=1)
    )
    ax.add_collection(
        LineCollection(curves_in, colors="#555555", linewidths=0.5, alpha=alpha, zorder=1)
    )
    ax.add_collection(
        LineCollection(
            np.stack([xy[natural[:, 0]], xy[natural[:, 1]]], axis=1),
            colors=colors[inp.seg.seg_clip[natural[:, 0]]],
            linewidths=2.0,
            zorder=2,
        )
    )


def _draw_walk(ax, inp: RenderInputs, xy, span: float, centre: float) -> np.ndarray:
    """The transitions the synthesized walk took, in black on top; returns them (T, 2)."""
    entered = np.flatnonzero(inp.path.transition[1:]) + 1
    taken = np.unique(
        np.stack([inp.path.node[entered - 1], inp.path.node[entered]], axis=1), axis=0
    )
    t0, t2 = xy[taken[:, 0]], xy[taken[:, 1]]
    same_row = t0[:, 1] == t2[:, 1]
    ctrl = np.where(same_row[:, None], arc_ctrl(t0, t2, span), cross_ctrl(t0, t2, span, centre))
    ax.add_collection(
        LineCollection(bezier(t0, ctrl, t2), colors="black", linewidths=1.3, alpha=0.85, zorder=3)
    )
    return taken


def _draw_nodes(ax, inp: RenderInputs, xy, colors) -> np.ndarray:
    """Kept nodes in their clip's colour, visited ones ringed, removed ones as grey crosses;
    returns the visited nodes."""
    seg = inp.seg
    kept = np.setdiff1d(np.arange(seg.n), inp.removed)
    ms = float(np.clip(2000.0 / seg.n, 3.0, 25.0))
    ax.scatter(xy[kept, 0], xy[kept, 1], s=ms, c=colors[seg.seg_clip[kept]], linewidths=0, zorder=4)
    visited = np.unique(inp.path.node)
    ax.scatter(
        xy[visited, 0],
        xy[visited, 1],
        s=ms * 2.2,
        facecolors="none",
        edgecolors="black",
        linewidths=0.6,
        zorder=5,
    )
    ax.scatter(
        xy[inp.removed, 0],
        xy[inp.removed, 1],
        s=60,
        c="#bbbbbb",
        marker="X",
        edgecolors="#444444",
        linewidths=0.7,
        zorder=6,
    )
    return visited


def _legend_handles(inp: RenderInputs, colors, same, taken, visited) -> list:
    names = inp.seg.clip_names
    n_clips = len(names)
    handles = [
        Line2D([], [], color=colors[k], lw=2, marker="o", ms=5, label=names[k])
        for k in range(min(n_clips, 12))
    ]
    if n_clips > 12:
        handles.append(Line2D([], [], color="none", label=f"… {n_clips - 12} more clips"))
    n_in, n_x = int(same.sum()), int((~same).sum())
    dot = dict(color="none", marker="o", mfc="none", mec="black", ms=6)
    cross = dict(color="none", marker="X", mfc="#bbbbbb", mec="#444444", ms=8)
    return handles + [
        Line2D(
            [],
            [],
            color="#333333",
            lw=1,
            label=f"transition within a clip ({n_in}); above: forward, below: back",
        ),
        Line2D([], [], color="#6a3d9a", lw=1, label=f"transition across clips ({n_x})"),
        Line2D(
            [],
            [],
            color="black",
            lw=1.5,
            # the walk's count (as path.tsv and the logs say it), then the distinct edges drawn
            label=f"transitions taken by the walk ({int(inp.path.transition[1:].sum())}; "
            f"{taken.shape[0]} distinct)",
        ),
        Line2D([], [], **dot, label=f"node visited by the walk ({visited.size})"),
        Line2D([], [], **cross, label=f"removed: not in largest SCC ({inp.removed.size})"),
    ]
