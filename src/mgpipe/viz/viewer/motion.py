"""What the viewer shows, read from the stage outputs: the motion (through FK) and its walk."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...graph.segments import read_segments
from ...io.amc import parse_amc
from ...motion.kinematics import motion_positions
from ..render import read_path_table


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
    table = read_path_table(path, seg, pos.shape[0])
    index = {c: k for k, c in enumerate(seg.clip_names)}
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
