"""The turning figure's table, measured from positions alone, is the planner's table."""

from __future__ import annotations

import numpy as np

from mgpipe.graph.segments import write_segments
from mgpipe.motion.blend import root_global
from mgpipe.motion.rotations import root_facing
from mgpipe.synth.turning import turning_table
from mgpipe.viz.render.figures.turning import data_turning, hip_joints


def test_the_figure_shows_the_table_the_planner_reads(walk_clips, tmp_path):
    seg = write_segments(tmp_path / "s.h5", walk_clips, 30, 10)
    off = seg.clip_offset
    spans = list(zip(off[:-1].tolist(), off[1:].tolist()))
    xz = seg.root_translation[:, [0, 2]] * seg.meters_per_unit
    face = root_facing(root_global(seg.local_rotations[:, 0], seg.rig.axes[0]))
    planner = turning_table([xz[a:b] for a, b in spans], [face[a:b] for a, b in spans], seg.fps)
    shown = data_turning(seg)
    # the travel direction comes from the root's track: the same numbers
    np.testing.assert_allclose(shown.left, planner.left, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(shown.right, planner.right, rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(shown.seconds, planner.seconds)
    # the facing from the hips: rigid in the root's frame, so within a degree per second
    ok = np.isfinite(planner.facing)
    assert ok.sum() >= 5
    assert np.array_equal(np.isfinite(shown.facing), ok)
    assert np.abs(np.degrees(shown.facing[ok] - planner.facing[ok])).max() < 1.0


def test_hips_are_the_roots_children_towards_the_feet():
    names = ["root", "lhip", "lknee", "lfoot", "rhip", "rfoot", "spine"]
    parents = np.array([-1, 0, 1, 2, 0, 4, 0])
    assert hip_joints(names, parents, ("lfoot", "rfoot")) == (1, 4)
    assert hip_joints(names, parents, None) is None
    assert hip_joints(names, parents, ("lfoot", "nofoot")) is None
