"""The HDF5 clip store and the convert/export/info commands, on every real clip (embedded and
shared)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import DATA, FIXTURES, data_path, dataset_files

from mgpipe.cli.main import main
from mgpipe.io.amc import parse_amc, write_amc
from mgpipe.io.asf import parse_asf
from mgpipe.io.store import convert, read_clip
from mgpipe.io.textinput import file_sha256


def shared_pairs() -> list[tuple[Path, Path]]:
    """(asf, amc) for every clip in ../shared/data: one skeleton per folder."""
    pairs = []
    for folder in sorted(p.parent for p in DATA.rglob("*") if p.suffix.lower() == ".asf"):
        asf = [p for p in folder.iterdir() if p.suffix.lower() == ".asf"]
        if len(asf) != 1:
            continue
        pairs += [(asf[0], amc) for amc in sorted(folder.iterdir()) if amc.suffix.lower() == ".amc"]
    return pairs


@pytest.mark.slow
@pytest.mark.parametrize("where", ["walk", "shared"])
def test_every_real_clip_converts_and_round_trips(tmp_path, where):
    """Every clip of the embedded walk (16) and of ../shared/data (159)."""
    if where == "walk":
        asf, amcs = dataset_files("walk")
        pairs = [(asf, amc) for amc in amcs]
        assert len(pairs) == 16
    else:
        data_path()
        pairs = shared_pairs()
        assert (
            len(pairs) == 129 + 3 + 11 + 16
        )  # cmu_multi_subject, walker_fwd3, walker_back_side, cmu16_walk
    skeletons = {}
    for asf, amc in pairs:
        skel = skeletons.setdefault(asf, parse_asf(asf))
        out = tmp_path / "clip.h5"
        convert(asf, amc, out)
        clip = read_clip(out)
        src = parse_amc(amc, skel)
        assert clip.n_frames == src.n_frames
        np.testing.assert_array_equal(clip.motion.channels, src.channels)
        assert clip.source_sha256 == file_sha256(amc)
        write_amc(tmp_path / "back.amc", clip.motion)
        back = parse_amc(tmp_path / "back.amc", skel)
        np.testing.assert_allclose(back.channels, src.channels, rtol=1e-6, atol=1e-12)
        assert back.bone_order == src.bone_order
        assert np.isfinite(clip.positions).all()


def test_clip_layout(tmp_path, tiny_asf, tiny_amc):
    out = tmp_path / "tiny.h5"
    convert(tiny_asf, tiny_amc, out, fps=60)
    with h5py.File(out) as h5:
        assert [s.decode() for s in h5["joint_names"][()]] == ["root", "hip", "thigh", "shin"]
        assert h5["positions"].shape == (3, 4, 3)
        assert h5["positions"].compression is None and h5["positions"].fletcher32
        assert h5.attrs["fps"] == 60
        assert h5.attrs["source_sha256"] == file_sha256(tiny_amc)
        assert "asf" in h5["skeleton"]
    clip = read_clip(out)
    np.testing.assert_allclose(clip.positions[0, 0], [1, 17, 2])
    assert clip.skeleton.joint_names == ["root", "hip", "thigh", "shin"]


def test_convert_is_deterministic(tmp_path, tiny_asf, tiny_amc):
    convert(tiny_asf, tiny_amc, tmp_path / "a.h5")
    convert(tiny_asf, tiny_amc, tmp_path / "b.h5")
    assert (tmp_path / "a.h5").read_bytes() == (tmp_path / "b.h5").read_bytes()


def test_cli_convert_export_info(tmp_path, tiny_asf, tiny_amc, capsys):
    h5 = tmp_path / "c.h5"
    assert main(["convert", str(tiny_asf), str(tiny_amc), "-o", str(h5)]) == 0
    assert capsys.readouterr().out == f"wrote {h5}: 3 frames (0.0 s at 120 fps), 4 joints\n"
    assert main(["export", str(h5), "-o", str(tmp_path / "c.amc")]) == 0
    skel = parse_asf(tiny_asf)
    np.testing.assert_allclose(
        parse_amc(tmp_path / "c.amc", skel).channels, parse_amc(tiny_amc, skel).channels, rtol=1e-9
    )
    assert main(["info", str(h5)]) == 0
    out = capsys.readouterr().out
    assert "3 frames" in out and "/positions: (3, 4, 3)" in out


def test_cli_bad_input_one_line_exit_2_no_output(tmp_path, tiny_asf):
    bad = tmp_path / "bad.amc"
    bad.write_text((FIXTURES / "tiny.amc").read_text().replace("shin 41 6", "shin 41 x"))
    out = tmp_path / "out.h5"
    r = subprocess.run(
        [sys.executable, "-m", "mgpipe", "convert", str(tiny_asf), str(bad), "-o", str(out)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0] == f"ERROR {bad}:11: expected a number for shin, found 'x'"
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [bad]  # no temp file left either


def test_cli_missing_file(tmp_path, tiny_asf):
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "mgpipe",
            "convert",
            str(tiny_asf),
            str(tmp_path / "nope.amc"),
            "-o",
            str(tmp_path / "o.h5"),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2
    assert r.stderr.startswith("ERROR ") and "found no such file" in r.stderr


def test_existing_output_survives_failure(tmp_path, tiny_asf, tiny_amc):
    """A failed run leaves the previous good output untouched (nothing is lost)."""
    out = tmp_path / "o.h5"
    convert(tiny_asf, tiny_amc, out)
    before = out.read_bytes()
    bad = tmp_path / "bad.amc"
    bad.write_text("1\nroot 1 2 3\n")
    assert main(["convert", str(tiny_asf), str(bad), "-o", str(out)]) == 2
    assert out.read_bytes() == before


def test_info_rejects_a_file_mgpipe_does_not_read(tmp_path):
    other = tmp_path / "notes.md"
    other.write_text("# notes\n")
    assert main(["info", str(other)]) == 2


@pytest.mark.parametrize("root_y, where", [("-30", "under"), ("40", "over")])
def test_convert_refuses_a_motion_that_does_not_fit_its_skeleton(tmp_path, tiny_asf, root_y, where):
    """Issue 22 #6: an AMC whose feet stay far under or over the ground (another skeleton's, or
    another unit) is refused, naming the clip and the measure; dof counts were checked before."""
    amc = tmp_path / "other.amc"
    text = (FIXTURES / "tiny.amc").read_text()
    amc.write_text(re.sub(r"(?m)^root (\S+) 17 ", rf"root \1 {root_y} ", text))
    out = tmp_path / "o.h5"
    r = subprocess.run(
        [sys.executable, "-m", "mgpipe", "convert", str(tiny_asf), str(amc), "-o", str(out)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2, r.stderr
    (line,) = r.stderr.strip().splitlines()
    assert line.startswith(f"ERROR {amc}: expected a motion that fits tiny.asf"), line
    assert "lowest joint" in line and f"{where} the ground in 95% of frames" in line
    assert not out.exists()
