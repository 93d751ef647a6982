"""``transitions.png``: are the seams smooth? Joint acceleration and root speed over output time,
each blend window's peak against the band of what the captured clips themselves do."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import numpy as np
from matplotlib.collections import PolyCollection
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from ....evaluate.metrics import max_joint_acceleration, mean_joint_acceleration, root_speed
from ....graph.segments import Segments
from ..canvas import FIGSIZE, new_figure, save_figure
from ..inputs import RenderInputs, transition_windows

#: A per-frame series of a motion: ``fn(positions (F,J,3), fps, meters_per_unit) -> (F,)``.
Series = Callable[[np.ndarray, float, float], np.ndarray]
SERIES: list[tuple[Series, str, str]] = [
    (mean_joint_acceleration, "mean joint acceleration", "m/s²"),
    (max_joint_acceleration, "largest joint acceleration", "m/s²"),
    (root_speed, "root horizontal speed", "m/s"),
]


def source_values(seg: Segments, fn: Series) -> np.ndarray:
    """``fn`` applied to each source clip separately (no difference across a clip boundary),
    concatenated, NaNs dropped."""
    vals = [
        fn(seg.positions[first:stop], seg.fps, seg.meters_per_unit)
        for first, stop in zip(seg.clip_offset[:-1], seg.clip_offset[1:])
    ]
    v = np.concatenate(vals)
    return v[np.isfinite(v)]


def seam_peaks(values: np.ndarray, windows: np.ndarray, pad: int = 2) -> np.ndarray:
    """(T,) largest value in each blend window (± ``pad`` frames, where a bad seam's spike
    lands)."""
    if windows.size == 0:
        return np.zeros(0)
    v = np.where(np.isfinite(values), values, -np.inf)
    lo = np.clip(windows[:, 0] - pad, 0, len(v) - 1)
    hi = np.clip(windows[:, 1] + pad, lo + 1, len(v))
    width = int((hi - lo).max())
    idx = np.minimum(lo[:, None] + np.arange(width)[None], (hi - 1)[:, None])
    return v[idx].max(axis=1)


def spans(ax, ranges: np.ndarray, **kw) -> None:
    """Full-height vertical bands over x ranges (R, 2), as one collection (thousands stay fast)."""
    if ranges.size == 0:
        return
    x0, x1 = ranges[:, 0], ranges[:, 1]
    zero, one = np.zeros_like(x0), np.ones_like(x0)
    verts = np.stack(
        [
            np.stack([x0, zero], 1),
            np.stack([x1, zero], 1),
            np.stack([x1, one], 1),
            np.stack([x0, one], 1),
        ],
        axis=1,
    )
    ax.add_collection(PolyCollection(verts, transform=ax.get_xaxis_transform(), linewidths=0, **kw))


def plot_transitions(inp: RenderInputs, out: str | os.PathLike) -> Path:
    """Joint acceleration and root speed over output time against the source clips' band.

    Each blend window is shaded and its peak drawn as a dot, so a seam that leaves the band of
    what the captured clips themselves do stands out as a dot above the green band.
    """
    n_frames = inp.positions.shape[0]
    t = np.arange(n_frames) / inp.fps
    win = transition_windows(inp)
    fig = new_figure(FIGSIZE["transitions"])
    axes = fig.subplots(len(SERIES), 1, sharex=True, height_ratios=[1.4, 1, 1])
    worst = ""
    for ax, (fn, label, unit) in zip(axes, SERIES):
        peaks, p999 = _series_panel(ax, inp, fn, label, unit, t, win)
        if ax is axes[0] and win.size:
            k = int(np.argmax(peaks))
            worst = (
                f"worst seam at {win[k, 0] / inp.fps:.2f} s: {peaks[k]:.3g} {unit} "
                f"(source clips' 99.9th percentile {p999:.3g} {unit})"
            )
    axes[-1].set_xlabel("output time (s)")
    axes[-1].set_xlim(0, t[-1] if t.size > 1 else 1)
    fig.legend(
        handles=_legend_handles(win.shape[0]),
        loc="outside lower center",
        ncol=4,
        fontsize=9,
        frameon=False,
    )
    fig.suptitle(
        f"Seams in the synthesized motion — dataset {inp.dataset}\n{worst or 'no transitions'}",
        fontsize=11,
    )
    return save_figure(fig, out)


def _series_panel(ax, inp, fn: Series, label: str, unit: str, t, win) -> tuple[np.ndarray, float]:
    """One series over time with the sources' 99th/99.9th percentile bands and max, blend windows
    shaded, window peaks as dots (red above the 99.9th); returns (peaks, the 99.9th)."""
    y = fn(inp.positions, inp.fps, inp.mpu)
    src = source_values(inp.seg, fn)
    p99, p999, mx = (float(v) for v in (*np.percentile(src, [99, 99.9]), src.max()))
    top = 1.1 * max(float(np.nanmax(y)), p999)
    peaks = seam_peaks(y, win)
    bad = peaks > p999
    ax.axhspan(
        0,
        p99,
        color="#2ca02c",
        alpha=0.22,
        lw=0,
        label=f"source clips up to their 99th percentile ({p99:.3g} {unit})",
    )
    ax.axhspan(
        p99,
        p999,
        color="#2ca02c",
        alpha=0.09,
        lw=0,
        label=f"… up to their 99.9th percentile ({p999:.3g} {unit});\n"
        f"   seams above it: {int(bad.sum())} of {win.shape[0]}",
    )
    mx_label = f"source clips' max ({mx:.3g} {unit})" + ("" if mx <= top else ", off the top")
    ax.axhline(mx, color="#2ca02c", ls="--", lw=1.0, label=mx_label)
    spans(ax, win / inp.fps, color="#ff7f0e", alpha=0.25)
    ax.plot(t, y, color="#1f4e79", lw=0.7)
    if win.size:
        start = win[:, 0] / inp.fps
        ax.plot(start[~bad], peaks[~bad], "o", color="#ff7f0e", mec="black", mew=0.4, ms=4)
        ax.plot(start[bad], peaks[bad], "o", color="#d62728", mec="black", mew=0.4, ms=6)
    ax.set_ylabel(f"{label}\n({unit})")
    ax.set_ylim(0, top)
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), framealpha=0.9)
    return peaks, p999


def _legend_handles(n_transitions: int) -> list:
    dot = dict(color="none", marker="o", mec="black")
    return [
        Line2D([], [], color="#1f4e79", lw=1, label="synthesized motion"),
        Patch(color="#ff7f0e", alpha=0.4, label=f"blend window ({n_transitions} transitions)"),
        Line2D([], [], **dot, mfc="#ff7f0e", label="seam peak, within band"),
        Line2D(
            [], [], **dot, mfc="#d62728", ms=7, label="seam peak above the source 99.9th percentile"
        ),
    ]
