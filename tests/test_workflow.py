"""The Snakemake workflow: targets, caching (what a change reruns), bad input, studies, report,
cluster.

Runs the real workflow on short cuts (160 frames) of the embedded clips (data/walk, CMU subject
16) served from a local folder laid out like the CMU site, so the fetch rule runs too and nothing
reaches the network; nothing here needs ../shared. Most checks are dry runs (``-n``) against one
full build.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from conftest import FIXTURES, REPO, WALK

pytestmark = pytest.mark.slow  # runs Snakemake: the fast tier (-m 'not slow') leaves it out

SNAKEFILE = REPO / "Snakefile"
AFTER_SYNTHESIS = {"synthesize", "metrics", "render", "viewer", "overview", "all"}


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env.setdefault("MPLBACKEND", "Agg")
    return env


def snakemake(
    workdir: Path, *args: str, check: bool = True, timeout: float = 300
) -> subprocess.CompletedProcess:
    cmd = [
        sys.executable,
        "-m",
        "snakemake",
        "-s",
        str(SNAKEFILE),
        "-d",
        str(workdir),
        "-c2",
        *args,
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=_env(), timeout=timeout)
    if check and proc.returncode != 0:
        raise AssertionError(
            f"snakemake {' '.join(args)} failed ({proc.returncode}):\n{proc.stderr[-4000:]}"
        )
    return proc


def planned(workdir: Path, *args: str) -> dict[str, int]:
    """Rule → job count of a dry run (empty when there is nothing to do)."""
    proc = snakemake(workdir, "-n", *args)
    out = proc.stdout + proc.stderr
    if "Nothing to be done" in out:
        return {}
    table = out.split("Job stats:", 1)[1]
    jobs = {}
    for line in table.splitlines()[3:]:
        parts = line.split()
        if len(parts) != 2 or parts[0] == "total":
            break
        jobs[parts[0]] = int(parts[1])
    return jobs


def write_config(workdir: Path, cfg: dict) -> None:
    workdir.mkdir(parents=True, exist_ok=True)
    (workdir / "config.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))


TRIALS = [21, 22]  # the two shortest walks; a third (58) is added by a test
CUT = 160  # frames kept of each clip: enough for 5 segments of L=30


def cut_amc(src: Path, dest: Path, frames: int = CUT) -> Path:
    """The first ``frames`` frames of an AMC (header kept), written to ``dest``."""
    out, n = [], 0
    for line in src.read_text().splitlines():
        if line.strip().isdigit():
            n += 1
            if n > frames:
                break
        out.append(line)
    dest.parent.mkdir(parents=True, exist_ok=True)
    dest.write_text("\n".join(out) + "\n")
    return dest


def tiny_config(mirror: Path, **over) -> dict:
    cfg = {
        "datasets": {"tiny": {"cmu": {"subject": 16, "trials": TRIALS}}},
        "cmu_mirror": str(mirror),
        "segment": {"length": 30, "blend": 10},
        "synthesis": {"frames": 600, "seed": 0},
        "studies": {
            "blend": {
                "dataset": "tiny",
                "grid": {"segment.blend": [5, 10], "synthesis.seed": [0, 1]},
            }
        },
    }
    cfg.update(over)
    return cfg


@pytest.fixture(scope="module")
def mirror(tmp_path_factory) -> Path:
    """A local CMU mirror ({subject}/{subject}.asf, …_{trial:02d}.amc) of cut embedded clips."""
    root = tmp_path_factory.mktemp("cmu")
    (root / "16").mkdir()
    (root / "16/16.asf").write_bytes((WALK / "16.asf").read_bytes())
    for trial in TRIALS + [58]:
        cut_amc(WALK / f"16_{trial}.amc", root / f"16/16_{trial}.amc")
    return root


@pytest.fixture(scope="module")
def built(tmp_path_factory, mirror: Path) -> Path:
    """A workdir where `snakemake -c2 all` has run once on the tiny dataset."""
    wd = tmp_path_factory.mktemp("wf")
    write_config(wd, tiny_config(mirror))
    snakemake(wd, "all")
    return wd


# --------------------------------------------------------------------------------------------
# targets


def test_all_builds_every_stage_output(built: Path) -> None:
    r = built / "results"
    for rel in [
        "tiny.amc",
        "tiny/path.tsv",
        "tiny/clips/16_21.h5",
        "tiny/clips/16_22.h5",
        "tiny/segments.h5",
        "tiny/distances.h5",
        "tiny/graph.graphml",
        "tiny/graph.json",
        "tiny/metrics.json",
    ]:
        assert (r / rel).stat().st_size > 0, rel
    assert (r / "tiny/tiny.gif").read_bytes()[:6] == b"GIF89a"
    assert sorted(p.name for p in (r / "tiny/plots").glob("*.png")) == [
        "clips.png",
        "contacts.png",
        "distances.png",
        "graph.png",
        "trajectory.png",
        "transitions.png",
        "turning.png",
    ]
    # fetched from the mirror, recorded, and the clip HDF5 carries the AMC's sha256
    manifest = (built / "resources/cmu/16/SHA256SUMS").read_text()
    import h5py

    with h5py.File(r / "tiny/clips/16_21.h5") as h5:
        assert f"{h5.attrs['source_sha256']}  16_21.amc" in manifest
    # every job left a log and a benchmark
    assert (built / "logs/tiny/segment.log").exists()
    assert (built / "logs/tiny/segment.benchmark.tsv").exists()
    header = (r / "tiny/path.tsv").read_text().splitlines()[0].split("\t")
    assert header == [
        "step",
        "node",
        "clip",
        "source_start",
        "source_stop",
        "output_start",
        "output_stop",
        "transition",
        "subject",
        "mirrored",
        "blend",
        "cleanup_frames",
        "cleanup_max_deg",
    ]


def test_nothing_changed_runs_nothing(built: Path) -> None:
    assert planned(built, "all") == {}
    assert planned(built, "tiny") == {}  # the dataset's own target rule: the same files


def test_a_dataset_target_rule_builds_that_dataset(built: Path) -> None:
    assert planned(built, "tiny", "--forcerun", "convert") == {
        "convert": 2,
        "segment": 1,
        "distances": 1,
        "graph": 1,
        "tiny": 1,
    } | {r: 1 for r in AFTER_SYNTHESIS - {"all"}}


# --------------------------------------------------------------------------------------------
# caching: a change reruns exactly what depends on it


def test_seed_reruns_only_synthesis_onwards(built: Path) -> None:
    assert set(planned(built, "all", "--config", "synthesis={seed: 5}")) == AFTER_SYNTHESIS


def test_frames_given_as_string_is_coerced_and_reruns_synthesis(built: Path) -> None:
    # --config values arrive as YAML strings; 600 (the built value) as a string must not rerun
    assert planned(built, "all", "--config", "synthesis={frames: 600}") == {}
    assert set(planned(built, "all", "--config", "synthesis={frames: 700}")) == AFTER_SYNTHESIS


def test_threshold_reruns_graph_onwards_not_distances(built: Path) -> None:
    jobs = planned(built, "all", "--config", "graph={threshold: 5.5}")
    assert set(jobs) == {"graph"} | AFTER_SYNTHESIS


def test_segment_length_reruns_segmentation_onwards_not_convert(built: Path) -> None:
    jobs = planned(built, "all", "--config", "segment={length: 40}")
    assert set(jobs) == {"segment", "distances", "graph"} | AFTER_SYNTHESIS


def test_adding_a_clip_converts_only_that_clip(built: Path) -> None:
    jobs = planned(
        built, "all", "--config", "datasets={tiny: {cmu: {subject: 16, trials: [21, 22, 58]}}}"
    )
    assert jobs.get("fetch_amc") == 1 and jobs.get("convert") == 1
    assert "fetch_asf" not in jobs
    assert set(jobs) == {"fetch_amc", "convert", "segment", "distances", "graph"} | AFTER_SYNTHESIS


def test_a_real_rerun_after_a_seed_change_keeps_upstream_files(built: Path, tmp_path: Path) -> None:
    before = {p: p.stat().st_mtime_ns for p in (built / "results/tiny").glob("*.h5")}
    amc = (built / "results/tiny.amc").read_bytes()
    snakemake(built, "results/tiny.amc", "--config", "synthesis={seed: 7}")
    assert {p: p.stat().st_mtime_ns for p in before} == before
    assert (built / "results/tiny.amc").read_bytes() != amc
    snakemake(built, "results/tiny.amc", "--config", "synthesis={seed: 0}")
    assert (built / "results/tiny.amc").read_bytes() == amc  # same seed ⇒ same bytes


# --------------------------------------------------------------------------------------------
# bad input: one clear message before any job runs


def _fails_at_parse(wd: Path, *args: str) -> str:
    proc = snakemake(wd, "all", *args, check=False)
    assert proc.returncode != 0
    assert not (wd / "results").exists() and not (wd / "resources").exists()
    return proc.stdout + proc.stderr


def test_schema_violation_names_the_key(tmp_path: Path, mirror: Path) -> None:
    write_config(tmp_path, tiny_config(mirror))
    out = _fails_at_parse(tmp_path, "--config", "segment={length: abc}")
    assert "segment.length: 'abc' is not of type 'integer'" in out
    out = _fails_at_parse(tmp_path, "--config", "graph={threshold: high}")
    assert "graph.threshold: 'high' is none of: number > 0; 'auto'" in out
    out = _fails_at_parse(tmp_path, "--config", "segment={length: 8}")  # Nb=10 > L=8
    assert "segment.blend (Nb=10) must not exceed segment.length (L=8)" in out


def test_dataset_with_no_files(tmp_path: Path) -> None:
    write_config(
        tmp_path,
        {"datasets": {"empty": {"asf": str(WALK / "16.asf"), "amc": [str(tmp_path / "no/*.amc")]}}},
    )
    out = _fails_at_parse(tmp_path)
    assert "dataset 'empty': no files:" in out and "matches no file" in out


def test_missing_asf(tmp_path: Path) -> None:
    amc = WALK / "16_21.amc"
    write_config(
        tmp_path, {"datasets": {"w": {"asf": str(tmp_path / "16.asf"), "amc": [str(amc)]}}}
    )
    assert "dataset 'w': missing .asf:" in _fails_at_parse(tmp_path)


def test_mixed_skeletons(tmp_path: Path, mirror: Path) -> None:
    amcs = [str(mirror / "16/*.amc"), str(FIXTURES / "tiny.amc")]
    write_config(tmp_path, {"datasets": {"mix": {"asf": str(WALK / "16.asf"), "amc": amcs}}})
    out = _fails_at_parse(tmp_path)
    assert "dataset 'mix': mixed skeletons:" in out and "tiny.amc" in out


def test_datasets_dir_folder_with_two_skeletons(tmp_path: Path, mirror: Path) -> None:
    sub = tmp_path / "sets" / "two"
    sub.mkdir(parents=True)
    for name in ("16.asf", "16_21.amc"):
        (sub / name).symlink_to(mirror / "16" / name)
    (sub / "other.ASF").symlink_to(FIXTURES / "tiny.asf")
    write_config(tmp_path / "wd", {"datasets": {}})
    out = _fails_at_parse(tmp_path / "wd", "--config", f"datasets_dir={tmp_path / 'sets'}")
    assert "dataset 'two': mixed skeletons:" in out and "2 .asf files" in out


def test_extension_case_is_ignored(tmp_path: Path, mirror: Path) -> None:
    folder = tmp_path / "clips"
    folder.mkdir()
    (folder / "walker.ASF").symlink_to(mirror / "16/16.asf")
    (folder / "walk_a.AMC").symlink_to(mirror / "16/16_21.amc")
    (folder / "walk_b.Amc").symlink_to(mirror / "16/16_22.amc")
    write_config(
        tmp_path,
        {"datasets": {"w": {"asf": str(folder / "walker.asf"), "amc": [str(folder / "*.amc")]}}},
    )
    proc = snakemake(tmp_path, "-n", "results/w/segments.h5")
    assert "walker.ASF" in proc.stdout and "walk_b.Amc" in proc.stdout
    assert planned(tmp_path, "results/w/segments.h5") == {"convert": 2, "segment": 1}


def test_unreachable_mirror_fails_fast_with_one_clear_line(tmp_path: Path, mirror: Path) -> None:
    import socket

    with socket.socket() as s:  # a port nobody listens on: what an offline mirror looks like
        s.bind(("127.0.0.1", 0))
        url = f"http://127.0.0.1:{s.getsockname()[1]}/subjects"
    write_config(tmp_path, tiny_config(mirror, cmu_mirror=url))
    t0 = time.monotonic()
    proc = snakemake(tmp_path, "results/tiny.amc", check=False)
    assert proc.returncode != 0 and time.monotonic() - t0 < 60
    errors = sorted({ln for ln in proc.stderr.splitlines() if ln.startswith("ERROR ")})
    assert errors == [
        f"ERROR {url}/16/16.asf: expected a reachable CMU mirror, found no connection "
        "(Connection refused); offline, point cmu_mirror at a local copy laid out as "
        "{subject}/{subject}.asf and {subject}/{subject}_{trial:02d}.amc "
        "(e.g. snakemake --config cmu_mirror=/path/to/cmu)"
    ]
    assert not (tmp_path / "resources/cmu/16/16.asf").exists()


def test_failed_job_leaves_no_output_and_says_why(tmp_path: Path, mirror: Path) -> None:
    lines = (mirror / "16/16_21.amc").read_text().splitlines()
    (tmp_path / "src").mkdir()
    (tmp_path / "src/good.amc").write_text("\n".join(lines) + "\n")
    lines[40] = "lfemur not-a-number 1 2"
    (tmp_path / "src/bad.amc").write_text("\n".join(lines) + "\n")
    write_config(
        tmp_path / "wd",
        {"datasets": {"d": {"asf": str(WALK / "16.asf"), "amc": [str(tmp_path / "src/*.amc")]}}},
    )
    proc = snakemake(tmp_path / "wd", "--keep-going", "results/d/segments.h5", check=False)
    assert proc.returncode != 0
    assert (tmp_path / "wd/results/d/clips/good.h5").exists()
    assert not (tmp_path / "wd/results/d/clips/bad.h5").exists()
    assert not list((tmp_path / "wd/results/d/clips").glob(".*.tmp"))
    assert "ERROR " in proc.stderr and "bad.amc:41" in proc.stderr  # the stage's own line, shown


# --------------------------------------------------------------------------------------------
# a broken dataset blocks only the targets that need it


def _with_broken(mirror: Path) -> dict:
    cfg = tiny_config(mirror)
    cfg["datasets"]["broken"] = {"asf": "nowhere/16.asf", "amc": ["nowhere/*.amc"]}
    return cfg


BROKEN = "dataset 'broken': missing .asf: nowhere/16.asf matches no file"


def test_a_broken_dataset_blocks_only_its_own_targets(tmp_path: Path, mirror: Path) -> None:
    wd = tmp_path / "wd"
    write_config(wd, _with_broken(mirror))
    assert planned(wd, "results/tiny.amc")["synthesize"] == 1  # the working dataset plans
    proc = snakemake(wd, "-n", "results/broken.amc", check=False)
    assert proc.returncode != 0 and BROKEN in proc.stdout + proc.stderr
    assert not (wd / "results").exists()


def test_all_fails_naming_the_broken_dataset_and_keep_going_builds_the_rest(
    tmp_path: Path, mirror: Path
) -> None:
    write_config(tmp_path, _with_broken(mirror))
    proc = snakemake(tmp_path, "all", check=False)
    assert proc.returncode != 0 and BROKEN in proc.stderr
    proc = snakemake(tmp_path, "--keep-going", "all", check=False)
    assert proc.returncode != 0 and BROKEN in proc.stderr
    for rel in ("tiny.amc", "tiny/metrics.json", "tiny/tiny.gif"):
        assert (tmp_path / "results" / rel).stat().st_size > 0
    assert not (tmp_path / "results/broken").exists() or not list(
        (tmp_path / "results/broken").iterdir()
    )


def test_another_workdir_with_a_configfile(tmp_path: Path, mirror: Path) -> None:
    """snakemake -d DIR --configfile FILE: relative paths resolve against DIR, as documented;
    the repository's config.yaml is not read, nothing the targets do not use is checked."""
    wd = tmp_path / "elsewhere"
    cut_amc(mirror / "16/16_21.amc", wd / "clips/a.amc")
    cut_amc(mirror / "16/16_22.amc", wd / "clips/b.amc")
    (wd / "skel.asf").write_bytes((mirror / "16/16.asf").read_bytes())
    cfg = tmp_path / "my.yaml"
    cfg.write_text(
        yaml.safe_dump(
            {
                "datasets": {
                    "mine": {"asf": "skel.asf", "amc": ["clips/*.amc"]},
                    "broken": {"asf": "nowhere.asf", "amc": ["nowhere/*.amc"]},
                },
                "synthesis": {"frames": 300},
            }
        )
    )
    snakemake(wd, "results/mine.amc", "--configfile", str(cfg))
    assert (wd / "results/mine.amc").stat().st_size > 0


def test_clip_names_that_cannot_be_wildcards_or_options(tmp_path: Path, mirror: Path) -> None:
    src = tmp_path / "src"
    cut_amc(mirror / "16/16_21.amc", src / "-dash.amc")  # a leading '-': handled
    write_config(
        tmp_path / "ok",
        {"datasets": {"d": {"asf": str(WALK / "16.asf"), "amc": [str(src / "*.amc")]}}},
    )
    snakemake(tmp_path / "ok", "results/d/clips/-dash.h5")
    assert (tmp_path / "ok/results/d/clips/-dash.h5").stat().st_size > 0
    cut_amc(mirror / "16/16_22.amc", src / "br{ace}.amc")  # braces: refused, naming the file
    write_config(
        tmp_path / "bad",
        {"datasets": {"d": {"asf": str(WALK / "16.asf"), "amc": [str(src / "*.amc")]}}},
    )
    out = _fails_at_parse(tmp_path / "bad")
    assert "dataset 'd': clip file" in out and "br{ace}.amc" in out and "rename" in out


def test_bad_yaml_in_the_config_names_the_file_and_line(tmp_path: Path) -> None:
    (tmp_path / "config.yaml").write_text("datasets:\n  walk: {asf: a.asf\n  amc: [b]\n")
    out = _fails_at_parse(tmp_path)
    assert "config.yaml:3: expected valid YAML" in out


def test_interrupted_run_completes_on_rerun(tmp_path: Path, mirror: Path) -> None:
    # a long synthesis (50,000 frames: seconds), so Ctrl-C lands while it runs
    write_config(tmp_path, tiny_config(mirror, synthesis={"frames": 50_000, "seed": 0}))
    cmd = [
        sys.executable,
        "-m",
        "snakemake",
        "-s",
        str(SNAKEFILE),
        "-d",
        str(tmp_path),
        "-c1",
        "results/tiny.amc",
    ]
    proc = subprocess.Popen(
        cmd,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=_env(),
        start_new_session=True,  # its own process group, as a terminal's foreground job
        # Ctrl-C as a shell leaves it (an ignored SIGINT would be inherited, and Python then
        # installs no KeyboardInterrupt handler: seen once in the full suite)
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    started = tmp_path / "logs/tiny/synthesize.log"  # the shell opens it as the job starts
    deadline = time.monotonic() + 300
    while not started.exists() and time.monotonic() < deadline:
        time.sleep(0.02)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    # Ctrl-C as a terminal sends it: to snakemake and the running synthesis alike
    os.killpg(proc.pid, signal.SIGINT)
    proc.wait(timeout=60)
    assert not (tmp_path / "results/tiny.amc").exists()
    snakemake(tmp_path, "results/tiny.amc")
    assert (tmp_path / "results/tiny.amc").stat().st_size > 0
    assert planned(tmp_path, "results/tiny.amc") == {}


# --------------------------------------------------------------------------------------------
# batch, studies, report, cluster


def test_datasets_dir_makes_one_dataset_per_subfolder(tmp_path: Path, mirror: Path) -> None:
    sets = tmp_path / "sets"
    for sub, files in {
        "16": {"16.asf": "16.asf", "16_21.amc": "16_21.amc", "16_22.amc": "16_22.amc"},
        "07": {"07-walk.asf": "16.asf", "07_05-walk.amc": "16_58.amc"},  # odd names too
    }.items():
        (sets / sub).mkdir(parents=True)
        for name, target in files.items():
            (sets / sub / name).symlink_to(mirror / "16" / target)
    (sets / "notes").mkdir()  # neither .asf nor .amc: not a dataset
    write_config(tmp_path / "wd", tiny_config(mirror))
    jobs = planned(tmp_path / "wd", "all", "--config", f"datasets_dir={sets}")
    # the folder's datasets replace the configured ones as `all`: 2 datasets, 3 clips, no fetch
    assert jobs["convert"] == 3 and jobs["segment"] == 2 and jobs["synthesize"] == 2
    assert "fetch_amc" not in jobs


def planned_options(workdir: Path, *args: str) -> dict[str, dict[str, str]]:
    """Stage → output → its options, from the shell commands a dry run plans (``-n -p``): the
    text between the command and ``--`` without the paths (``-o``, ``--path=``, ``--follow=``: a
    job's own ``follow.json``) and ``--threads=``."""
    proc = snakemake(workdir, "-n", "-p", *args)
    found: dict[str, dict[str, str]] = {}
    for line in proc.stdout.splitlines():
        m = re.search(r" -m mgpipe (\w[\w-]*) -o (\S+) (.*?) -- ", line)
        if m:
            skip = ("--path=", "--follow=", "--threads=")
            kept = [t for t in m[3].split() if not t.startswith(skip)]
            stage = m[1] + (" --follow" if "--follow=" in m[3] else "")
            found.setdefault(stage, {})[m[2]] = " ".join(kept)
    return found


def test_every_rule_kind_gives_a_stage_the_same_options(tmp_path: Path) -> None:
    """For the same values, a dataset's rules, a study point's, a path's and a path study
    point's plan the same options; graph.contact_aware reaches the path studies' graphs too (it
    once did not)."""
    cfg = {
        "datasets": {"w": {"asf": str(WALK / "16.asf"), "amc": [str(WALK / "16_2*.amc")]}},
        "segment": {"length": 30, "blend": 10},
        "graph": {"threshold": 4.5, "successor_factor": 6},
        "synthesis": {"frames": 600, "seed": 2, "foot_cleanup": "seams"},
        "paths": {"line": {"shape": "line", "size": 4}},
        "studies": {
            "s": {
                "dataset": "w",
                "grid": {"segment.blend": [10], "graph.threshold": [4.5], "synthesis.seed": [2]},
            }
        },
        "path_studies": {
            "p": {"dataset": "w", "grid": {"path": ["line"], "follow.horizon": [3]}},
        },
    }
    write_config(tmp_path, cfg)
    targets = ["results/w.amc", "results/w/paths/line.amc"]
    targets += ["results/studies/s/summary.tsv", "results/path_studies/p/summary.tsv"]
    for over in ([], ["--config", "graph={contact_aware: true}"]):
        found = planned_options(tmp_path, *over, "--", *targets)
        kinds = {
            "segment": 3,
            "distances": 3,
            "graph": 3,
            "synthesize": 2,
            "synthesize --follow": 2,
        }
        assert {stage: len(outs) for stage, outs in found.items() if stage in kinds} == kinds
        for stage in kinds:
            assert len(set(found[stage].values())) == 1, (stage, found[stage])
        graph = next(iter(found["graph"].values()))
        assert graph.startswith("--threshold=4.5 --successor-factor=6 --auto-degree=10")
        assert graph.endswith("--contact-aware") == bool(over), graph
        assert "--foot-cleanup=seams" in next(iter(found["synthesize --follow"].values()))


def test_study_runs_every_point_and_shares_upstream_stages(built: Path) -> None:
    snakemake(built, "results/studies/blend/summary.tsv")
    study = built / "results/studies/blend"
    rows = (study / "summary.tsv").read_text().splitlines()
    header = rows[0].split("\t")
    for col in [
        "segment_blend",
        "synthesis_seed",
        "nodes",
        "transitions",
        "scc_fraction",
        "transitions_per_min",
        "accel_max",
        "accel_p999",
        "skating",
        "clips_visited",
        "nodes_visited",
    ]:
        assert col in header
    assert len(rows) == 1 + 4
    assert sorted(r.split("\t")[header.index("segment_blend")] for r in rows[1:]) == [
        "10",
        "10",
        "5",
        "5",
    ]
    assert (study / "summary.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # two blend values → two segmentations; the seed varies below them and shares them
    assert (
        len(list(study.rglob("segments.h5"))) == 2 and len(list(study.rglob("graph.graphml"))) == 2
    )
    assert len(list(study.rglob("motion.amc"))) == 4
    # a new seed in the grid adds only synthesis and metrics per blend value, plus the summary
    jobs = planned(
        built,
        "results/studies/blend/summary.tsv",
        "--config",
        "studies={blend: {dataset: tiny, grid: "
        "{segment.blend: [5, 10], synthesis.seed: [0, 1, 2]}}}",
    )
    assert jobs == {"study_synthesize": 2, "study_metrics": 2, "study_summary": 1}


def test_report_is_self_contained_with_parameters(built: Path) -> None:
    snakemake(built, "--report", "results/report.html")
    html = (built / "results/report.html").read_text(errors="replace")
    assert "graph.json" in html and "metrics.json" in html
    assert "Nb = 10" in html or "Nb = 10 frames" in html  # the run's parameters, from the config
    assert "contact-aware no" in html and "mirrored clips no" in html and "prune yes" in html
    assert "prune True" not in html  # yes/no, not Python's True
    assert "overview.html" in html  # the motion that plays inside the report (issue 22 #3)
    assert not re.search(r'src="(?!data:)[^"]+\.(png|gif)"', html)  # embedded, not linked


def fake_submit(tmp_path: Path) -> tuple[Path, Path]:
    """(a stand-in for sbatch that runs each job script in its own background process and prints
    a job id, the file listing the scripts it was given)."""
    submitted = tmp_path / "submitted.txt"
    submit = tmp_path / "submit.sh"
    submit.write_text(f"""#!/usr/bin/env bash
jobscript="${{@: -1}}"
echo "$jobscript" >> {submitted}
nohup bash "$jobscript" > "$jobscript.out" 2>&1 &
echo $!
""")
    submit.chmod(0o755)
    return submit, submitted


def test_cluster_generic_runs_each_job_as_its_own_process(tmp_path: Path, mirror: Path) -> None:
    """Every non-local job goes through the submit script; only files pass between jobs."""
    wd = tmp_path / "wd"
    write_config(wd, tiny_config(mirror))
    submit, submitted = fake_submit(tmp_path)
    snakemake(
        wd,
        "--executor",
        "cluster-generic",
        "--cluster-generic-submit-cmd",
        str(submit),
        "--jobs",
        "2",
        "--latency-wait",
        "10",
        "--seconds-between-status-checks",
        "1",
        "results/tiny/graph.json",
    )
    lines = submitted.read_text().splitlines()
    assert (
        len(lines) == 5
    )  # convert ×2, segment, distances, graph; fetches run on the submitting host
    assert (wd / "results/tiny/graph.json").exists()
    assert planned(wd, "results/tiny/graph.json") == {}


def test_slurm_profile_is_a_valid_profile(tmp_path: Path, mirror: Path) -> None:
    """Every setting but the executor's own, by a dry run with the profile (the real Slurm run is
    tests/test_cluster_slurm.py): the account set the README's way keeps each rule's figures."""
    profile = yaml.safe_load((REPO / "workflow/profiles/slurm/config.yaml").read_text())
    assert profile.pop("executor") == "slurm"
    profile = {k: v for k, v in profile.items() if not k.startswith("slurm-")}
    (tmp_path / "profile").mkdir()
    (tmp_path / "profile/config.yaml").write_text(yaml.safe_dump(profile))
    write_config(tmp_path / "wd", tiny_config(mirror))
    args = ["--profile", str(tmp_path / "profile"), "-n", "all"]
    proc = snakemake(tmp_path / "wd", *args, "--default-resources", "slurm_account=acct")
    jobs = proc.stdout.split("rule ")
    distances = next(j for j in jobs if j.startswith("distances:"))
    assert "slurm_account=acct" in distances
    # the rule's own figures stay (mgpipe.workflow.resources; <TBD> until the input exists)
    assert "mem_mb=" in distances and "runtime=" in distances
