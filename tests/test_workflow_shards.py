"""distance.shards: the stage as S cluster jobs plus a merge job, identical to one job."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import WALK
from test_workflow import (
    TRIALS,
    cut_amc,
    fake_submit,
    planned,
    snakemake,
    tiny_config,
    write_config,
)

pytestmark = pytest.mark.slow  # runs Snakemake: the fast tier (-m 'not slow') leaves it out


@pytest.fixture(scope="module")
def mirror(tmp_path_factory) -> Path:
    """A local CMU mirror of cut embedded clips (as in test_workflow)."""
    root = tmp_path_factory.mktemp("cmu")
    (root / "16").mkdir()
    (root / "16/16.asf").write_bytes((WALK / "16.asf").read_bytes())
    for trial in TRIALS:
        cut_amc(WALK / f"16_{trial}.amc", root / f"16/16_{trial}.amc")
    return root


def _same_h5(a: Path, b: Path) -> None:
    with h5py.File(a) as fa, h5py.File(b) as fb:
        assert dict(fa.attrs) == dict(fb.attrs)
        assert sorted(fa) == sorted(fb)
        for k in fa:
            np.testing.assert_array_equal(fa[k][()], fb[k][()])


def test_shards_run_as_cluster_jobs_and_merge_to_one_job(tmp_path: Path, mirror: Path) -> None:
    dist = {"method": "sparse", "keep_quantile": 0.5}
    one = tmp_path / "one"
    write_config(one, tiny_config(mirror, distance={**dist, "shards": 1}))
    snakemake(one, "results/tiny/graph.json")

    wd = tmp_path / "sharded"
    write_config(wd, tiny_config(mirror, distance={**dist, "shards": 3}))
    jobs = planned(wd, "results/tiny/graph.json")
    assert jobs["distances_shard"] == 3 and jobs["merge_distances"] == 1
    assert "distances" not in jobs
    assert planned(wd, "studies")["study_distances"] == 2  # studies keep one job per grid cell
    submit, submitted = fake_submit(tmp_path)
    snakemake(
        wd,
        "--executor",
        "cluster-generic",
        "--cluster-generic-submit-cmd",
        str(submit),
        "--jobs",
        "3",
        "--latency-wait",
        "10",
        "--seconds-between-status-checks",
        "1",
        "results/tiny/graph.json",
        timeout=900,  # every job starts its own Snakemake: slow on a busy machine
    )
    # convert ×2, segment, 3 shards, the merge, graph: each its own submitted job
    assert len(submitted.read_text().splitlines()) == 8
    logs = sorted((wd / "logs/tiny/distances").glob("shard*.log"))
    assert [p.name for p in logs] == ["shard1.log", "shard2.log", "shard3.log"]
    for k, log in enumerate(logs, 1):
        assert f"shard {k}/3 of" in log.read_text()
        assert " 0 pairs" not in log.read_text()  # every shard has rows to do
    assert not list((wd / "results/tiny/distances").glob("*.h5"))  # shards are temp()
    _same_h5(wd / "results/tiny/distances.h5", one / "results/tiny/distances.h5")
    assert (wd / "results/tiny/graph.graphml").read_bytes() == (
        one / "results/tiny/graph.graphml"
    ).read_bytes()
