"""Distances between segments: invariances, exact zeros, a hand-computed case, blocks, errors."""

from __future__ import annotations

import copy
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import FIXTURES, WALK, dataset_file
from scipy.spatial.transform import Rotation

from mgpipe.cli.main import main
from mgpipe.core.errors import InputError
from mgpipe.graph.distance import compute_distances, parse_weights
from mgpipe.graph.distances_file import open_distances
from mgpipe.graph.metrics import DEFAULT_METRIC, METRICS
from mgpipe.graph.metrics.joint_angle import root_tilt
from mgpipe.graph.metrics.pointcloud import PointCloud
from mgpipe.graph.segments import read_segments, write_segments
from mgpipe.io.amc import parse_amc
from mgpipe.io.asf import parse_asf
from mgpipe.io.store import convert, write_clip

POSE_ONLY = {"horizontal": 0, "vertical": 0, "turn": 0, "feet": 0}  # the root-motion term off

# tiny.asf: root (6 dofs), hip (no dofs), thigh (rx ry rz), shin (rx rz) → 3 bones with dofs.
TINY_COLS = [
    "root.tx",
    "root.ty",
    "root.tz",
    "root.rx",
    "root.ry",
    "root.rz",
    "thigh.rx",
    "thigh.ry",
    "thigh.rz",
    "shin.rx",
    "shin.rz",
]


def tiny_motion(channels: np.ndarray):
    """A Motion on tiny.asf with the given (F, 11) channels (columns TINY_COLS, degrees)."""
    skel = parse_asf(FIXTURES / "tiny.asf")
    m = parse_amc(FIXTURES / "tiny.amc", skel)
    assert [f"{b}.{d}" for b, d in zip(m.channel_bones, m.channel_dofs)] == TINY_COLS
    m = copy.deepcopy(m)
    m.channels = np.asarray(channels, dtype=float)
    m.frame_numbers = np.arange(1, len(channels) + 1)
    return skel, m


def make_clip(path: Path, channels: np.ndarray, name: str) -> Path:
    skel, m = tiny_motion(channels)
    write_clip(
        path, skel, m, fps=120, name=name, source_sha256=f"{name}-{hash(channels.tobytes())}"
    )
    return path


def smooth_channels(n: int, seed: int) -> np.ndarray:
    """A plausible random motion: smooth joint curves, walking root with changing heading."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 30.0
    ch = np.zeros((n, len(TINY_COLS)))
    heading = np.cumsum(rng.normal(0, 0.02, n))
    ch[:, 0] = np.cumsum(np.cos(heading)) * 0.3
    ch[:, 1] = 17 + 0.3 * np.sin(4 * t)
    ch[:, 2] = np.cumsum(np.sin(heading)) * 0.3
    for k in range(3, len(TINY_COLS)):
        a, f, p = rng.uniform(5, 40), rng.uniform(0.5, 3), rng.uniform(0, 6)
        ch[:, k] = a * np.sin(f * t + p) + rng.uniform(-20, 20)
    ch[:, 4] += np.degrees(heading) + 700.0  # root yaw, running past 360°
    return ch


def transform_ground(ch: np.ndarray, yaw_deg: float, shift_xz: tuple[float, float]) -> np.ndarray:
    """The same motion rotated about vertical Y and moved on the ground (root channels only)."""
    out = ch.copy()
    ry = Rotation.from_euler("y", yaw_deg, degrees=True)
    g = Rotation.from_euler("xyz", ch[:, 3:6], degrees=True)  # M = Rz·Ry·Rx
    out[:, 3:6] = (ry * g).as_euler("xyz", degrees=True)
    out[:, 0:3] = ry.apply(ch[:, 0:3])
    out[:, 0] += shift_xz[0]
    out[:, 2] += shift_xz[1]
    return out


def segments_of(tmp: Path, chans: list[np.ndarray], length: int, blend: int, name: str = "seg"):
    clips = [make_clip(tmp / f"{name}{k}.h5", c, f"{name}{k}") for k, c in enumerate(chans)]
    return write_segments(tmp / f"{name}.segments.h5", clips, length, blend)


@pytest.mark.parametrize("metric", ["joint_angle", "pointcloud"])
def test_heading_and_ground_position_change_no_distance(tmp_path, metric):
    ch = smooth_channels(200, seed=1)
    moved = transform_ground(ch, 123.0, (40.0, -75.0))
    seg = segments_of(tmp_path, [ch, moved], length=20, blend=6)
    d = compute_distances(seg, metric).distances
    n = seg.n // 2
    a = d[:n, :n]
    assert a.max() > 1e-3 and np.ptp(a) > 0  # the motion does vary
    scale = 1e-6 if metric == "joint_angle" else 1e-9
    for block in (d[:n, n:], d[n:, :n], d[n:, n:]):
        np.testing.assert_allclose(block, a, atol=scale)


@pytest.mark.parametrize(
    "folder, asf, amc",
    [("walk", "16.asf", "16_17.amc"), ("walker_fwd3", "walker.ASF", "walk_fwd_circle.AMC")],
)
def test_real_clip_rotated_and_moved(tmp_path, folder, asf, amc):
    """The same invariance on a real clip (first 400 frames), both metrics."""
    convert(dataset_file(folder, asf), dataset_file(folder, amc), tmp_path / "c.h5")
    from mgpipe.io.store import read_clip

    clip = read_clip(tmp_path / "c.h5")
    m = copy.deepcopy(clip.motion)
    m.channels = m.channels[:400]
    m.frame_numbers = m.frame_numbers[:400]
    cols = {(b, d): k for k, (b, d) in enumerate(zip(m.channel_bones, m.channel_dofs))}
    rc = [cols[("root", d)] for d in ("rx", "ry", "rz")]
    tc = [cols[("root", d)] for d in ("tx", "ty", "tz")]
    assert clip.skeleton.root_axis.lower() == "xyz"
    m2 = copy.deepcopy(m)
    ry = Rotation.from_euler("y", -61.0, degrees=True)
    m2.channels[:, rc] = (
        ry * Rotation.from_euler("xyz", m.channels[:, rc], degrees=True)
    ).as_euler("xyz", degrees=True)
    m2.channels[:, tc] = ry.apply(m.channels[:, tc]) + [12.0, 0.0, -30.0]
    write_clip(tmp_path / "a.h5", clip.skeleton, m, name="a", source_sha256="a")
    write_clip(tmp_path / "b.h5", clip.skeleton, m2, name="b", source_sha256="b")
    seg = write_segments(tmp_path / "s.h5", [tmp_path / "a.h5", tmp_path / "b.h5"], 30, 10)
    n = seg.n // 2
    for metric, tol in (("joint_angle", 1e-6), ("pointcloud", 1e-9)):
        d = compute_distances(seg, metric).distances
        np.testing.assert_allclose(d[:n, n:], d[:n, :n], atol=tol)
        np.testing.assert_allclose(d[n:, n:], d[:n, :n], atol=tol)


@pytest.mark.parametrize("metric", ["joint_angle", "pointcloud"])
def test_identical_blended_frames_give_zero(tmp_path, metric):
    ch = smooth_channels(90, seed=2)
    # Segment 2's first 5 frames are copies of segment 0's last 5 (L=30, Nb=5), seen from
    # another heading and place: the transition 0→2 must cost nothing.
    ch[60:65] = transform_ground(ch[25:30], 77.0, (3.0, 9.0))
    seg = segments_of(tmp_path, [ch], length=30, blend=5)
    res = compute_distances(seg, metric)
    d = res.distances
    assert d[0, 2] == pytest.approx(0.0, abs=1e-5 if metric == "joint_angle" else 1e-12)
    assert d[0, 1] > 100 * max(d[0, 2], 1e-9)
    if metric == "joint_angle":
        assert res.raw[0, 2] == pytest.approx(0.0, abs=1e-4)
    assert (d >= 0).all()


def test_hand_computed_joint_angles(tmp_path):
    """Segment 0 ends with thigh rx=10°, root tilted 5° about x at yaw 90°; segment 1 starts
    with thigh rx=40°, root upright at yaw 0°, shin +20° about z. Per frame: thigh 30°, shin 20°,
    root 5° (yaw ignored), hip has no dofs → mean over 3 bones = 55/3° per frame."""
    nb, length = 4, 8
    ch = np.zeros((16, len(TINY_COLS)))
    ch[:, 1] = 17
    ch[:8, 6] = 10.0
    ch[:8, 3] = 5.0
    ch[:8, 4] = 90.0
    ch[8:, 6] = 40.0
    ch[8:, 10] = 20.0
    ch[8:, 0] = 55.0  # ground position differs too
    seg = segments_of(tmp_path, [ch], length=length, blend=nb)
    res = compute_distances(seg, "joint_angle")
    assert res.distances[0, 1] == pytest.approx(55.0 / 3, abs=1e-9)
    assert res.raw[0, 1] == pytest.approx(55.0 * nb, abs=1e-8)
    assert res.distances[1, 0] == pytest.approx(55.0 / 3, abs=1e-9)  # symmetric by construction
    assert res.distances[0, 0] == pytest.approx(0.0, abs=1e-5)
    # Weights: thigh counts double → (2·30 + 20 + 5) / (2 + 1 + 1) per frame.
    w = compute_distances(seg, "joint_angle", {"thigh": 2.0})
    assert w.distances[0, 1] == pytest.approx(85.0 / 4, abs=1e-9)
    assert w.raw[0, 1] == pytest.approx(85.0 * nb, abs=1e-8)


def test_hand_computed_pointcloud(tmp_path):
    """A pose held still vs the same pose lifted by h: the only residual is the height."""
    ch = np.zeros((16, len(TINY_COLS)))
    ch[:, 1] = 17
    ch[:, 6] = 30.0
    ch[8:, 1] = 17 + 2.0  # segment 1 is 2 units higher; ground alignment cannot fix y
    ch[8:, 0] = 5.0
    seg = segments_of(tmp_path, [ch], length=8, blend=3)
    d = compute_distances(seg, "pointcloud").distances
    mpu = seg.meters_per_unit
    assert d[0, 1] == pytest.approx((2.0 * mpu) ** 2, rel=1e-9)
    assert d[0, 0] == pytest.approx(0.0, abs=1e-12)


def test_pointcloud_matches_brute_force_alignment(tmp_path):
    """Closed form = explicit search over the rotation angle, on random windows."""
    seg = segments_of(tmp_path, [smooth_channels(120, 5)], length=20, blend=4)
    d = compute_distances(seg, "pointcloud", root_motion=POSE_ONLY).distances
    p = seg.positions * seg.meters_per_unit
    nb = seg.blend
    thetas = np.linspace(-np.pi, np.pi, 20001)
    for i, j in [(0, 3), (2, 1), (4, 4), (5, 0)]:
        a = p[seg.seg_row_stop[i] - nb : seg.seg_row_stop[i]].reshape(-1, 3)
        b = p[seg.seg_row_start[j] : seg.seg_row_start[j] + nb].reshape(-1, 3)
        c, s = np.cos(thetas)[:, None], np.sin(thetas)[:, None]
        bx = c * b[:, 0] + s * b[:, 2]
        bz = -s * b[:, 0] + c * b[:, 2]
        ex = a[:, 0] - bx
        ez = a[:, 2] - bz
        ex -= ex.mean(1, keepdims=True)  # optimal ground translation for each angle
        ez -= ez.mean(1, keepdims=True)
        cost = (ex**2 + ez**2).mean(1) + ((a[:, 1] - b[:, 1]) ** 2).mean()
        assert d[i, j] == pytest.approx(cost.min(), rel=1e-6, abs=1e-12)


def test_matches_naive_per_pair_loop(tmp_path):
    seg = segments_of(tmp_path, [smooth_channels(150, 3), smooth_channels(100, 4)], 20, 5)
    res = compute_distances(seg, "joint_angle", rows=3, root_motion=POSE_ONLY)  # small blocks
    q = seg.local_rotations
    nb = seg.blend

    rig = seg.rig
    bones = [j for j in range(1, rig.n_joints) if rig.rot_dofs[j]]
    for i in range(seg.n):
        for j in range(seg.n):
            a = np.arange(seg.seg_row_stop[i] - nb, seg.seg_row_stop[i])
            b = np.arange(seg.seg_row_start[j], seg.seg_row_start[j] + nb)
            tot = 0.0
            for fa, fb in zip(a, b):
                ra = root_tilt(q[fa, 0], rig.axes[0])
                rb = root_tilt(q[fb, 0], rig.axes[0])
                tot += (Rotation.from_quat(ra).inv() * Rotation.from_quat(rb)).magnitude()
                for k in bones:
                    tot += (
                        Rotation.from_quat(q[fa, k]).inv() * Rotation.from_quat(q[fb, k])
                    ).magnitude()
            raw = np.degrees(tot)
            assert res.raw[i, j] == pytest.approx(raw, abs=1e-6)
            assert res.distances[i, j] == pytest.approx(raw / (nb * (len(bones) + 1)), abs=1e-7)


def test_root_tilt_removes_only_yaw():
    tilt = Rotation.from_euler("xz", [[12.0, -7.0]], degrees=True)
    for yaw in (0.0, 45.0, 179.0, -120.0, 400.0):
        g = Rotation.from_euler("y", yaw, degrees=True) * tilt
        r = Rotation.from_quat(root_tilt(g.as_quat(), np.eye(3)))
        assert (r.inv() * Rotation.from_quat(root_tilt(tilt.as_quat(), np.eye(3)))).magnitude()[
            0
        ] == pytest.approx(0.0, abs=1e-9)
    pure = Rotation.from_euler("y", [[33.0]], degrees=True)
    assert Rotation.from_quat(root_tilt(pure.as_quat(), np.eye(3))).magnitude()[0] == pytest.approx(
        0, abs=1e-12
    )


def test_write_read_file_and_cli(tmp_path, capsys):
    seg = segments_of(tmp_path, [smooth_channels(120, 7)], 20, 5)
    out = tmp_path / "d.h5"
    assert main(["distances", str(seg.path), "-o", str(out), "--weights", "thigh=2"]) == 0
    assert "6×6 joint_angle" in capsys.readouterr().out
    mem = compute_distances(seg, "joint_angle", {"thigh": 2})
    with open_distances(out) as df:
        assert df.metric == "joint_angle" and df.blend == 5
        assert df.segments_fingerprint == seg.fingerprint
        np.testing.assert_array_equal(df.distances[()], mem.distances)
    with h5py.File(out) as h5:
        np.testing.assert_array_equal(h5["raw"][()], mem.raw)
        assert h5.attrs["weights"] == "thigh=2"
    out2 = tmp_path / "p.h5"
    assert main(["distances", str(seg.path), "-o", str(out2), "--metric", "pointcloud"]) == 0
    with h5py.File(out2) as h5:
        assert "raw" not in h5 and h5.attrs["units"].startswith("m^2")


def test_blocks_do_not_change_results(tmp_path):
    seg = segments_of(tmp_path, [smooth_channels(300, 8)], 20, 6)
    for metric in ("joint_angle", "pointcloud"):
        a = compute_distances(seg, metric, rows=1).distances
        b = compute_distances(seg, metric, rows=1000).distances
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)  # BLAS may round per shape


def test_parse_weights():
    assert parse_weights("lfemur=2, rfemur=0.5") == {"lfemur": 2.0, "rfemur": 0.5}
    assert parse_weights(None) == {}
    for bad in ("lfemur", "lfemur=x", "=2", "a=-1", "a=nan"):
        with pytest.raises(InputError):
            parse_weights(bad)


def test_bad_weights_and_metric(tmp_path):
    seg = segments_of(tmp_path, [smooth_channels(60, 9)], 20, 5)
    # library errors name the parameter (the CLI shows it as the flag: test_bad_inputs.py)
    with pytest.raises(InputError, match="^weights: .*bones of the skeleton"):
        compute_distances(seg, "joint_angle", {"nosuchbone": 1})
    with pytest.raises(InputError, match="^weights: .*only on bones with dofs"):
        compute_distances(seg, "joint_angle", {"hip": 1})
    with pytest.raises(InputError, match="^weights: .*positive sum"):
        compute_distances(seg, "joint_angle", {"root": 0, "thigh": 0, "shin": 0})
    with pytest.raises(InputError, match="^weights: .*joints of the skeleton"):
        compute_distances(seg, "pointcloud", {"nosuchjoint": 1})
    with pytest.raises(InputError, match="^metric: expected --metric one of joint_angle, "):
        compute_distances(seg, "euler")
    with pytest.raises(InputError, match="^weights: "):
        parse_weights("thigh=x")


def test_schema_metric_enum_is_the_registry():
    """The workflow's config offers exactly the registered metrics (a new metric module and its
    registry line need this enum line too: YAML cannot read the registry)."""
    import yaml

    schema = Path(__file__).resolve().parents[1] / "workflow" / "schemas" / "config.schema.yaml"
    metric = yaml.safe_load(schema.read_text())["properties"]["distance"]["properties"]["metric"]
    assert metric["enum"] == list(METRICS)
    assert metric["default"] == DEFAULT_METRIC


class DoubledCloud(PointCloud):
    """A metric that exists only here: twice the point cloud (√(2d) is still a metric)."""

    name = "doubled_cloud"
    units = "2 m^2 per joint per frame"
    summary = "twice pointcloud"

    def cross(self, rows, cols, left="end"):
        return 2.0 * super().cross(rows, cols, left)[0], None

    def pairs(self, i, j):
        return 2.0 * super().pairs(i, j)


def test_a_registered_metric_needs_nothing_else(tmp_path, monkeypatch, capsys):
    """The dense and sparse stages and the CLI ask the registry, never a metric's name."""
    seg = segments_of(tmp_path, [smooth_channels(200, 31), smooth_channels(160, 32)], 10, 4)
    monkeypatch.setitem(METRICS, DoubledCloud.name, DoubledCloud)
    cloud = compute_distances(seg, "pointcloud").distances
    res = compute_distances(seg, DoubledCloud.name)
    np.testing.assert_allclose(res.distances, 2.0 * cloud, rtol=1e-12, atol=1e-15)
    assert res.raw is None and res.units == DoubledCloud.units
    out = tmp_path / "d.h5"
    args = ["distances", str(seg.path), "-o", str(out), "--metric", DoubledCloud.name]
    assert main([*args, "--method", "sparse", "--keep-quantile", "0.05"]) == 0
    assert f"({DoubledCloud.units})" in capsys.readouterr().out
    with open_distances(out) as df:
        assert (df.metric, df.layout) == (DoubledCloud.name, "csr")
        sp = df.distances
        want = np.argwhere(res.distances <= sp.radius)
        np.testing.assert_array_equal(np.stack([sp.rows(), sp.indices], axis=1), want)


def test_non_finite_rotations_are_reported(tmp_path, capsys):
    seg = segments_of(tmp_path, [smooth_channels(60, 10)], 20, 5)
    with h5py.File(seg.path, "r+") as h5:
        q = h5["local_rotations"][()]
        q[58, 2] = np.nan
        del h5["local_rotations"]
        h5["local_rotations"] = q
    out = tmp_path / "d.h5"
    assert main(["distances", str(seg.path), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"ERROR {seg.path}") and "finite" in err
    assert len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_cli_not_a_segments_file(tmp_path, capsys):
    bad = tmp_path / "x.h5"
    bad.write_text("nope")
    assert main(["distances", str(bad), "-o", str(tmp_path / "d.h5")]) == 2
    assert "segments HDF5" in capsys.readouterr().err


def test_segments_reject_blend_longer_than_length(tmp_path):
    clip = make_clip(tmp_path / "c.h5", smooth_channels(60, 11), "c")
    with pytest.raises(InputError, match="Nb"):
        write_segments(tmp_path / "s.h5", [clip], 5, 10)
    assert main(["segment", str(clip), "-o", str(tmp_path / "s.h5"), "-L", "5", "-b", "10"]) == 2
    assert not (tmp_path / "s.h5").exists()


def test_segments_reject_mixed_skeletons(tmp_path, capsys):
    clip = make_clip(tmp_path / "c.h5", smooth_channels(60, 12), "c")
    convert(WALK / "16.asf", WALK / "16_21.amc", tmp_path / "w.h5")
    with pytest.raises(InputError, match="skeleton"):
        write_segments(tmp_path / "s.h5", [clip, tmp_path / "w.h5"], 30, 10)
    assert main(["segment", str(clip), str(tmp_path / "w.h5"), "-o", str(tmp_path / "s.h5")]) == 2
    assert "skeleton" in capsys.readouterr().err


def test_segments_cut_and_short_clips(tmp_path):
    """Last segment absorbs the remainder; a clip shorter than Nb+1 frames is skipped."""
    a = make_clip(tmp_path / "a.h5", smooth_channels(95, 13), "a")
    b = make_clip(tmp_path / "b.h5", smooth_channels(5, 14), "b")
    seg = write_segments(tmp_path / "s.h5", [a, b], 30, 5)
    assert seg.clip_names == ["a"]
    assert seg.seg_start.tolist() == [0, 30, 60] and seg.seg_stop.tolist() == [30, 60, 95]
    assert seg.natural_next().tolist() == [1, 2, -1]
    assert read_segments(seg.path).fingerprint == seg.fingerprint


def test_segments_fingerprint_covers_the_skeleton(tmp_path):
    """The same AMC on another ASF moves differently: its segments must not pass for the same."""
    from mgpipe.io.asf import parse_asf_text

    ch = smooth_channels(60, 15)
    skel, m = tiny_motion(ch)
    other = parse_asf_text(
        (FIXTURES / "tiny.asf").read_text().replace("length 7\n", "length 8\n", 1)
    )
    other.path = "other.asf"
    write_clip(tmp_path / "a.h5", skel, m, name="c", source_sha256="same")
    write_clip(tmp_path / "b.h5", other, m, name="c", source_sha256="same")
    fa = write_segments(tmp_path / "sa.h5", [tmp_path / "a.h5"], 20, 5).fingerprint
    fb = write_segments(tmp_path / "sb.h5", [tmp_path / "b.h5"], 20, 5).fingerprint
    assert fa != fb
    assert write_segments(tmp_path / "sc.h5", [tmp_path / "a.h5"], 20, 5).fingerprint == fa


def test_segments_frames_false_reads_back_only_the_nodes(tmp_path, capsys):
    """``read_back=False`` (what ``mgpipe segment`` asks) writes the same file and returns the same
    nodes, without re-reading the frames it just wrote."""
    a = make_clip(tmp_path / "a.h5", smooth_channels(95, 13), "a")
    full = write_segments(tmp_path / "full.h5", [a], 30, 5)
    nodes = write_segments(tmp_path / "nodes.h5", [a], 30, 5, read_back=False)
    assert nodes.n == full.n == 3 and nodes.fingerprint == full.fingerprint
    assert nodes.seg_stop.tolist() == full.seg_stop.tolist()
    assert nodes.local_rotations.shape == (0, full.local_rotations.shape[1], 4)
    assert full.local_rotations.shape[0] == 95
    back = read_segments(tmp_path / "nodes.h5")
    for name in ("root_translation", "local_rotations", "positions"):
        assert np.array_equal(getattr(back, name), getattr(full, name))
    assert main(["segment", str(a), "-o", str(tmp_path / "cli.h5"), "-L", "30", "-b", "5"]) == 0
    assert "3 segments from 1 clip (L=30, Nb=5)" in capsys.readouterr().out
    assert np.array_equal(read_segments(tmp_path / "cli.h5").positions, full.positions)


def test_empty_segments_are_reported(tmp_path, capsys):
    seg = segments_of(tmp_path, [smooth_channels(60, 16)], 20, 5)
    with h5py.File(seg.path, "r+") as h5:
        for name in ("segment_clip", "segment_start", "segment_stop"):
            del h5[name]
            h5[name] = np.zeros(0, dtype=np.int64)
    with pytest.raises(InputError, match="at least one segment"):
        compute_distances(read_segments(seg.path))
    assert main(["distances", str(seg.path), "-o", str(tmp_path / "d.h5")]) == 2
    assert "at least one segment" in capsys.readouterr().err
