"""``distances.png``: is the threshold sensible? The matrix with the cells under t, and the
histogram of all distances with t."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..canvas import FIGSIZE, new_figure, save_figure
from ..inputs import RenderInputs


def plot_distances(inp: RenderInputs, out: str | os.PathLike) -> Path:
    """Heatmap of d_ij (clip blocks marked, cells under t in red) and the histogram with t."""
    d = inp.distances
    vals = inp.distance_values
    if vals is None:
        vals = d[~np.eye(d.shape[0], dtype=bool) & np.isfinite(d)]
    units = {"deg": "mean ° per joint per frame"}.get(
        inp.distance_units, inp.distance_units or "distance"
    )
    fig = new_figure(FIGSIZE["distances"])
    ax, axh = fig.subplots(1, 2, width_ratios=[1.25, 1])
    _heatmap(fig, ax, inp, vals, units)
    _histogram(axh, vals, inp.threshold, units)
    fig.suptitle(f"Distance matrix — dataset {inp.dataset}", fontsize=12, weight="bold")
    return save_figure(fig, out)


def _heatmap(fig, ax, inp: RenderInputs, vals: np.ndarray, units: str) -> None:
    """The matrix in clip order, cells below t in red, clip boundaries in orange."""
    d, t, seg = inp.distances, inp.threshold, inp.seg
    n = seg.n
    vmin, vmax = np.percentile(vals, [1, 99]) if vals.size else (0.0, 1.0)
    im = ax.imshow(
        d,
        cmap="bone",
        vmin=float(vmin),
        vmax=float(vmax),
        interpolation="antialiased",
        origin="upper",
        extent=(-0.5, n - 0.5, n - 0.5, -0.5),
    )
    idx = inp.distance_rows if inp.distance_rows is not None else np.arange(n)
    rows, cols = np.nonzero((d < t) & (idx[:, None] != idx[None, :]))
    ax.scatter(idx[cols], idx[rows], s=0.8, marker="s", c="#ff2020", linewidths=0)
    bounds = np.searchsorted(seg.seg_clip, np.arange(len(seg.clip_names) + 1))
    for b in bounds[1:-1]:
        ax.axhline(b - 0.5, color="#ffb000", lw=1.0)
        ax.axvline(b - 0.5, color="#ffb000", lw=1.0)
    centers = (bounds[:-1] + bounds[1:]) / 2 - 0.5
    if len(seg.clip_names) <= 12:
        names = seg.clip_names
        ax.set_xticks(centers, names, rotation=20, ha="right", fontsize=8)
        ax.set_yticks(centers, names, fontsize=8)
    ax.set_xlabel("to segment j (its first Nb frames), ordered by clip")
    ax.set_ylabel("from segment i (its last Nb frames)")
    colorbar = fig.colorbar(im, ax=ax, shrink=0.85, extend="both")
    colorbar.set_label(f"d_ij ({units})")
    every = "" if idx.size == n else f" (every {int(idx[1] - idx[0])}th shown)"
    ax.set_title(
        f"{n} segments{every} (L={seg.length}, Nb={seg.blend}), metric {inp.metric}; "
        f"red: d < t ({rows.size} pairs),\norange lines: clip boundaries",
        fontsize=10,
    )


def _histogram(axh, vals: np.ndarray, t: float, units: str) -> None:
    """Off-diagonal distances on a log count scale, the bars below t in red, t annotated."""
    hi = float(vals.max()) if vals.size else 1.0
    bins = np.linspace(0.0, max(hi, t * 1.5), 90)
    counts, edges = np.histogram(vals, bins=bins)
    below = edges[:-1] < t
    axh.bar(
        edges[:-1],
        counts,
        width=np.diff(edges),
        align="edge",
        color=np.where(below, "#d62728", "#7f7f7f"),
        linewidth=0,
    )
    frac = float((vals < t).mean()) if vals.size else 0.0
    axh.axvline(t, color="#d62728", lw=1.5, ls="--")
    axh.annotate(
        f"t = {t:.3g}\n{frac:.2%} of pairs below",
        xy=(t, 1),
        xycoords=("data", "axes fraction"),
        xytext=(6, -6),
        textcoords="offset points",
        va="top",
        color="#d62728",
        fontsize=9,
        bbox=dict(boxstyle="round,pad=0.3", fc="white", ec="#d62728", alpha=0.9),
    )
    axh.set_yscale("log")
    axh.set_xlabel(f"d_ij, i ≠ j ({units})")
    axh.set_ylabel("segment pairs (log scale)")
    axh.set_title("Distribution of distances; red: below threshold t", fontsize=10)
