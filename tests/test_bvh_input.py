"""BVH in: the error contract of AMC (one line naming file:line, expected/found, exit 2, no
output) over a malformed corpus and a bounded fuzz, and BVH twins of an AMC clip in other channel
orders per joint giving its joint positions.

The corpus mutates tests/fixtures/tiny.bvh (a pair of legs; line numbers below are its lines):
per-joint channel orders differ, and ``RightUpLeg`` has position channels holding its OFFSET.
"""

from __future__ import annotations

import random
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import dataset_file
from hostile import ERROR_LINE, FIXTURES, mutate, run

from mgpipe.core.errors import InputError
from mgpipe.io.bvh import parse_bvh_text
from mgpipe.io.bvhrig import bvh_motion, rig_skeleton
from mgpipe.io.bvhwrite import write_bvh
from mgpipe.io.store import convert, convert_bvh, read_clip
from mgpipe.motion.kinematics import Rig

BVH = (FIXTURES / "tiny.bvh").read_text()
ROW3 = "2 90 0 2 0 0 12 20 30 7 0 0 1 2 3 -10 0 0 4 5 6 7 8 9 1 1 1"


def sub(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


# name: (text, expected line or None (no line) or "ok", text in the message)
CASES: dict[str, tuple[str | bytes, int | str | None, str]] = {
    "empty": ("", 1, "HIERARCHY"),
    "binary": (bytes(range(256)) * 4, None, "binary data"),
    "no HIERARCHY": (sub(BVH, "HIERARCHY", "HIERARCHIE"), 1, "HIERARCHY"),
    "unknown channel": (
        sub(BVH, "Yrotation Zrotation\n", "Yrotation Wrotation\n"),
        13,
        "Wrotation",
    ),
    "channel twice": (sub(BVH, "Yrotation Zrotation\n", "Yrotation Yrotation\n"), 13, "Yrotation"),
    "channel count": (
        sub(
            BVH,
            "CHANNELS 3 Zrotation Xrotation Yrotation",
            "CHANNELS 4 Zrotation Xrotation Yrotation",
        ),
        10,
        "found 'JOINT'",
    ),
    "OFFSET of 2 numbers": (sub(BVH, "OFFSET 10 0 0", "OFFSET 10 0"), 9, "an OFFSET value"),
    "joint named begin": (sub(BVH, "JOINT LeftUpLeg", "JOINT begin"), 6, "'begin'"),
    "OFFSET nan": (sub(BVH, "OFFSET 10 0 0", "OFFSET 10 nan 0"), 8, "nan"),
    "missing brace": (sub(BVH, "  }\n  JOINT RightUpLeg", "  JOINT RightUpLeg"), None, ""),
    "no MOTION": (BVH.split("MOTION")[0], None, "MOTION"),
    "Frame Time 0": (sub(BVH, "Frame Time: 0.0333333", "Frame Time: 0"), 47, "positive frame time"),
    "Frames more than rows": (sub(BVH, "Frames: 3", "Frames: 4"), None, "4"),
    "short row": (sub(BVH, ROW3, ROW3.rsplit(" ", 1)[0]), 50, "27 channel values"),
    "long row": (sub(BVH, ROW3, ROW3 + " 1"), 50, "27 channel values"),
    "value text": (sub(BVH, ROW3, ROW3.replace(" 12 ", " x ")), 50, "'x'"),
    "value inf": (sub(BVH, ROW3, ROW3.replace(" 12 ", " inf ")), 50, "finite"),
    "value 1_0": (sub(BVH, ROW3, ROW3.replace(" 12 ", " 1_0 ")), 50, "1_0"),
    "position channel moving": (sub(BVH, ROW3, ROW3.replace(" -10 ", " -9 ")), 50, "OFFSET -10.0"),
    "valid: CRLF and tabs": (BVH.replace("\n", "\r\n").replace("  ", "\t"), "ok", ""),
}


@pytest.mark.parametrize("name", list(CASES))
def test_malformed_bvh_corpus(tmp_path: Path, capsys, name: str) -> None:
    text, line, needle = CASES[name]
    bvh, out = tmp_path / "m.bvh", tmp_path / "o.h5"
    bvh.write_bytes(text) if isinstance(text, bytes) else bvh.write_text(text, newline="")
    rc = run(["convert", bvh, "-o", out])
    err = capsys.readouterr().err.strip()
    if line == "ok":
        assert rc == 0 and out.exists(), err
        return
    assert rc == 2 and not out.exists(), err
    lines = err.splitlines()
    assert len(lines) == 1, lines
    m = ERROR_LINE.fullmatch(lines[0])
    assert m, lines[0]
    if line is None:
        assert str(bvh) in lines[0], lines[0]
    else:
        assert (m["file"], m["line"]) == (str(bvh), str(line)), lines[0]
    assert needle in lines[0], lines[0]


def test_feet_that_are_not_joints_name_the_option(tmp_path: Path, capsys) -> None:
    rc = run(["convert", FIXTURES / "tiny.bvh", "-o", tmp_path / "o.h5", "--feet", "Foo,RightFoot"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "--feet" in err and "'Foo'" in err and not (tmp_path / "o.h5").exists()


def test_the_tiny_rig_reads_with_its_feet_and_frame_rate(tmp_path: Path) -> None:
    choice, fps = convert_bvh(FIXTURES / "tiny.bvh", tmp_path / "t.h5")
    assert choice.feet == ("LeftFoot", "RightFoot") and choice.feet_guessed
    assert fps == 30.0  # Frame Time 0.0333333 is 1/30 to its digits
    c = read_clip(tmp_path / "t.h5")
    assert c.fps == 30.0 and c.n_frames == 3 and c.skeleton.feet == ("LeftFoot", "RightFoot")


FUZZ_CASES = 3000
FUZZ_SECONDS = 20.0


@pytest.mark.slow
def test_bounded_fuzz_never_crashes_the_bvh_reader() -> None:
    rng = random.Random(20261222)
    crashes: list[str] = []
    t0 = time.perf_counter()
    done = 0
    while done < FUZZ_CASES and time.perf_counter() - t0 < FUZZ_SECONDS:
        text = mutate(BVH, rng)
        n_lines = text.count("\n") + 1
        done += 1
        try:
            b = parse_bvh_text(text, "f.bvh")
            skel, layout, _ = rig_skeleton(b)
            bvh_motion(b, skel, layout, 30.0)
        except InputError as e:
            if e.file != "f.bvh" and not e.file.startswith("f.bvh:"):
                crashes.append(f"error names {e.file!r}: {e}")
            elif e.line is not None and not 1 <= e.line <= n_lines + 1:
                crashes.append(f"line {e.line} of {n_lines}: {e}")
        except Exception as e:  # noqa: BLE001 (a crash is what this test counts)
            crashes.append(f"{type(e).__name__}: {e}")
    assert done >= min(FUZZ_CASES, 300), f"only {done} cases in {FUZZ_SECONDS} s"
    assert not crashes, crashes[:5]


@pytest.mark.parametrize("orders", ["ZYX/YXZ", "XYZ/ZXY/YZX"])
def test_other_channel_orders_give_the_amc_twins_positions(tmp_path: Path, orders: str) -> None:
    """A walk written as BVH with the channel order changing from joint to joint reads back as a
    BVH rig whose joints sit where the AMC clip's do (1e-5 m)."""
    convert(dataset_file("walk", "16.asf"), dataset_file("walk", "16_17.amc"), tmp_path / "a.h5")
    a = read_clip(tmp_path / "a.h5")
    rig = Rig.from_skeleton(a.skeleton)
    cycle = orders.split("/")
    per_joint = [cycle[j % len(cycle)] for j in range(rig.n_joints)]
    write_bvh(
        tmp_path / "b.bvh",
        a.skeleton,
        a.root_translation,
        a.local_rotations,
        a.fps,
        order=per_joint,
    )
    text = (tmp_path / "b.bvh").read_text()
    for o in cycle:
        assert "CHANNELS 3 " + " ".join(f"{c}rotation" for c in o) in text
    convert_bvh(tmp_path / "b.bvh", tmp_path / "b.h5")
    b = read_clip(tmp_path / "b.h5")
    brig = Rig.from_skeleton(b.skeleton)
    ia = list(range(rig.n_joints))
    ib = [brig.names.index(n) for n in rig.names]
    mpu = a.skeleton.meters_per_unit
    assert b.skeleton.meters_per_unit == pytest.approx(mpu)  # guessed: the CMU unit
    err = float(np.abs(a.positions[:, ia] - b.positions[:, ib]).max()) * mpu
    assert err < 1e-5, err
    other = np.roll(b.positions[:, ib], 7, axis=0)  # negative control: a shifted motion fails
    assert float(np.abs(a.positions[:, ia] - other).max()) * mpu > 0.01
