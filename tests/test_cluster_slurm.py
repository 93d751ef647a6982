"""The workflow on a real Slurm: the README's cluster command (snakemake-executor-plugin-slurm) on
the one-node Slurm with accounting that tests/cluster/start_slurm.sh installs and starts.

One run of `snakemake --profile workflow/profiles/slurm all` on the cut walk with the distance
stage in 2 shards: every job goes through ``sbatch`` (the clips' conversions as one grouped job),
one shard is ``scancel``led and must be reported and retried, and every output is byte-identical
to a local run. Then a submission refused for an unknown account must leave the cached output in
place. Skipped only where Slurm cannot be installed (the script's exit status 3).
"""

from __future__ import annotations

import collections
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from conftest import WALK
from test_workflow import REPO, SNAKEFILE, TRIALS, _env, cut_amc, snakemake, tiny_config
from test_workflow import write_config as _write_config

pytestmark = pytest.mark.slow  # Slurm jobs: minutes

START = REPO / "tests/cluster/start_slurm.sh"
PROFILE = REPO / "workflow/profiles/slurm"
ACCOUNT, PARTITION = "mgpipe", "debug"  # what start_slurm.sh creates
#: Slurm job (its log folder under .snakemake/slurm_logs) → how many the run submits
SUBMITTED = {
    "group_convert_convert": 1,  # both clips in one job (the profile's group)
    "rule_segment": 1,
    "rule_distances_shard": 3,  # 2 shards, one cancelled and run again
    "rule_merge_distances": 1,
    "rule_graph": 1,
    "rule_synthesize": 1,
    "rule_metrics": 1,
    "rule_render": 1,
    "rule_viewer": 1,
    "rule_overview": 1,  # the report's playing page (issue 22)
}


@pytest.fixture(scope="module")
def slurm() -> None:
    proc = subprocess.run(["bash", str(START)], capture_output=True, text=True, timeout=900)
    if proc.returncode == 3:
        pytest.skip(f"Slurm cannot be installed here: {proc.stderr.strip()}")
    assert proc.returncode == 0, f"{START.name} failed:\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}"


def _config(root: Path) -> dict:
    mirror = root / "cmu"
    (mirror / "16").mkdir(parents=True)
    (mirror / "16/16.asf").write_bytes((WALK / "16.asf").read_bytes())
    for trial in TRIALS:
        cut_amc(WALK / f"16_{trial}.amc", mirror / f"16/16_{trial}.amc")
    cfg = tiny_config(mirror, distance={"shards": 2})
    del cfg["studies"]  # the walk's stages only: each Slurm job costs ~10-40 s
    return cfg


def _on_slurm(wd: Path, *args: str, account: str = ACCOUNT) -> subprocess.Popen:
    """The README's cluster command, with the account and partition set the documented way;
    ``--max-threads 2``: the test node has 2 CPUs (a job asking for more would pend forever)."""
    cmd = [sys.executable, "-m", "snakemake", "-s", str(SNAKEFILE), "-d", str(wd)]
    cmd += ["--profile", str(PROFILE), *args]
    cmd += ["--default-resources", f"slurm_account={account}", f"slurm_partition={PARTITION}"]
    cmd += ["--max-threads", "2", "--slurm-init-seconds-before-status-checks", "1"]
    log = open(wd / "snakemake.out", "w")  # the process's; closed at exit
    return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, text=True, env=_env())


def _squeue() -> list[tuple[str, str]]:
    out = subprocess.run(
        ["squeue", "-h", "-o", "%i %k"], capture_output=True, text=True, check=True
    ).stdout
    return [tuple(line.split(None, 1)) for line in out.splitlines() if " " in line]


def _cancel_first_shard(cancelled: list[str], done: threading.Event) -> None:
    """scancel the first distance shard job Slurm holds (pending or running)."""
    while not done.is_set():
        for jobid, comment in _squeue():
            if comment.startswith("rule_distances_shard"):
                subprocess.run(["scancel", jobid], check=True)
                cancelled.append(jobid)
                return
        time.sleep(0.5)


def _files(root: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()
    }


def test_the_readme_cluster_command_on_slurm_gives_the_local_outputs(
    slurm: None, tmp_path: Path
) -> None:
    cfg = _config(tmp_path)
    wd, local = tmp_path / "slurm", tmp_path / "local"
    _write_config(wd, cfg)
    _write_config(local, cfg)
    t0 = time.monotonic()
    run = _on_slurm(wd, "all")
    cancelled: list[str] = []
    done = threading.Event()
    canceller = threading.Thread(target=_cancel_first_shard, args=(cancelled, done))
    canceller.start()
    try:
        snakemake(local, "all", timeout=900)  # the reference, while Slurm works
        rc = run.wait(timeout=1200)
    finally:
        done.set()
        canceller.join()
        if run.poll() is None:
            run.kill()
    out = (wd / "snakemake.out").read_text()
    wall = time.monotonic() - t0
    assert rc == 0, out[-4000:]
    print(f"Slurm run: {wall:.0f} s")

    # every job through sbatch, the conversions grouped, the cancelled shard once more
    logs = re.findall(r"submitted with SLURM jobid (\d+) \(log: ([^)]+)\)", out)
    kinds = collections.Counter(
        Path(p).relative_to(wd / ".snakemake/slurm_logs").parts[0] for _, p in logs
    )
    assert kinds == SUBMITTED, out[-4000:]
    assert len(cancelled) == 1 and cancelled[0] in {j for j, _ in logs}
    assert re.search(rf"SLURM-job '{cancelled[0]}' failed, SLURM status is: 'CANCELLED", out)
    assert "Trying to restart job" in out
    # Slurm's own logs kept on success (the profile's slurm-keep-successful-logs)
    for jobid, path in logs:
        if jobid not in cancelled:
            assert Path(path).is_file(), path
    # cpus_per_task is the rule's threads (capped by --max-threads): the shards ask for 2 CPUs,
    # the conversions' group 2 (its two clips side by side), every other job 1
    cpus = subprocess.run(
        ["sacct", "-X", "-n", "-P", "-o", "JobID,ReqCPUS", "-j", ",".join(j for j, _ in logs)],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    req = dict(line.split("|") for line in cpus.split())
    for jobid, path in logs:
        two = "distances_shard" in path or "group_convert" in path
        assert req[jobid] == ("2" if two else "1"), (path, req[jobid])

    # byte-identical to the local run
    ours, theirs = _files(wd / "results"), _files(local / "results")
    assert sorted(ours) == sorted(theirs)
    for name, data in theirs.items():
        assert ours[name] == data, name

    # a submission refused (unknown account) leaves the good cached output in place
    segments = (wd / "results/tiny/segments.h5").read_bytes()
    refused = _on_slurm(wd, "results/tiny/segments.h5", "--forcerun", "segment", account="nosuch")
    assert refused.wait(timeout=600) != 0
    out = (wd / "snakemake.out").read_text()
    assert "nosuch" in out and "invalid" in out, out[-3000:]
    assert (wd / "results/tiny/segments.h5").read_bytes() == segments
