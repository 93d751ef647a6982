"""The root-motion term of the transition cost: its value, what it changes, sparse exactness."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
from conftest import real_sets
from scipy.spatial.transform import Rotation
from test_distance import POSE_ONLY, segments_of, smooth_channels
from test_sparse import check_sparse_is_dense

from mgpipe.cli.main import main
from mgpipe.core.errors import InputError
from mgpipe.graph.distance import compute_distances
from mgpipe.graph.distances_file import open_distances
from mgpipe.graph.metrics import METRICS
from mgpipe.graph.metrics.root_motion import parse_root_motion
from mgpipe.graph.sparse import write_sparse
from mgpipe.motion.rotations import root_facing

STRONG = {"horizontal": 30.0, "vertical": 20.0, "turn": 15.0}  # well above the defaults' share


def naive_features(seg, frames: np.ndarray) -> np.ndarray:
    """(4,) horizontal (2), vertical, turn of one window, frame by frame from the definitions."""
    mpu, dt = seg.meters_per_unit, (len(frames) - 1) / seg.fps
    c = seg.rig.axes[0]
    th = [
        float(root_facing(c @ Rotation.from_quat(seg.local_rotations[f, 0]).as_matrix() @ c.T))
        for f in frames
    ]
    p0, p1 = seg.positions[frames[0], 0], seg.positions[frames[-1], 0]
    v = (p1 - p0) * mpu / dt
    cos, sin = np.cos(th[0]), np.sin(th[0])
    turn = sum(np.angle(np.exp(1j * (b - a))) for a, b in zip(th[:-1], th[1:])) / dt
    return np.array([cos * v[0] - sin * v[2], sin * v[0] + cos * v[2], v[1], turn])


def naive_terms(seg, i: int, j: int) -> np.ndarray:
    """(3,) |Δhorizontal|, |Δvertical|, |Δturn| of end window i against start window j."""
    nb = seg.blend
    a = naive_features(seg, np.arange(seg.seg_row_stop[i] - nb, seg.seg_row_stop[i]))
    b = naive_features(seg, np.arange(seg.seg_row_start[j], seg.seg_row_start[j] + nb))
    return np.array([np.hypot(*(a[:2] - b[:2])), abs(a[2] - b[2]), abs(a[3] - b[3])])


@pytest.fixture(scope="module")
def clips(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("root_motion")
    chans = [smooth_channels(300, seed) for seed in (31, 32, 33)]
    return tmp, segments_of(tmp, chans, length=12, blend=5, name="rm")


@pytest.mark.parametrize("metric", tuple(METRICS))
def test_term_is_the_naive_feature_difference(clips, metric):
    """joint_angle adds Σ w·|Δf|, pointcloud Σ (w·|Δf|)², on top of the unchanged pose term."""
    _, seg = clips
    off = compute_distances(seg, metric, root_motion=POSE_ONLY).distances
    on = compute_distances(seg, metric, root_motion=STRONG).distances
    w = np.array([STRONG["horizontal"], STRONG["vertical"], STRONG["turn"]])
    for i, j in [(0, 5), (3, 3), (7, 20), (20, 1), (11, 12)]:
        t = naive_terms(seg, i, j) * w
        want = t.sum() if metric == "joint_angle" else (t**2).sum()
        assert on[i, j] - off[i, j] == pytest.approx(want, rel=1e-7, abs=1e-10)
    assert (on - off).max() > 0.5 * on.max() if metric == "joint_angle" else (on > off).any()


def test_defaults_are_on_and_recorded(clips, tmp_path, capsys):
    _, seg = clips
    off = compute_distances(seg, "joint_angle", root_motion=POSE_ONLY).distances
    default = compute_distances(seg, "joint_angle").distances
    assert (default > off + 1e-9).mean() > 0.9  # the default weights are not zero
    out = tmp_path / "d.h5"
    assert main(["distances", str(seg.path), "-o", str(out), "--root-motion", "turn=0"]) == 0
    with h5py.File(out, "r") as h5:
        assert h5.attrs["root_motion"] == "feet=0,horizontal=10,turn=0,vertical=10"
        assert "m/s" in h5.attrs["root_motion_units"]
    capsys.readouterr()


@pytest.mark.parametrize("metric", tuple(METRICS))
def test_standing_window_prefers_standing_to_walking(tmp_path, metric):
    """A straight walk and its poses played on a root that stays put (two copies, 1° and 4° off
    the walk's joint angles): joint_angle without the term takes every standing window's
    cheapest start window from the walk (closest pose), with it from the other standing clip
    (same root motion). pointcloud sees part of the root's motion in the cloud already."""
    walk = smooth_channels(240, 7)
    walk[:, 4] = 30.0  # facing fixed, ground motion along it: no turn
    walk[:, 0] = np.arange(240) * 0.3 * np.cos(np.radians(30.0))
    walk[:, 2] = -np.arange(240) * 0.3 * np.sin(np.radians(30.0))
    stand1, stand2 = walk.copy(), walk.copy()
    for s, off in ((stand1, 1.0), (stand2, 4.0)):
        s[:, [0, 2]] = walk[0, [0, 2]]  # no ground motion
        s[:, 6:] += off
    seg = segments_of(tmp_path, [walk, stand1, stand2], length=12, blend=5, name="stand")
    clip = seg.seg_clip
    rows, walk_or_s2 = np.flatnonzero(clip == 1), np.flatnonzero(clip != 1)
    cases = ((POSE_ONLY, 0), (None, 2)) if metric == "joint_angle" else ((None, 2),)
    for root, want in cases:
        d = compute_distances(seg, metric, root_motion=root).distances
        best = walk_or_s2[np.argmin(d[np.ix_(rows, walk_or_s2)], axis=1)]
        assert (clip[best] == want).all(), (root, np.bincount(clip[best], minlength=3))


@pytest.mark.parametrize("metric", tuple(METRICS))
def test_sparse_equals_dense_with_the_term(clips, metric):
    """The bound stays exact: the same pairs under the radius and the same distances."""
    tmp, seg = clips
    dense = compute_distances(seg, metric, root_motion=STRONG).distances
    out = tmp / f"sparse_{metric}.h5"
    write_sparse(out, seg, metric, keep_quantile=0.05, pivots=6, root_motion=STRONG)
    with open_distances(out) as df:
        sp = df.distances
        want = np.argwhere(dense <= sp.radius)
        np.testing.assert_array_equal(np.stack([sp.rows(), sp.indices], axis=1), want)
        np.testing.assert_allclose(sp.data, dense[sp.rows(), sp.indices], rtol=1e-12, atol=1e-12)
    pose = compute_distances(seg, metric, root_motion=POSE_ONLY).distances
    moved = set(map(tuple, np.argwhere(pose <= np.quantile(pose, 0.05))))
    assert moved != set(map(tuple, want))  # the term changed which pairs are kept


@pytest.mark.slow
@pytest.mark.parametrize("metric", tuple(METRICS))
@pytest.mark.parametrize("name", real_sets())
def test_real_datasets_sparse_graph_with_a_strong_term(
    name, metric, real_segments, tmp_path, request
):
    """Every real set, the term well above its default share: the sparse stage's own radius
    still gives the dense graph (the default weights: tests/test_sparse.py)."""
    if (name, metric) == ("cmu_multi_subject/49", "joint_angle"):
        request.applymarker(
            pytest.mark.xfail(
                strict=True,
                reason="known miss: the same edges and weights, but one of 91,182 edge "
                "distances 2.50936781 vs the dense 2.50936782 (5.9e-9 apart, 2.3e-9 relative; "
                "arccos near 1 amplifies the per-block-shape rounding) against same_graph's 1e-9",
            )
        )
    check_sparse_is_dense(real_segments(name), tmp_path, metric, root_motion=STRONG)


def test_parse_and_errors(clips):
    _, seg = clips
    assert parse_root_motion("horizontal=4, turn=0") == {"horizontal": 4.0, "turn": 0.0}
    assert parse_root_motion(None) == {}
    for bad in ("speed=1", "turn", "turn=-1", "turn=nan"):
        with pytest.raises(InputError, match="root_motion"):
            parse_root_motion(bad)
    with pytest.raises(InputError, match="lfoot"):  # tiny.asf has no feet
        compute_distances(seg, "joint_angle", root_motion={"feet": 1})
