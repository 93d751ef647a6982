"""Caches and interruptions (issue 11): temp files a killed process left beside an output are
removed by the next successful write of it; Ctrl-C during convert's HDF5 write is not swallowed
(exit 130, nothing written, no "Exception ignored" trace)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from hostile import FIXTURES, walk_amc

from mgpipe.cli.main import main

pytestmark = pytest.mark.slow  # runs Snakemake: the fast tier (-m 'not slow') leaves it out


def test_stale_temp_files_are_removed_by_the_next_write(tmp_path: Path) -> None:
    from mgpipe.io.atomic import stale_temp_files

    out = tmp_path / "c.h5"
    dead = 2**22 + 12345  # above Linux's default pid_max: no such process
    stale = [tmp_path / f".c.h5.{dead}.abcdefgh.tmp", tmp_path / ".c.h5.k2j4h5g6.tmp"]
    kept = [
        tmp_path / f".c.h5.{os.getpid()}.zzzzzzzz.tmp",  # a live writer (this process)
        tmp_path / f".c.h5x.{dead}.abcdefgh.tmp",  # another output's
        tmp_path / ".c.h5.notes.tmp",  # not ours
        tmp_path / "c.h5.abcdefgh.tmp",
    ]
    for p in stale + kept:
        p.write_text("x")
    assert sorted(stale_temp_files(out)) == sorted(stale)
    assert (
        main(["convert", str(FIXTURES / "tiny.asf"), str(FIXTURES / "tiny.amc"), "-o", str(out)])
        == 0
    )
    assert out.exists()
    assert not any(p.exists() for p in stale)
    assert all(p.exists() for p in kept)


def test_a_failed_write_keeps_other_writers_temp_files(tmp_path: Path, capsys) -> None:
    """Only a successful write cleans up (a failing one must not touch anything else)."""
    stale = tmp_path / ".c.h5.k2j4h5g6.tmp"
    stale.write_text("x")
    bad = tmp_path / "bad.amc"
    bad.write_text(":FULLY-SPECIFIED\n1\nroot x\n")
    assert (
        main(["convert", str(FIXTURES / "tiny.asf"), str(bad), "-o", str(tmp_path / "c.h5")]) == 2
    )
    assert stale.exists()


PROBE = textwrap.dedent(
    """
    import os, signal, sys
    import h5py
    from mgpipe.cli.main import main

    # Ctrl-C {delay} s after the HDF5 file is created: inside h5py's work, where a
    # KeyboardInterrupt used to be swallowed ("Exception ignored") and the output kept
    real = h5py.File.__init__
    def init(self, *a, **k):
        real(self, *a, **k)
        signal.setitimer(signal.ITIMER_REAL, {delay})
    h5py.File.__init__ = init
    signal.signal(signal.SIGALRM, lambda *a: os.kill(os.getpid(), signal.SIGINT))
    sys.exit(main(["convert", sys.argv[1], sys.argv[2], "-o", sys.argv[3]]))
    """
)


@pytest.mark.parametrize("delay", [0.001, 0.01, 0.03])
def test_ctrl_c_during_the_hdf5_write_is_not_swallowed(tmp_path: Path, delay: float) -> None:
    amc = tmp_path / "long.amc"
    amc.write_text(walk_amc(60_000, 0.0, 0.2))
    out = tmp_path / "c.h5"
    r = subprocess.run(
        [sys.executable, "-c", PROBE.format(delay=delay), str(FIXTURES / "tiny.asf"), amc, out],
        capture_output=True,
        text=True,
    )
    assert "Exception ignored" not in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert r.returncode == 130, (r.returncode, r.stderr)
    assert r.stderr.strip() == "ERROR mgpipe convert: interrupted; no partial output is left"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["long.amc"]
