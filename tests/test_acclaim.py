"""ASF/AMC parsing: real-file quirks parse, malformed input fails with file, line and reason."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from conftest import FIXTURES

from mgpipe.core.errors import InputError
from mgpipe.io.amc import format_amc, parse_amc, parse_amc_baseline, write_amc
from mgpipe.io.asf import parse_asf

ASF = (FIXTURES / "tiny.asf").read_text()
AMC = (FIXTURES / "tiny.amc").read_text()


def write(tmp_path: Path, name: str, text: str | bytes) -> Path:
    p = tmp_path / name
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text)
    return p


def amc_error(tmp_path: Path, text: str | bytes, asf_text: str = ASF) -> InputError:
    skel = parse_asf(write(tmp_path, "s.asf", asf_text))
    path = write(tmp_path, "m.amc", text)
    with pytest.raises(InputError) as info:
        parse_amc(path, skel)
    err = info.value
    assert isinstance(err, ValueError)
    assert err.file == str(path)
    return err


def asf_error(tmp_path: Path, text: str | bytes) -> InputError:
    path = write(tmp_path, "s.asf", text)
    with pytest.raises(InputError) as info:
        parse_asf(path)
    assert info.value.file == str(path)
    return info.value


def line_of(text: str, needle: str, nth: int = 1) -> int:
    hits = [i + 1 for i, ln in enumerate(text.splitlines()) if ln.strip() == needle]
    return hits[nth - 1]


# ---------------------------------------------------------------- valid input


def test_tiny_parses(tiny_asf, tiny_amc):
    skel = parse_asf(tiny_asf)
    assert skel.joint_names == ["root", "hip", "thigh", "shin"]
    assert skel.amc_bones == ["root", "thigh", "shin"]
    assert skel.bones["thigh"].limits[2] == (float("-inf"), float("inf"))
    assert skel.bones["shin"].limits == [(-10.0, 170.0), (-45.0, 45.0)]
    np.testing.assert_allclose(skel.bones["thigh"].axis, [0, 0, 20])
    m = parse_amc(tiny_amc, skel)
    assert m.n_frames == 3
    assert m.channel_bones[:6] == ["root"] * 6
    np.testing.assert_array_equal(m.bone_channels("shin")[:, 0], [40, 41, 42])
    assert m.header == ["#!OML:ASF tiny.asf"]


def test_crlf_bom_tabs_and_comments_parse(tmp_path, tiny_asf):
    skel = parse_asf(tiny_asf)
    lines = AMC.splitlines()
    lines.insert(1, "# a comment inside the header")
    lines.insert(3, "   # another, indented")
    text = (
        "\r\n".join(ln.replace(" ", "\t") if ln.startswith("thigh") else ln for ln in lines)
        + "\r\n"
    )
    p = write(tmp_path, "WALK.AMC", b"\xef\xbb\xbf" + text.encode())
    m = parse_amc(p, skel)
    ref = parse_amc(FIXTURES / "tiny.amc", skel)
    np.testing.assert_array_equal(m.channels, ref.channels)
    asf_crlf = "# leading comment\r\n" + ASF.replace("\n", "\r\n").replace(
        ":bonedata", "# mid comment\r\n:bonedata"
    )
    s2 = parse_asf(write(tmp_path, "WALKER.ASF", asf_crlf))
    assert s2.joint_names == skel.joint_names


def test_radians_amc_and_asf(tmp_path, tiny_asf):
    skel = parse_asf(tiny_asf)
    ref = parse_amc(FIXTURES / "tiny.amc", skel)
    rad = AMC.replace(":DEGREES", ":RADIANS")
    vals = ref.channels.copy()
    rot = np.array([d.startswith("r") for d in ref.channel_dofs])
    vals[:, rot] = np.radians(vals[:, rot])
    m0 = parse_amc(write(tmp_path, "r.amc", rad), skel)
    m0.channels = vals
    text = format_amc(m0).decode()
    assert ":RADIANS" in text
    m = parse_amc(write(tmp_path, "r2.amc", text), skel)
    assert m.angle_unit == "rad"
    np.testing.assert_allclose(m.channels, vals, rtol=1e-9)
    s_rad = parse_asf(
        write(
            tmp_path,
            "rad.asf",
            ASF.replace("angle deg", "angle rad").replace(
                "axis 0 0 20 XYZ", f"axis 0 0 {float(np.radians(20))!r} XYZ"
            ),
        )
    )
    np.testing.assert_allclose(s_rad.bones["thigh"].axis, [0, 0, 20])


def test_fast_and_careful_parsers_agree(tiny_asf, tiny_amc):
    skel = parse_asf(tiny_asf)
    a, b = parse_amc(tiny_amc, skel), parse_amc_baseline(tiny_amc, skel)
    np.testing.assert_array_equal(a.channels, b.channels)
    assert a.bone_order == b.bone_order


def test_bone_order_may_vary_between_frames(tmp_path, tiny_asf):
    skel = parse_asf(tiny_asf)
    text = AMC.replace("thigh 11 21 31\nshin 41 6", "shin 41 6\nthigh 11 21 31")
    m = parse_amc(write(tmp_path, "m.amc", text), skel)
    np.testing.assert_array_equal(m.bone_channels("thigh")[1], [11, 21, 31])


def test_round_trip_is_exact(tmp_path, tiny_asf, tiny_amc):
    skel = parse_asf(tiny_asf)
    m = parse_amc(tiny_amc, skel)
    m.channels[0, 3] = 123.456789012345  # more digits than the file had
    out = tmp_path / "out.amc"
    write_amc(out, m)
    back = parse_amc(out, skel)
    np.testing.assert_allclose(back.channels, m.channels, rtol=1e-9, atol=0)
    assert back.header == m.header


# ---------------------------------------------------------------- malformed AMC


def test_empty_file(tmp_path):
    err = amc_error(tmp_path, "")
    assert err.line == 1 and "found an empty file" in str(err)


def test_binary_garbage(tmp_path):
    err = amc_error(tmp_path, bytes(range(256)) * 4)
    assert "found binary data" in str(err)


def test_truncated_last_frame(tmp_path):
    text = AMC.rsplit("\n", 2)[0] + "\n"  # drops the last bone line of frame 3
    err = amc_error(tmp_path, text)
    assert "expected bone 'shin' in frame 3" in str(err)
    assert "found the end of the file" in str(err)


def test_missing_bone(tmp_path):
    text = AMC.replace("thigh 11 21 31\n", "")
    err = amc_error(tmp_path, text)
    assert err.line == line_of(text, "3")
    assert "expected bone 'thigh' in frame 2" in str(err) and "found frame number 3" in str(err)


def test_extra_value(tmp_path):
    text = AMC.replace("shin 41 6", "shin 41 6 7")
    err = amc_error(tmp_path, text)
    assert err.line == line_of(text, "shin 41 6 7")
    assert "expected 2 values for 'shin', found 3" in str(err)


def test_missing_value(tmp_path):
    text = AMC.replace("thigh 12 22 32", "thigh 12 22")
    err = amc_error(tmp_path, text)
    assert err.line == line_of(text, "thigh 12 22")
    assert "expected 3 values for 'thigh', found 2" in str(err)


def test_non_number(tmp_path):
    text = AMC.replace("thigh 11 21 31", "thigh 11 abc 31")
    err = amc_error(tmp_path, text)
    assert err.line == line_of(text, "thigh 11 abc 31")
    assert "expected a number" in str(err) and "'abc'" in str(err)


@pytest.mark.parametrize("bad", ["nan", "inf", "-Infinity"])
def test_non_finite(tmp_path, bad):
    text = AMC.replace("shin 42 7", f"shin 42 {bad}")
    err = amc_error(tmp_path, text)
    assert err.line == line_of(text, f"shin 42 {bad}")
    assert "expected a finite number" in str(err)


def test_frame_number_gap(tmp_path):
    text = AMC.replace("\n3\n", "\n4\n")
    err = amc_error(tmp_path, text)
    assert err.line == line_of(text, "4")
    assert "expected frame number 3, found 4" in str(err)


def test_frame_number_repeat(tmp_path):
    text = AMC.replace("\n3\n", "\n2\n")
    err = amc_error(tmp_path, text)
    assert err.line == line_of(text, "2", nth=2)
    assert "expected frame number 3, found 2" in str(err)


def test_unknown_bone(tmp_path):
    text = AMC.replace("shin 40 5", "tail 40 5")
    err = amc_error(tmp_path, text)
    assert err.line == line_of(text, "tail 40 5")
    assert "unknown bone 'tail'" in str(err)


def test_bone_without_dofs_named(tmp_path):
    text = AMC.replace("shin 40 5", "shin 40 5\nhip 1")
    err = amc_error(tmp_path, text)
    assert "found 'hip', which has none" in str(err)


def test_bone_twice_in_frame(tmp_path):
    text = AMC.replace("shin 41 6", "shin 41 6\nthigh 1 2 3")
    err = amc_error(tmp_path, text)
    assert err.line == line_of(text, "thigh 1 2 3")
    assert "expected 'thigh' once in frame 2, found it twice" in str(err)


def test_bad_header_keyword(tmp_path):
    err = amc_error(tmp_path, AMC.replace(":DEGREES", ":FURLONGS"))
    assert err.line == 3 and "':FURLONGS'" in str(err)


def test_header_only(tmp_path):
    err = amc_error(tmp_path, ":FULLY-SPECIFIED\n:DEGREES\n")
    assert "expected at least one frame" in str(err)


# ---------------------------------------------------------------- malformed ASF


def test_asf_empty(tmp_path):
    err = asf_error(tmp_path, "# only a comment\n")
    assert "found an empty file" in str(err)


def test_asf_binary(tmp_path):
    err = asf_error(tmp_path, b"\x00\x01\x02garbage\xff\xfe")
    assert "found binary data" in str(err)


def test_asf_missing_root(tmp_path):
    start = ASF.index(":root")
    text = ASF[:start] + ASF[ASF.index(":bonedata") :]
    err = asf_error(tmp_path, text)
    assert "expected a :root section, found none" in str(err)


def test_asf_dof_limits_mismatch(tmp_path):
    text = ASF.replace("    limits (-10.0 170.0) (-45 45)", "    limits (-10.0 170.0)")
    err = asf_error(tmp_path, text)
    assert err.line == line_of(text, "limits (-10.0 170.0)")
    assert "expected 2 limits for the 2 dofs of 'shin', found 1" in str(err)


def test_asf_hierarchy_cycle(tmp_path):
    text = ASF.replace("    root hip\n", "    root hip\n    shin thigh_x\n").replace(
        "thigh_x", "hip"
    )
    err = asf_error(tmp_path, text)
    assert "expected one parent for 'hip'" in str(err)
    text = ASF.replace("    root hip\n    hip thigh\n", "    root hip\n    shin thigh\n")
    err = asf_error(tmp_path, text)
    assert "expected one parent for 'thigh'" in str(err) or "cycle" in str(err)
    # a pure cycle detached from root: thigh → shin → thigh
    text = ASF.replace("    hip thigh\n    thigh shin\n", "    thigh shin\n    shin thigh\n")
    err = asf_error(tmp_path, text)
    assert "found a cycle through" in str(err)


def test_asf_unknown_bone_in_hierarchy(tmp_path):
    text = ASF.replace("thigh shin", "thigh shin foot")
    err = asf_error(tmp_path, text)
    assert err.line == line_of(text, "thigh shin foot")
    assert "expected a bone defined in :bonedata, found 'foot'" in str(err)


def test_asf_duplicate_bone(tmp_path):
    text = ASF.replace("name shin", "name thigh")
    err = asf_error(tmp_path, text)
    assert "expected bone names to be unique, found 'thigh' twice" in str(err)


def test_asf_two_parents(tmp_path):
    text = ASF.replace("    thigh shin\n", "    thigh shin\n    hip shin\n")
    err = asf_error(tmp_path, text)
    assert err.line == line_of(text, "hip shin")
    assert "expected one parent for 'shin', found 'thigh' (line" in str(err)


def test_asf_unreachable_bone(tmp_path):
    text = ASF.replace("    thigh shin\n", "")
    err = asf_error(tmp_path, text)
    assert "expected every bone reachable from 'root'" in str(err) and "'shin'" in str(err)


def test_asf_bad_dof(tmp_path):
    text = ASF.replace("dof rx rz", "dof rx rw")
    err = asf_error(tmp_path, text)
    assert err.line == line_of(text, "dof rx rw")
    assert "expected distinct dofs" in str(err)


def test_error_message_shape(tmp_path):
    err = amc_error(tmp_path, AMC.replace("shin 41 6", "shin 41 6 7"))
    assert re.fullmatch(r".+m\.amc:\d+: expected .+, found .+", str(err))
