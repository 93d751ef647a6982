"""Path following in the workflow: config checks at parse time, the path targets, path studies."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from conftest import REPO, WALK
from test_workflow import cut_amc, planned, snakemake, write_config

from mgpipe.core.errors import InputError
from mgpipe.synth.follow import HORIZON_SPARSE_S, FollowParams
from mgpipe.workflow.config import load_schema
from mgpipe.workflow.paths import (
    COLUMNS,
    PATH_STAGE_DIRS,
    check_paths,
    load_path_studies,
    path_spec,
)

pytestmark = pytest.mark.slow  # runs Snakemake: the fast tier (-m 'not slow') leaves it out

SCHEMA = load_schema(REPO / "workflow/schemas/config.schema.yaml")
PATHS = {
    "f8": {"shape": "figure8", "size": 3, "length": 100, "frames": 7200},
    "sq": {"points": [[0, 0], [0, 4], [4, 4]], "loop": True},
}


def config(**over) -> dict:
    cfg = {
        "segment": {"length": 30, "blend": 10},
        "graph": {"threshold": "auto"},
        "paths": PATHS,
        "follow": {"horizon": 3, "commit": 1, "transition_cost": 0.01, "tolerance": 0.5},
        "path_studies": {},
    }
    cfg.update(over)
    return cfg


def test_schema_defaults_are_the_searchs() -> None:
    props = SCHEMA["properties"]["follow"]["properties"]
    d = FollowParams()
    for key in ("commit", "transition_cost", "tolerance"):
        assert props[key]["default"] == getattr(d, key), key
    # the library picks the horizon by the graph (auto); the workflow, for every dataset, asks
    # the longer of the two it would pick (the one sparse graphs need)
    assert d.horizon is None and props["horizon"]["default"] == HORIZON_SPARSE_S


def test_path_spec_drops_frames_and_takes_a_study_size() -> None:
    spec, frames = path_spec(PATHS, "f8")
    assert json.loads(spec) == {"shape": "figure8", "size": 3, "length": 100} and frames == 7200
    spec, frames = path_spec(PATHS, "f8", "1.5")
    assert json.loads(spec)["size"] == 1.5
    assert path_spec(PATHS, "sq", "default") == (path_spec(PATHS, "sq")[0], None)


@pytest.mark.parametrize(
    "bad, message",
    [
        ({"points": [[0, 0], [math.nan, 1]]}, "found nan"),  # bounded coordinates (issue 23 #6)
        ({"points": [[1, 1], [1, 1]]}, "non-zero length"),
        ({"points": [[0, 0], [0, 1]], "length": 3}, "length ≤"),
    ],
)
def test_bad_configured_paths_are_named(bad: dict, message: str) -> None:
    with pytest.raises(InputError) as err:
        check_paths(config(paths={"ok": PATHS["f8"], "broken": bad}))
    assert "config paths.broken" in str(err.value) and message in str(err.value)


def test_path_study_points_nest_in_pipeline_order() -> None:
    cfg = config(
        path_studies={
            "s": {
                "dataset": "walk",
                "grid": {"path": ["f8", "sq"], "follow.horizon": [1.5, 3]},
            }
        }
    )
    study = load_path_studies(cfg, {"walk"})["s"]
    assert study.varied == ["path", "follow_horizon"]
    pats = list(study.points.instance_patterns)
    assert len(pats) == 4 and pats[0] == (
        "segment_length~30/segment_blend~10/graph_threshold~auto/path~f8/path_size~default/"
        "follow_horizon~1.5/follow_commit~1/follow_transition_cost~0.01"
    )
    assert PATH_STAGE_DIRS["graph"].count("/") == 2 and COLUMNS[3] == "path"


@pytest.mark.parametrize(
    "grid, message",
    [
        ({"path": ["nope"]}, "names from the config's paths"),
        ({"follow.horizon": [1]}, "no grid.path"),
        ({"path": ["sq"], "path.size": [2]}, "path.size only with shapes"),
        ({"path": ["f8"], "segment.blend": [40]}, "must not exceed"),
    ],
)
def test_path_study_errors(grid: dict, message: str) -> None:
    cfg = config(path_studies={"s": {"dataset": "walk", "grid": grid}})
    with pytest.raises(InputError) as err:
        load_path_studies(cfg, {"walk"})
    assert message in str(err.value), str(err.value)
    cfg = config(path_studies={"s": {"dataset": "other", "grid": {"path": ["f8"]}}})
    with pytest.raises(InputError, match="not defined"):
        load_path_studies(cfg, {"walk"})


# --------------------------------------------------------------------------------------------
# the real workflow on cut embedded clips


@pytest.fixture(scope="module")
def followed(tmp_path_factory) -> Path:
    """A workdir where one path and a two-point path study have been built."""
    wd = tmp_path_factory.mktemp("wf_paths")
    clips = [cut_amc(WALK / f"16_{t}.amc", wd / "clips" / f"16_{t}.amc", 400) for t in (15, 16, 31)]
    cfg = {
        "datasets": {"w": {"asf": str(WALK / "16.asf"), "amc": [str(c) for c in clips]}},
        "paths": {"line": {"shape": "line", "size": 4}, "arc": {"shape": "circle", "size": 3}},
        "path_studies": {
            "h": {"dataset": "w", "grid": {"path": ["line"], "follow.horizon": [1, 2]}}
        },
    }
    write_config(wd, cfg)
    snakemake(
        wd,
        "results/w/paths/line.amc",
        "results/w/paths/line/metrics.json",
        "results/w/paths/line/line.gif",
        "results/w/paths/line/viewer.html",
        "results/path_studies/h/summary.tsv",
    )
    return wd


def test_a_path_target_writes_motion_walk_and_metrics(followed: Path) -> None:
    out = followed / "results/w/paths"
    assert (out / "line.amc").read_text().startswith("#")
    assert (out / "line/path.tsv").read_text().startswith("step\tnode")
    m = json.loads((out / "line/metrics.json").read_text())
    f = m["follow"]
    assert f["path"] == {"shape": "line", "size": 4.0, "length": 4.0}
    assert f["finished"] and f["deviation_mean_m"] < 0.15, f
    assert "ratios" in m and m["output"]["frames"] == f["frames"]
    log = (followed / "logs/w/paths/line/follow.log").read_text()
    assert "followed the whole path (4.0 m) in" in log
    assert (out / "line/line.gif").read_bytes()[:6] == b"GIF89a"
    assert (out / "line/plots/trajectory.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "w: path line" in (out / "line/viewer.html").read_text(encoding="utf-8")[:20000]


def test_a_path_name_is_a_target_for_its_whole_set(followed: Path) -> None:
    """Issue 22 #4: ``snakemake -c2 arc`` makes the path's motion, walk, metrics, figures,
    animation and viewer on every dataset, not the motion alone."""
    jobs = planned(followed, "arc")
    assert jobs == {
        "arc": 1,
        "follow_file": 1,
        "follow": 1,
        "follow_metrics": 1,
        "follow_render": 1,
        "follow_viewer": 1,
    }, jobs


def test_a_long_polyline_reaches_its_job_as_a_file(followed: Path) -> None:
    """Issue 22 #5: 145 points (about 3 kB of JSON) were passed inline and failed as a file name
    (ENAMETOOLONG); the path is now a file the job reads, so any size works."""
    points = [[0.0001 * k, round(4.0 * k / 144, 6) + 1e-6] for k in range(145)]
    poly = json.dumps({"poly": {"points": points}}).replace('"', "")
    assert len(poly) > 2000
    snakemake(followed, "results/w/paths/poly.amc", "--config", f"paths={poly}")
    follow = followed / "results/w/paths/poly/follow.json"
    assert json.loads(follow.read_text())["points"][-1] == points[-1]
    log = (followed / "logs/w/paths/poly/follow.log").read_text()
    assert "followed the whole path (4.0 m)" in log, log


def test_search_settings_rerun_only_the_following(followed: Path) -> None:
    targets = ["results/w/paths/line.amc", "results/w/paths/line/metrics.json"]
    assert planned(followed, *targets) == {}
    jobs = planned(followed, *targets, "--config", "follow={horizon: 2}")
    assert jobs == {"follow": 1, "follow_metrics": 1}
    jobs = planned(followed, *targets, "--config", "paths={line: {shape: line, size: 5}}")
    # the path itself reaches its job as a file (follow.json), rewritten when it changes
    assert jobs == {"follow_file": 1, "follow": 1, "follow_metrics": 1}


def test_path_study_shares_the_graph_and_summarises(followed: Path) -> None:
    study = followed / "results/path_studies/h"
    rows = (study / "summary.tsv").read_text().splitlines()
    head = rows[0].split("\t")
    assert len(rows) == 3
    for col in ("follow_horizon", "deviation_mean_m", "progress_ratio", "compute_per_motion_s"):
        assert col in head
    assert sorted(r.split("\t")[head.index("follow_horizon")] for r in rows[1:]) == ["1", "2"]
    assert len(list(study.rglob("graph.graphml"))) == 1
    assert len(list(study.rglob("motion.amc"))) == 2
    assert (study / "summary.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_bad_path_in_the_config_stops_the_workflow_in_one_line(followed: Path) -> None:
    for bad, message in [
        ("{shape: spiral, size: 3}", "paths.bad.shape: 'spiral' is not one of"),
        ("{points: [[0, 0], [0, 0]]}", "config paths.bad: expected a path of non-zero length"),
    ]:
        proc = snakemake(followed, "-n", "paths", "--config", f"paths={{bad: {bad}}}", check=False)
        said = proc.stdout + proc.stderr
        assert proc.returncode != 0 and message in said, said[-2000:]
