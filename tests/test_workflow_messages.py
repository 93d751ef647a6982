"""What a person reads when a run stops (mgpipe.workflow.messages): the last lines are the failing
stage's one ERROR line and what to do next; Ctrl-C reads as "interrupted"; a stale lock says what
to run; `python -m mgpipe.workflow check` names a bad config file's line.

The first tests drive the filter with records shaped as Snakemake's; the ones marked slow run
Snakemake on short cuts of the embedded walks."""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import WALK
from test_workflow import SNAKEFILE, _env, cut_amc, snakemake, write_config

from mgpipe.workflow import messages
from mgpipe.workflow.__main__ import main as workflow_main
from mgpipe.workflow.messages import (
    INTERRUPTED,
    RunMessages,
    error_line,
    lock_message,
    write_run_record,
)


def record(msg: str, level: int = logging.ERROR, **extra) -> logging.LogRecord:
    r = logging.LogRecord(messages.LOGGER, level, __file__, 1, msg, (), None)
    for k, v in extra.items():
        setattr(r, k, v)
    return r


def test_a_workflow_error_is_one_error_line_and_what_to_do(tmp_path: Path) -> None:
    m = RunMessages()
    m.raised.append("dataset 'broken': missing .asf: nowhere/16.asf matches no file")
    r = record(
        "InputFunctionException in rule segment in file …, line 26:\nError:\n  WorkflowError:\n"
        "    dataset 'broken': missing .asf: nowhere/16.asf matches no file\nWildcards:\n  ds=x\n"
        "Traceback:\n  File …",
        event="error",
    )
    assert m.filter(r)
    lines = r.getMessage().splitlines()
    assert lines[0] == "ERROR dataset 'broken': missing .asf: nowhere/16.asf matches no file"
    assert lines[1].startswith("Nothing was run: fix what the ERROR line names") and len(lines) == 2


def test_a_failed_job_ends_the_run_with_its_error_line_and_log(tmp_path: Path) -> None:
    log = tmp_path / "convert.log"
    log.write_text("some progress\nERROR src/bad.amc:41: expected a number, found 'x'\n")
    m = RunMessages()
    assert not m.filter(record("RuleException:\nCalledProcessError in file …", event="error"))
    assert m.filter(record("Error in rule convert", event="job_error", rule_name="convert",
                           log=[str(log)]))  # fmt: skip
    assert not m.filter(record("Exiting because a job execution failed. Look above for error"))
    lines = m.summary([str(tmp_path / "run.log")])
    assert lines[0] == "ERROR src/bad.amc:41: expected a number, found 'x'"
    assert lines[1].startswith(f"1 job failed (convert: {log}). Fix what the ERROR line above")
    assert "rerun the same command" in lines[1] and "full log:" in lines[1]
    m.ended = True  # after the summary: Snakemake's repetition of the failure is held back
    assert not m.filter(record("Complete log(s): …", logging.INFO))
    assert not m.filter(record("WorkflowError:\nAt least one job did not complete successfully."))
    assert m.filter(record("some other failure while shutting down"))


def test_an_interrupted_run_is_not_a_failure() -> None:
    m = RunMessages()
    assert m.filter(record("Terminating processes on user request, this might take some time.",
                           logging.INFO))  # fmt: skip
    assert not m.filter(record("Error in rule synthesize", event="job_error", rule_name="s"))
    assert m.summary() == [INTERRUPTED]
    assert INTERRUPTED.startswith("interrupted: rerun the same command to finish")


def test_error_line_of_a_log(tmp_path: Path) -> None:
    (tmp_path / "a.log").write_text("dataset 'b': missing .asf\n")
    assert error_line(tmp_path / "a.log") == "ERROR dataset 'b': missing .asf"
    (tmp_path / "b.log").write_text("x\nERROR f:1: bad\nWARNING later\n")
    assert error_line(tmp_path / "b.log") == "ERROR f:1: bad"
    assert error_line(tmp_path / "none.log") is None


def test_a_lock_says_whether_its_run_is_gone(tmp_path: Path) -> None:
    assert "If no snakemake is running here" in lock_message(tmp_path)
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    (tmp_path / messages.RUN_RECORD).parent.mkdir()
    (tmp_path / messages.RUN_RECORD).write_text(f'{{"pid": {proc.pid}, "started": "then"}}')
    msg = lock_message(tmp_path)
    assert f"found a stale lock: snakemake pid {proc.pid} (started then)" in msg
    assert "run `snakemake --unlock`" in msg and "\n" not in msg
    write_run_record(tmp_path)  # this process: alive, but not a snakemake
    assert "stale lock" in lock_message(tmp_path)


def test_check_names_the_file_and_line_of_a_configfile(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("datasets:\n  walk: {asf: a.asf\n  amc: [b]\n")
    typo = tmp_path / "typo.yaml"
    typo.write_text("segment: {lenght: 3}\n")
    good = tmp_path / "good.yaml"
    good.write_text("synthesis: {seed: 3}\n")
    assert workflow_main(["check", str(bad), str(typo), str(good)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith(f"ERROR {bad}:3: expected valid YAML")
    assert err[1].startswith(f"ERROR {typo}: segment: unknown key 'lenght'; did you mean 'length'?")
    assert workflow_main(["check", str(good)]) == 0


# --------------------------------------------------------------------------------------------
# Snakemake itself


def _tiny(wd: Path, **over) -> None:
    clips = wd / "clips"
    for trial in (21, 22):
        cut_amc(WALK / f"16_{trial}.amc", clips / f"16_{trial}.amc")
    cfg = {
        "datasets": {"tiny": {"asf": str(WALK / "16.asf"), "amc": [str(clips / "*.amc")]}},
        "synthesis": {"frames": 300, "seed": 0},
        "studies": {},
        "paths": {},
        "path_studies": {},
    }
    cfg.update(over)
    write_config(wd, cfg)


def _last_lines(proc: subprocess.CompletedProcess, n: int) -> list[str]:
    return [ln for ln in proc.stderr.splitlines() if ln.strip()][-n:]


@pytest.mark.slow
def test_a_config_typo_ends_with_its_line_and_the_nearest_key(tmp_path: Path) -> None:
    _tiny(tmp_path)
    proc = snakemake(tmp_path, "results/tiny.amc", "--config", "segmnt={length: 3}", check=False)
    assert proc.returncode != 0
    first, last = _last_lines(proc, 2)
    assert first.startswith("ERROR config (config.yaml, --configfile or --config): (top level): ")
    assert "unknown key 'segmnt'; did you mean 'segment'?" in first
    assert last.startswith("Nothing was run") and "Traceback" not in proc.stderr


@pytest.mark.slow
def test_a_failing_job_ends_with_its_error_line(tmp_path: Path) -> None:
    _tiny(tmp_path)
    amc = tmp_path / "clips/16_22.amc"
    lines = amc.read_text().splitlines()
    lines[40] = "lfemur not-a-number 1 2"
    amc.write_text("\n".join(lines) + "\n")
    proc = snakemake(tmp_path, "results/tiny/segments.h5", check=False)
    assert proc.returncode != 0
    error, todo = _last_lines(proc, 2)
    assert error == f"ERROR {amc}:41: expected a number for lfemur, found 'not-a-number'"
    assert todo.startswith("1 job failed (convert: logs/tiny/convert/16_22.log). Fix what")
    assert "CalledProcessError" not in proc.stderr
    assert "At least one job did not complete" not in proc.stderr


@pytest.mark.slow
def test_ctrl_c_reads_as_interrupted_and_a_kill_9_lock_says_what_to_run(tmp_path: Path) -> None:
    _tiny(tmp_path, synthesis={"frames": 60_000, "seed": 0})  # seconds: Ctrl-C lands in it
    started = tmp_path / "logs/tiny/synthesize.log"

    def start() -> subprocess.Popen:
        cmd = [sys.executable, "-m", "snakemake", "-s", str(SNAKEFILE), "-d", str(tmp_path)]
        proc = subprocess.Popen(
            [*cmd, "-c1", "results/tiny.amc"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=_env(),
            start_new_session=True,  # its own process group, as a terminal's foreground job
            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
        )
        deadline = time.monotonic() + 300
        while not started.exists() and time.monotonic() < deadline:
            time.sleep(0.02)
        assert proc.poll() is None, "the run ended before it could be stopped"
        return proc

    proc = start()
    os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C: to snakemake and its running job alike
    _, err = proc.communicate(timeout=120)
    tail = [ln for ln in err.splitlines() if ln.strip()]
    assert tail[-1] == INTERRUPTED, tail[-6:]
    assert not any(ln.startswith("Error in rule") for ln in tail)
    assert not (tmp_path / "results/tiny.amc").exists()

    started.unlink()
    proc = start()
    pid = proc.pid
    os.killpg(proc.pid, signal.SIGKILL)  # kill -9 (and its jobs): the lock stays behind
    proc.communicate(timeout=60)
    rerun = snakemake(tmp_path, "results/tiny.amc", check=False)
    assert rerun.returncode != 0
    (last,) = _last_lines(rerun, 1)
    assert last.startswith(f"ERROR {tmp_path.resolve()}: expected a folder no other snakemake")
    assert f"found a stale lock: snakemake pid {pid}" in last and "snakemake --unlock" in last
    snakemake(tmp_path, "--unlock")
    write_config(tmp_path, {**_read(tmp_path), "synthesis": {"frames": 300, "seed": 0}})
    snakemake(tmp_path, "results/tiny.amc")
    assert (tmp_path / "results/tiny.amc").stat().st_size > 0


def _read(wd: Path) -> dict:
    import yaml

    return yaml.safe_load((wd / "config.yaml").read_text())
