"""``turning.png``: what the data can turn. The turning rate the source clips offer at each
walking speed (``mgpipe.synth.turning``, the table the path planner reads), so a user sees before
steering or drawing a path which corners the graph can take at pace and which it must slow for.

The table is measured from the stored joint positions (render reads no rotations): the root's
ground track gives the travel direction's rate exactly as the planner measures it; the facing is
the horizontal normal of the line between the two hip joints (the children of the root on the
way to each foot), which is rigid in the root's frame, so its turning rate is the root's."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ....graph.segments import Segments
from ....synth.turning import BIN_MPS, TurningTable, turning_table
from ..canvas import FIGSIZE, new_figure, save_figure
from ..inputs import RenderInputs


def hip_joints(
    names: list[str], parents: np.ndarray, feet: tuple[str, str] | None
) -> tuple[int, int] | None:
    """(left, right) the root's children on the chain to each foot bone, or None."""
    if feet is None or not set(feet) <= set(names):
        return None
    out = []
    for foot in feet:
        j = names.index(foot)
        while j >= 0 and int(parents[j]) > 0:
            j = int(parents[j])
        if j <= 0:
            return None
        out.append(j)
    return (out[0], out[1]) if out[0] != out[1] else None


def data_turning(seg: Segments) -> TurningTable:
    """The sources' turning table from their positions (see the module's note)."""
    pos = seg.positions
    off = seg.clip_offset
    xz = pos[:, 0][:, [0, 2]] * seg.meters_per_unit
    hips = hip_joints(list(seg.joint_names), seg.parents, seg.rig.feet)
    tracks = [xz[int(a) : int(b)] for a, b in zip(off[:-1], off[1:])]
    if hips is None:
        return turning_table(tracks, None, seg.fps)
    across = pos[:, hips[0]] - pos[:, hips[1]]  # left hip − right hip: the facing's left
    face = np.arctan2(-across[:, 2], across[:, 0])  # the facing angle up to a constant
    faces = [np.unwrap(face[int(a) : int(b)]) for a, b in zip(off[:-1], off[1:])]
    return turning_table(tracks, faces, seg.fps)


def plot_turning(inp: RenderInputs, out: str | os.PathLike) -> Path:
    """Left, right and on-the-spot turning rate per speed bin, with the seconds of data behind
    each bin and the sources' median speed."""
    table = data_turning(inp.seg)
    fig = new_figure(FIGSIZE["turning"])
    ax = fig.subplots()
    x = table.centre
    for rates, label, style in (
        (table.left, "turning left (travel direction)", dict(color="tab:blue", marker="o")),
        (table.right, "turning right (travel direction)", dict(color="tab:red", marker="o")),
        (table.facing, "facing, either side (turning on the spot)", dict(color="0.4", ls="--")),
    ):
        ax.plot(x, np.degrees(rates), label=label, **style)
    if np.isfinite(table.median_speed):
        ax.axvline(table.median_speed, color="0.6", lw=1)
        ax.text(
            table.median_speed,
            0.98,
            " sources' median speed",
            transform=ax.get_xaxis_transform(),
            va="top",
            fontsize=8,
            color="0.4",
        )
    ax.set_xlabel(f"root speed (m/s, bins of {BIN_MPS:g})")
    ax.set_ylabel("available turning rate (°/s, 95th percentile)")
    ax.set_ylim(bottom=0)
    ax.set_title(f"What the clips of {inp.dataset} can turn at each speed")
    ax.legend(loc="upper right", fontsize=8, bbox_to_anchor=(1.0, 0.9))
    twin = ax.twinx()
    twin.bar(x, table.seconds, width=0.8 * BIN_MPS, color="0.85", zorder=0)
    twin.set_ylabel("seconds of source motion in the bin", color="0.5")
    ax.set_zorder(twin.get_zorder() + 1)
    ax.patch.set_visible(False)
    return save_figure(fig, out)
