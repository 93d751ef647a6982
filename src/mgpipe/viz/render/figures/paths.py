"""Top views: where the synthesized motion goes (``trajectory.png``) and where each source clip
walks (``clips.png``)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from matplotlib.lines import Line2D

from ....core.words import plural
from ....evaluate.metrics import root_speed
from ....synth.ground_path import track
from ..canvas import FIGSIZE, clip_colors, colored_path, new_figure, save_figure, top_axes, top_view
from ..inputs import RenderInputs, output_clip_index, transition_windows


def plot_trajectory(inp: RenderInputs, out: str | os.PathLike) -> Path:
    """Top view of the synthesized root path, coloured by source clip, with its seams."""
    x, z = top_view(inp.positions[:, 0], inp.mpu)
    clip_index = output_clip_index(inp)
    colors = clip_colors(len(inp.seg.clip_names))
    fig = new_figure(FIGSIZE["trajectory"])
    ax = fig.subplots()
    if inp.target is not None:  # the path to follow, under the motion
        tx, tz = inp.target.points.T
        ax.plot(tx, tz, color="0.78", lw=9, solid_capstyle="round", zorder=1)
        ax.plot(tx, tz, color="0.45", lw=0.8, ls="--", zorder=1.5, label="path to follow")
    colored_path(ax, x, z, clip_index, colors, 2.0)
    win = transition_windows(inp)
    if win.size:
        ax.scatter(
            x[win[:, 0]],
            z[win[:, 0]],
            s=22,
            marker="o",
            facecolors="none",
            edgecolors="black",
            linewidths=0.8,
            zorder=3,
            label=f"transition ({win.shape[0]})",
        )
    ax.plot(x[0], z[0], "o", color="#2ca02c", ms=10, mec="black", zorder=4, label="start")
    ax.plot(x[-1], z[-1], "s", color="#d62728", ms=10, mec="black", zorder=4, label="end")
    ax.annotate("start", (x[0], z[0]), xytext=(8, 8), textcoords="offset points", weight="bold")
    ax.annotate("end", (x[-1], z[-1]), xytext=(8, -14), textcoords="offset points", weight="bold")
    used = np.unique(clip_index)
    handles = [
        Line2D([], [], color=colors[k], lw=3, label=inp.seg.clip_names[k]) for k in used[:12]
    ]
    if used.size > 12:
        handles.append(Line2D([], [], color="none", label=f"… {used.size - 12} more clips"))
    marks, _ = ax.get_legend_handles_labels()
    ax.legend(handles=handles + marks, fontsize=8, loc="best", framealpha=0.85)
    top_axes(ax)
    duration = inp.positions.shape[0] / inp.fps
    walked = float(np.nansum(root_speed(inp.positions, inp.fps, inp.mpu)) / inp.fps)
    follows = ""
    if inp.target is not None:
        _, dev = track(inp.target, np.stack([x, z], axis=1))
        follows = f"; off the path: mean {dev.mean():.2f} m, max {dev.max():.2f} m"
    ax.set_title(
        f"Synthesized root path — dataset {inp.dataset}\n{duration:.1f} s, {walked:.1f} m walked, "
        f"colour = source clip{follows}",
        fontsize=11,
    )
    return save_figure(fig, out)


def plot_clips(inp: RenderInputs, out: str | os.PathLike) -> Path:
    """Top view of every source clip's root path, where each one walks."""
    seg = inp.seg
    colors = clip_colors(len(seg.clip_names))
    fig = new_figure(FIGSIZE["clips"])
    ax = fig.subplots()
    for k, (first, stop) in enumerate(zip(seg.clip_offset[:-1], seg.clip_offset[1:])):
        x, z = top_view(seg.positions[first:stop, 0], inp.mpu)
        duration = (stop - first) / seg.fps
        ax.plot(
            x,
            z,
            color=colors[k],
            lw=1.2,
            label=f"{seg.clip_names[k]} ({duration:.0f} s)" if k < 12 else None,
        )
        ax.plot(x[0], z[0], "o", color=colors[k], mec="black", ms=6)
        ax.plot(x[-1], z[-1], "s", color=colors[k], mec="black", ms=6)
    handles, _ = ax.get_legend_handles_labels()
    handles += [
        Line2D([], [], color="none", marker="o", mfc="white", mec="black", label="clip start"),
        Line2D([], [], color="none", marker="s", mfc="white", mec="black", label="clip end"),
    ]
    if len(seg.clip_names) > 12:
        handles.append(
            Line2D([], [], color="none", label=f"… {len(seg.clip_names) - 12} more clips")
        )
    ax.legend(handles=handles, fontsize=8, loc="best", framealpha=0.85)
    top_axes(ax)
    ax.set_title(
        f"Source clips' root paths — dataset {inp.dataset}\n{plural(len(seg.clip_names), 'clip')}, "
        f"{seg.positions.shape[0] / seg.fps:.0f} s in all",
        fontsize=11,
    )
    return save_figure(fig, out)
