"""Quality metrics on motions whose right answers are known, and the metrics command."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import dataset_file, dataset_files

from mgpipe.cli.main import main
from mgpipe.evaluate.metrics import FEET, evaluate, foot_contact, motion_metrics, path_metrics
from mgpipe.io.amc import parse_amc, write_amc
from mgpipe.io.asf import parse_asf
from mgpipe.motion.contacts import DEFAULT_RULE

FPS = 120.0
NAMES = ["root", *FEET]


def feet_motion(n: int, foot_xz_speed: np.ndarray | float, lift: np.ndarray) -> np.ndarray:
    """Positions (n, 3 joints, 3) in metres (mpu = 1): root still, both feet moving along +x at
    ``foot_xz_speed`` (m/s) at height 0.05 + ``lift``."""
    p = np.zeros((n, 3, 3))
    p[:, 0, 1] = 1.0
    speed = np.broadcast_to(foot_xz_speed, (n,))
    x = np.concatenate([[0.0], np.cumsum(speed[1:] / FPS)])
    for j in (1, 2):
        p[:, j, 0] = x
        p[:, j, 1] = 0.05 + lift
        p[:, j, 2] = 0.2 * (j - 1.5)
    return p


def gait_lift(n: int, hz: float = 1.0) -> np.ndarray:
    s = np.sin(2 * np.pi * hz * np.arange(n) / FPS)
    return 0.1 * np.maximum(s, 0) ** 2  # half the cycle flat on the ground


def test_still_motion_is_all_zero():
    m = motion_metrics(feet_motion(300, 0.0, np.zeros(300)), NAMES, FPS, 1.0)
    assert m["root_step_max"] == 0 and m["accel_max"] == 0 and m["skating"] == 0
    assert m["contact_fraction"] == 1.0


def test_constant_velocity_root_step_and_no_acceleration():
    p = feet_motion(200, 0.0, np.zeros(200))
    p[:, :, 0] += np.arange(200)[:, None] * 0.02  # whole body along x at 2.4 m/s (0.02 m/frame)
    m = motion_metrics(p, NAMES, FPS, 1.0)
    assert m["root_step_max"] == pytest.approx(0.02)
    assert m["accel_max"] < 1e-9
    assert m["skating"] == pytest.approx(2.4)  # feet on the ground, sliding with the body


def test_a_jump_is_an_acceleration_spike_of_d_fps2():
    p = feet_motion(100, 0.0, np.zeros(100))
    p[50:, 0, 2] += 0.03  # root pops 3 cm sideways once
    m = motion_metrics(p, NAMES, FPS, 1.0)
    assert m["accel_max"] == pytest.approx(0.03 * FPS**2)
    assert m["root_step_max"] == pytest.approx(0.03)
    # units: ASF units scale with meters_per_unit
    m2 = motion_metrics(p / 0.5, NAMES, FPS, 0.5)
    assert m2["accel_max"] == pytest.approx(m["accel_max"])


def test_skating_is_the_contact_phase_speed():
    n = 1200
    lift = gait_lift(n)
    m = motion_metrics(feet_motion(n, 0.3, lift), NAMES, FPS, 1.0)
    assert m["skating"] == pytest.approx(0.3)  # every frame moves at 0.3 m/s
    assert 0.45 < m["contact_fraction"] < 0.7
    # nearly planted (0.05 m/s) in stance, up to 2 m/s in swing (faster the higher the foot):
    # swing frames must not count, so the figure stays near the stance speed
    speed = 0.05 + 19.5 * lift
    m = motion_metrics(feet_motion(n, speed, lift), NAMES, FPS, 1.0)
    assert 0.05 <= m["skating"] < 0.1, m["skating"]
    everything = (
        np.hypot(*np.diff(feet_motion(n, speed, lift)[:, 1][:, [0, 2]], axis=0).T).mean() * FPS
    )
    assert everything > 0.5  # …while the foot's mean speed is high


def test_contact_rule_height_and_vertical_speed():
    n = 600
    lift = gait_lift(n)
    contact, speed = foot_contact(feet_motion(n, 0.3, lift), NAMES, FPS, 1.0)
    y = 0.05 + lift[1:-1]
    vy = (lift[2:] - lift[:-2]) * FPS / 2
    assert not contact[y > 0.05 + 0.021].any()  # lifted more than the margin
    assert not contact[np.abs(vy) > 0.151].any()  # moving up or down fast
    assert contact[lift[1:-1] == 0].all()  # flat on the ground
    np.testing.assert_allclose(speed, 0.3, atol=1e-9)


def test_path_metrics():
    rows = [
        {"node": 1, "clip": "a", "transition": 0},
        {"node": 2, "clip": "a", "transition": 0},
        {"node": 9, "clip": "b", "transition": 1},
        {"node": 1, "clip": "a", "transition": 1},
    ]
    assert path_metrics(rows) == {
        "clips_visited": 2,
        "source_clips_visited": 2,
        "subjects_visited": 1,
        "nodes_visited": 3,
        "steps": 4,
        "transitions": 2,
        "cleanup_frames": 0,  # rows without the cleanup columns: nothing recorded
        "cleanup_max_deg": 0.0,
    }
    rows[2].update(cleanup_frames=7, cleanup_max_deg=3.5)
    rows[3].update(cleanup_frames=2, cleanup_max_deg=1.0)
    m = path_metrics(rows)
    assert (m["cleanup_frames"], m["cleanup_max_deg"]) == (9, 3.5)
    rows += [
        {"node": 20, "clip": "a~mirror", "transition": 1, "subject": "16"},
        {"node": 30, "clip": "c", "transition": 1, "subject": "07"},
    ]
    m = path_metrics(rows)
    assert (m["clips_visited"], m["source_clips_visited"], m["subjects_visited"]) == (4, 3, 3)


def test_skeleton_without_feet_has_no_skating():
    p = np.zeros((10, 2, 3))
    m = motion_metrics(p, ["root", "hip"], FPS, 1.0)
    assert np.isnan(m["skating"]) and m["accel_max"] == 0


#: Two excerpts (clip, first frame, end) of real walks: whole straight walks of the embedded walk,
#: 10 s windows of one walker_fwd3 clip (skips without ../shared).
EXCERPTS = {
    "walk": [("16_15.amc", 0, None), ("16_32.amc", 0, None)],
    "walker_fwd3": [("walk_fwd_curve1.AMC", 0, 1200), ("walk_fwd_curve1.AMC", 2000, 3200)],
}


@pytest.fixture(scope="module", params=sorted(EXCERPTS))
def walker_excerpts(request, tmp_path_factory):
    asf = dataset_files(request.param)[0]
    tmp = tmp_path_factory.mktemp("metrics")
    skel = parse_asf(asf)
    files = []
    for name, (amc, a, b) in zip("ab", EXCERPTS[request.param]):
        m = parse_amc(dataset_file(request.param, amc), skel)
        m.channels, m.frame_numbers = m.channels[a:b], m.frame_numbers[a:b]
        write_amc(tmp / f"{name}.amc", m)
        files.append(tmp / f"{name}.amc")
    return asf, files, tmp


def test_real_walks_have_plausible_figures(walker_excerpts):
    asf, (a, b), _ = walker_excerpts
    rep = evaluate(a, asf, [b])
    for r in (rep["output"], rep["sources"][0]):
        assert 0.005 < r["root_step_max"] < 0.02  # ~0.6–2.4 m/s peak
        assert 0.4 < r["contact_fraction"] < 0.75  # each foot down ~half
        assert 0.03 < r["skating"] < 0.3
        assert r["accel_p999"] < r["accel_max"]
        # planted feet move, but slower than the labels' hold speed (the literature's 0.5 m/s,
        # horizontal): 95 % of planted (point, frame)s under it, the mean well under. (Not below
        # the old rule's figure any more: the labels now take in a stance's landing and lift,
        # so on the walk excerpt the planted mean, 0.11 m/s, passes the old rule's 0.095.)
        assert 0.0 < r["skating_planted"] < 0.5 * DEFAULT_RULE.speed_off
        assert r["skating_planted_p95"] < DEFAULT_RULE.speed_off
    keys = {"root_step_max", "accel_max", "accel_p999", "skating", "skating_planted"}
    assert set(rep["ratios"]) == keys and set(rep["ratios_median"]) == keys
    # one source: its median is its max
    assert rep["ratios_median"] == rep["ratios"]


def test_cli_metrics_table_and_json(walker_excerpts, capsys):
    asf, (a, b), tmp = walker_excerpts
    path = tmp / "p.tsv"
    n = parse_amc(a, parse_asf(asf)).n_frames  # the rows tile the motion (one reader for all)
    path.write_text(
        "step\tnode\tclip\tsource_start\tsource_stop\toutput_start\toutput_stop\ttransition\n"
        f"0\t3\tx\t0\t30\t0\t30\t0\n1\t7\ty\t0\t{n - 30}\t30\t{n}\t1\n"
    )
    out = tmp / "m.json"
    assert (
        main(
            [
                "metrics",
                str(a),
                "--asf",
                str(asf),
                "--sources",
                str(a),
                str(b),
                "--path",
                str(path),
                "--json",
                str(out),
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "a.amc" in text and "b.amc" in text and "output/worst source" in text
    # the literature's figures are the headline; our labels' skating a diagnostic below them
    assert text.index("Fréchet") < text.index("diagnostics") < text.index("planted")
    rep = json.loads(out.read_text())
    std = rep["standard"]
    assert std["output"]["precision"] == 1.0  # the output is one of the sources
    assert 0 <= std["output"]["skating_ratio"] <= 1 and std["sources_median"]["skate_mm"] > 0
    assert rep["output"]["clips_visited"] == 2 and rep["output"]["nodes_visited"] == 2
    # the output is one of the sources: every ratio against the worst source is ≤ 1, one is 1
    assert all(v <= 1 + 1e-12 for v in rep["ratios"].values())
    assert rep["units"]["skating"] == "m/s"


def test_cli_metrics_bad_input_exit_2(walker_excerpts, tmp_path, capsys):
    asf, (a, _), _ = walker_excerpts
    assert main(["metrics", str(tmp_path / "none.amc"), "--asf", str(asf)]) == 2
    assert capsys.readouterr().err.startswith("ERROR ")
