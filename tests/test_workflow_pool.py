"""Pooled datasets (clips of many subjects on one skeleton) and mirrored clips in the workflow:
the dataset specs resolved by mgpipe.workflow, and one real build."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from conftest import WALK
from test_workflow import cut_amc, snakemake, write_config
from test_workflow_package import NAME, SCHEMA, base_config

from mgpipe.core.errors import InputError
from mgpipe.graph.segments import read_segments
from mgpipe.io.pathtable import read_path
from mgpipe.io.store import read_clip
from mgpipe.workflow.config import check_config
from mgpipe.workflow.datasets import Datasets

pytestmark = pytest.mark.slow  # runs Snakemake: the fast tier (-m 'not slow') leaves it out


def subject(root: Path, name: str, asf_text: str, trials: dict[str, Path], frames: int = 160):
    """A subfolder ``name`` holding ``name.asf`` and cut copies of ``trials`` (stem → AMC)."""
    folder = root / name
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{name}.asf").write_text(asf_text)
    for stem, amc in trials.items():
        cut_amc(amc, folder / f"{stem}.amc", frames)
    return folder


def longer_legs(text: str, factor: float) -> str:
    """The ASF text with femur and tibia lengths × ``factor`` (another 'subject')."""

    def scale(m: re.Match) -> str:
        return f"{m.group(1)}{float(m.group(2)) * factor:.5f}"

    for bone in ("lfemur", "ltibia", "rfemur", "rtibia"):
        head, sep, rest = text.partition(f"name {bone}\n")
        rest = re.sub(r"(length\s+)([\d.]+)", scale, rest, count=1)
        text = head + sep + rest
    return text


def no_foot_dof(text: str) -> str:
    """The ASF text with lfoot's dofs down to rx (clips recorded on it do not fit 16.asf)."""
    head, sep, rest = text.partition("name lfoot\n")
    block, end, tail = rest.partition("end")
    block = re.sub(r"dof rx rz", "dof rx", block)
    block = re.sub(r"limits \(.*\)\s*\n\s*\(.*\)", "limits (-45.0 90.0)", block)
    return head + sep + block + end + tail


@pytest.fixture(scope="module")
def folders(tmp_path_factory) -> Path:
    """cmu/{a,b,c}: a = subject 16 (2 trials), b = 16 with 10 % longer legs (1 trial: 'another
    subject'), c = a skeleton whose lfoot lacks rz (does not fit)."""
    root = tmp_path_factory.mktemp("subjects") / "cmu"
    text = (WALK / "16.asf").read_text()
    subject(root, "a", text, {"a_21": WALK / "16_21.amc", "a_22": WALK / "16_22.amc"})
    subject(root, "b", longer_legs(text, 1.1), {"b_58": WALK / "16_58.amc"})
    bad = subject(root, "c", no_foot_dof(text), {})
    lines = [ln for ln in (WALK / "16_21.amc").read_text().splitlines()]
    out, n = [], 0
    for ln in lines:  # 16_21 with lfoot's rz value dropped: a valid AMC on c.asf
        if ln.strip().isdigit():
            n += 1
            if n > 160:
                break
        out.append(" ".join(ln.split()[:2]) if ln.startswith("lfoot ") else ln)
    (bad / "c_21.amc").write_text("\n".join(out) + "\n")
    return root


def datasets(**over) -> Datasets:
    cfg = base_config(**over)
    check_config(cfg, SCHEMA)
    return Datasets(cfg, NAME)


def test_skeleton_and_amc_spec_retargets_clips_of_other_folders(folders):
    d = datasets(
        datasets={
            "p": {
                "skeleton": str(folders / "a/a.asf"),
                "amc": [str(folders / "a/*.amc"), str(folders / "b/*.amc")],
            }
        }
    )["p"]
    assert list(d.clips) == ["a_21", "a_22", "b_58"]
    assert d.asf == str(folders / "a/a.asf")
    assert d.recorded_on == {"b_58": str(folders / "b/b.asf")}  # a's clips are on the target


def test_a_clip_that_does_not_fit_is_refused_naming_file_and_bone(folders):
    ds = datasets(
        datasets={"p": {"skeleton": str(folders / "a/a.asf"), "amc": [str(folders / "c/*.amc")]}}
    )
    with pytest.raises(InputError, match=r"c\.asf.*expected bone 'lfoot' with dofs rx rz"):
        ds["p"]


def test_an_amc_needs_exactly_one_asf_beside_it(folders, tmp_path):
    (tmp_path / "x.amc").write_bytes((folders / "a/a_21.amc").read_bytes())
    ds = datasets(
        datasets={"p": {"skeleton": str(folders / "a/a.asf"), "amc": [str(tmp_path / "x.amc")]}}
    )
    with pytest.raises(InputError, match="expected the one .asf it was recorded on beside it"):
        ds["p"]


def test_skeleton_and_datasets_spec_pools_configured_datasets(folders):
    ds = datasets(
        datasets={
            "a": {"asf": str(folders / "a/a.asf"), "amc": [str(folders / "a/*.amc")]},
            "b": {"asf": str(folders / "b/b.asf"), "amc": [str(folders / "b/*.amc")]},
            "p": {"skeleton": str(folders / "b/b.asf"), "datasets": ["a", "b"]},
            "pp": {"skeleton": str(folders / "b/b.asf"), "datasets": ["p"]},
            "q": {"skeleton": str(folders / "b/b.asf"), "datasets": ["a", "nope"]},
        }
    )
    p = ds["p"]
    assert list(p.clips) == ["a_21", "a_22", "b_58"]
    assert p.subjects == {"a_21": "a", "a_22": "a", "b_58": "b"}
    assert p.recorded_on == {"a_21": str(folders / "a/a.asf"), "a_22": str(folders / "a/a.asf")}
    with pytest.raises(InputError, match="itself a pool"):
        ds["pp"]
    with pytest.raises(InputError, match="'nope', which is not defined"):
        ds["q"]


def test_datasets_dir_pool_leaves_out_what_does_not_fit(folders):
    off = datasets(datasets_dir=str(folders))
    assert off.batch == ["a", "b", "c"]
    ds = datasets(datasets_dir=str(folders), pool={"enabled": True})
    assert ds.batch == ["a", "b", "c", "pooled"]
    p = ds["pooled"]
    assert p.asf == str(folders / "a/a.asf")  # the first subfolder's
    assert list(p.clips) == ["a_21", "a_22", "b_58"]
    assert set(p.excluded) == {"c"} and "expected bone 'lfoot' with dofs rx rz" in p.excluded["c"]
    other = datasets(
        datasets_dir=str(folders),
        pool={"enabled": True, "name": "all", "skeleton": str(folders / "b/b.asf")},
    )
    assert other.batch[-1] == "all" and other["all"].asf == str(folders / "b/b.asf")
    with pytest.raises(InputError, match="pool.name 'a' is already a dataset's name"):
        datasets(datasets_dir=str(folders), pool={"enabled": True, "name": "a"})


def test_mirror_and_pool_keys_are_typed():
    cfg = base_config(segment={"length": "30", "blend": "10", "mirror": "true"})
    check_config(cfg, SCHEMA)
    assert cfg["segment"]["mirror"] is True
    cfg = base_config(pool={"enabled": "yes", "name": "everyone"})
    check_config(cfg, SCHEMA)
    assert cfg["pool"] == {"enabled": True, "name": "everyone"}
    with pytest.raises(InputError, match="pool.name"):
        check_config(base_config(pool={"name": "a/b"}), SCHEMA)


def test_pooled_and_mirrored_build(folders, tmp_path):
    """The real workflow: a pool of two 'subjects', mirrored; the walk records subjects and
    mirrors, metrics compare against every clip of the graph (mirrors included)."""
    cfg = {
        "datasets": {
            "p": {
                "skeleton": str(folders / "a/a.asf"),
                "amc": [str(folders / "a/*.amc"), str(folders / "b/*.amc")],
            }
        },
        "segment": {"length": 30, "blend": 10, "mirror": True},
        "graph": {"threshold": 20},
        "synthesis": {"frames": 1200, "seed": 1},
        "studies": {},
    }
    write_config(tmp_path, cfg)
    snakemake(tmp_path, "results/p/metrics.json", "results/p/path.tsv")
    seg = read_segments(tmp_path / "results/p/segments.h5")
    assert seg.clip_names == ["a_21", "a_22", "b_58", "a_21~mirror", "a_22~mirror", "b_58~mirror"]
    assert seg.clip_subjects == ["a", "a", "b"] * 2
    rows = read_path(tmp_path / "results/p/path.tsv")
    assert {r["subject"] for r in rows} <= {"a", "b"}
    m = json.loads((tmp_path / "results/p/metrics.json").read_text())
    assert [s["name"] for s in m["sources"]] == seg.clip_names
    tb = m["turn_balance"]
    assert tb["sources_left_deg"] == pytest.approx(tb["sources_right_deg"], rel=1e-6)
    log = (tmp_path / "logs/p/convert/b_58.log").read_text()
    assert "ERROR" not in log
    # the retargeted clip is b's motion on a's skeleton, legs 10 % shorter: strides scale
    clip = read_clip(tmp_path / "results/p/clips/b_58.h5")
    assert clip.root_scale == pytest.approx(1 / 1.1, rel=1e-4) and clip.subject == "b"
