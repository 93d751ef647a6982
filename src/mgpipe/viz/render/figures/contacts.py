"""``contacts.png``: do planted feet stay planted? The contact timeline of the synthesized motion
beside a source clip's: per foot, heel and toe, the frames the shared labels
(``mgpipe.motion.contacts``) call planted, coloured by how fast the point moves there."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from matplotlib.collections import PolyCollection
from matplotlib.colors import Normalize

from ....motion.contacts import contact_points, walk_contacts
from ..canvas import FIGSIZE, new_figure, save_figure
from ..inputs import RenderInputs, output_clip_index, transition_windows

ROWS = ("left heel", "left toe", "right heel", "right toe")
SPEED_MAX = 0.3  # m/s at the top of the colour scale
SECONDS = 10.0  # time shown in each panel


def planted_speed(positions: np.ndarray, idx: np.ndarray, fps: float, mpu: float) -> np.ndarray:
    """(F, 4) horizontal speed (m/s, central differences) of the heel and toe points."""
    p = positions[:, idx.reshape(-1)] * mpu
    v = np.gradient(p, axis=0) * fps if len(p) > 1 else np.zeros_like(p)
    return np.hypot(v[..., 0], v[..., 2])


def output_labels(inp: RenderInputs) -> np.ndarray:
    """(F, 2, 2) labels of the synthesized motion, carried from its segments (what cleanup
    pins: a blended frame is planted where both sides are)."""
    seg, table = inp.seg, inp.path
    return walk_contacts(
        seg.contacts,
        seg.seg_row_start[table.node],
        seg.seg_row_stop[table.node],
        table.output_start,
        inp.positions.shape[0],
        seg.fps,
    )


def plot_contacts(inp: RenderInputs, out: str | os.PathLike) -> Path:
    """Two timelines over the first ``SECONDS``: the output and its most used source clip."""
    seg = inp.seg
    fig = new_figure(FIGSIZE["contacts"])
    axes = fig.subplots(2, 1)
    idx = contact_points(seg.joint_names, seg.parents, seg.rig.feet)
    if idx is None or seg.contacts is None:
        for ax in axes:
            ax.text(0.5, 0.5, "no lfoot/rfoot in this skeleton: no contacts", ha="center")
            ax.set_axis_off()
        return save_figure(fig, out)
    norm = Normalize(0.0, SPEED_MAX)
    lab = output_labels(inp).reshape(-1, 4)
    speed = planted_speed(inp.positions, idx, inp.fps, inp.mpu)
    out_mean = float(speed[lab].mean()) if lab.any() else 0.0
    clip = int(np.bincount(output_clip_index(inp)).argmax())
    a, b = int(seg.clip_offset[clip]), int(seg.clip_offset[clip + 1])
    src_lab = seg.contacts[a:b].reshape(-1, 4)
    src_speed = planted_speed(seg.positions[a:b], idx, inp.fps, inp.mpu)
    src_mean = float(src_speed[src_lab].mean()) if src_lab.any() else 0.0
    win = transition_windows(inp)
    mappable = _timeline(
        axes[0],
        lab,
        speed,
        inp.fps,
        norm,
        win,
        f"synthesized motion: planted points move {out_mean:.3f} m/s on average "
        f"(blend windows shaded)",
    )
    _timeline(
        axes[1],
        src_lab,
        src_speed,
        inp.fps,
        norm,
        np.zeros((0, 2), np.int64),
        f"source clip {seg.clip_names[clip]} (the most used): {src_mean:.3f} m/s",
    )
    axes[1].set_xlabel("time (s)")
    fig.colorbar(mappable, ax=axes, label="horizontal speed of the planted point (m/s)", shrink=0.8)
    fig.suptitle(f"Foot contacts — dataset {inp.dataset}", fontsize=11)
    return save_figure(fig, out)


def _timeline(ax, lab, speed, fps, norm, windows, title):
    """Planted runs as bars (one row per point), coloured per frame by the point's speed."""
    n = min(len(lab), int(round(SECONDS * fps)))
    for x0, x1 in windows[windows[:, 0] < n]:
        ax.axvspan(x0 / fps, min(x1, n) / fps, color="0.85", lw=0, zorder=0)
    rows, frames = np.nonzero(lab[:n].T)
    t0 = frames / fps
    verts = np.stack(
        [
            np.stack([t0, rows - 0.35], 1),
            np.stack([t0 + 1 / fps, rows - 0.35], 1),
            np.stack([t0 + 1 / fps, rows + 0.35], 1),
            np.stack([t0, rows + 0.35], 1),
        ],
        axis=1,
    )
    coll = PolyCollection(verts, cmap="RdYlGn_r", norm=norm, linewidths=0)
    coll.set_array(speed[frames, rows])
    ax.add_collection(coll)
    ax.set_xlim(0, n / fps)
    ax.set_ylim(3.6, -0.6)
    ax.set_yticks(range(4), ROWS)
    ax.set_title(title, fontsize=10, loc="left")
    return coll
