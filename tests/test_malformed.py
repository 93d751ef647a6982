"""The malformed-input corpus for ``mgpipe convert`` (issue 11): every case is one error line in
the documented format naming the file and — where the problem is on a line — that line, exit 2,
no output; the valid-but-unusual cases convert.

The corpus is generated here from tests/fixtures/tiny.asf and tiny.amc (line numbers below are
those files' lines), one mutation per case.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest
from hostile import ERROR_LINE, FIXTURES, run

ASF = (FIXTURES / "tiny.asf").read_text()
AMC = (FIXTURES / "tiny.amc").read_text()


def sub(text: str, old: str, new: str, count: int = 1) -> str:
    assert old in text, old
    return text.replace(old, new, count)


RAD = sub(ASF, "angle deg", "angle rad")


def amc_in_radians(text: str) -> str:
    """The same motion written in radians (the root's first three values are translations): a
    valid file whose body still stands on the ground, as ``convert`` checks."""
    out = []
    for ln in text.replace(":DEGREES", ":RADIANS").splitlines(keepends=True):
        name, *vals = ln.split()
        if vals and name[0].isalpha():
            keep = 3 if name == "root" else 0
            vals = vals[:keep] + [repr(math.radians(float(v))) for v in vals[keep:]]
            ln = " ".join([name, *vals]) + "\n"
        out.append(ln)
    return "".join(out)


# name: (mutated file, its text, expected line or None (no line) or "ok", text in the message)
CASES: dict[str, tuple[str, str | bytes, int | str | None, str]] = {
    # ---- ASF
    "asf empty": ("asf", "", 1, "found an empty file"),
    "asf comments only": ("asf", "# nothing\n", 1, "found an empty file"),
    "asf binary": ("asf", bytes(range(256)) * 4, 2, "binary data"),  # the first \n is byte 10
    "asf NUL byte": ("asf", sub(ASF, ":name tiny", ":name ti\x00ny"), 3, "NUL byte"),
    "asf invalid UTF-8": ("asf", ASF.encode() + b"\xff\xfe", 49, "binary data"),
    "asf missing :root": (
        "asf",
        re.sub(r":root.*?:bonedata", ":bonedata", ASF, flags=re.S),
        43,
        "a :root section",
    ),
    "asf missing :hierarchy": ("asf", ASF.split(":hierarchy")[0], 42, "a :hierarchy section"),
    "asf unknown section": ("asf", sub(ASF, ":documentation", ":colours"), 8, "section keyword"),
    "asf duplicate section": ("asf", ASF + ":units\n  mass 1\n", 49, "one :units section"),
    "asf text before a section": ("asf", "hello\n" + ASF, 1, "'hello'"),
    "asf units of 3 tokens": ("asf", sub(ASF, "mass 1.0", "mass 1.0 kg"), 5, "'<unit> <value>'"),
    "asf length unit 0": ("asf", sub(ASF, "length 0.45", "length 0"), 6, "positive length unit"),
    "asf length unit nan": ("asf", sub(ASF, "length 0.45", "length nan"), 6, "finite number"),
    "asf angle unit grad": ("asf", sub(ASF, "angle deg", "angle grad"), 7, "'deg' or 'rad'"),
    "asf root order bad": ("asf", sub(ASF, "TX TY TZ RX RY RZ", "TX TY TW"), 11, "root order"),
    "asf root order twice": ("asf", sub(ASF, "TX TY TZ RX RY RZ", "TX TX"), 11, "root order"),
    "asf root axis XXY": ("asf", sub(ASF, "axis XYZ", "axis XXY"), 12, "axis order"),
    "asf root position 2 numbers": (
        "asf",
        sub(ASF, "position 0 0 0", "position 0 0"),
        13,
        "3 numbers",
    ),
    "asf root unknown key": ("asf", sub(ASF, "position 0 0 0", "place 0 0 0"), 13, "'place'"),
    "asf root orientation overflows in degrees": (
        "asf",
        sub(RAD, "orientation 0 0 0", "orientation 1e308 0 0"),
        14,
        "finite in degrees",
    ),
    "asf bone without end": (
        "asf",
        sub(ASF, "axis 0 0 0 XYZ\n  end", "axis 0 0 0 XYZ"),
        22,
        "'end' of the previous bone",
    ),
    "asf bone without name": ("asf", sub(ASF, "     name hip\n", ""), 16, "'name'"),
    "asf bone without direction": (
        "asf",
        sub(ASF, "     direction 1 0 0\n", ""),
        16,
        "'direction'",
    ),
    "asf direction 2 numbers": (
        "asf",
        sub(ASF, "direction 1 0 0", "direction 1 0"),
        19,
        "3 numbers",
    ),
    "asf direction text": ("asf", sub(ASF, "direction 1 0 0", "direction a b c"), 19, "'a'"),
    "asf direction inf": ("asf", sub(ASF, "direction 1 0 0", "direction inf 0 0"), 19, "finite"),
    "asf direction 1e200 (was: a zero bone)": (
        "asf",
        sub(ASF, "direction 1 0 0", "direction 1e200 0 0"),
        19,
        "length overflows",
    ),
    "asf direction 1e-200": (
        "asf",
        sub(ASF, "direction 1 0 0", "direction 1e-200 0 0"),
        19,
        "underflows",
    ),
    "asf length 1e400": ("asf", sub(ASF, "length 2", "length 1e400"), 20, "finite"),
    "asf lengths 1e308 (positions beyond squaring)": (
        "asf",
        sub(ASF, "length 7", "length 1e308", 2),
        None,
        "expected joint positions within",
    ),
    "asf axis overflows in degrees": (
        "asf",
        sub(RAD, "axis 0 0 20", "axis 0 0 1e308"),
        28,
        "finite in degrees",
    ),
    "asf axis without order": (
        "asf",
        sub(ASF, "axis 0 0 0 XYZ", "axis 0 0 0"),
        21,
        "axis <a> <b> <c> <order>",
    ),
    "asf dof rw": ("asf", sub(ASF, "dof rx rz", "dof rx rw"), 40, "distinct dofs"),
    "asf dof twice": ("asf", sub(ASF, "dof rx rz", "dof rx rx"), 40, "distinct dofs"),
    "asf limits count": (
        "asf",
        sub(ASF, "limits (-10.0 170.0) (-45 45)", "limits (-10.0 170.0)"),
        41,
        "2 limits",
    ),
    "asf limits text": ("asf", sub(ASF, "(-45 45)", "(-45 a)"), 41, "'a'"),
    "asf limits nan": ("asf", sub(ASF, "(-45 45)", "(nan 45)"), 41, "finite"),
    "asf limits 1_0": ("asf", sub(ASF, "(-45 45)", "(-45 4_5)"), 41, "'4_5'"),
    "asf unknown bone field": (
        "asf",
        sub(ASF, "name hip", "name hip\n  colour red"),
        19,
        "'colour'",
    ),
    "asf bone named root": ("asf", sub(ASF, "name hip", "name root"), 16, "other than 'root'"),
    "asf duplicate bone": ("asf", sub(ASF, "name shin", "name thigh"), 34, "unique"),
    "asf id text": ("asf", sub(ASF, "id 1", "id one"), 17, "'one'"),
    "asf id with Arabic-Indic digit": ("asf", sub(ASF, "id 1", "id \u0661"), 17, "bone id"),
    "asf hierarchy unknown bone": ("asf", sub(ASF, "thigh shin", "thigh knee"), 47, "'knee'"),
    "asf hierarchy no children": ("asf", sub(ASF, "    thigh shin", "    thigh"), 47, "children"),
    "asf hierarchy root as a child": (
        "asf",
        sub(ASF, "thigh shin", "thigh shin root"),
        47,
        "no parent",
    ),
    "asf hierarchy two parents": (
        "asf",
        sub(ASF, "thigh shin", "thigh shin\n    hip shin"),
        48,
        "one parent",
    ),
    "asf hierarchy cycle": (
        "asf",
        sub(ASF, "    root hip\n", "    shin hip\n"),
        45,
        "cycle",
    ),
    "asf bone not attached to root (was: 'a cycle')": (
        "asf",
        sub(ASF, "    root hip\n", ""),
        45,
        "unreachable (no line attaches 'hip'",
    ),
    "asf translating dof": ("asf", sub(ASF, "dof rx rz", "dof tx rz"), 40, "only rotation dofs"),
    "asf a 1 MB token": ("asf", sub(ASF, "name hip", "name hip\n  " + "x" * (1 << 20)), 19, "..."),
    "asf valid: CRLF and BOM": ("asf", "\ufeff" + ASF.replace("\n", "\r\n"), "ok", ""),
    "asf valid: radians": ("asf", RAD, "ok", ""),
    "asf valid: CR line ends": ("asf", ASF.replace("\n", "\r"), "ok", ""),
    "asf a form feed is not a line end": (
        "asf",
        sub(ASF, "name hip", "name hip\x0cx"),
        18,
        "'name <bone>'",
    ),
    # ---- AMC
    "amc empty": ("amc", "", 1, "found an empty file"),
    "amc binary": ("amc", bytes(range(256)) * 4, 2, "binary data"),
    "amc NUL byte": ("amc", sub(AMC, "thigh 10", "thigh 1\x000"), 6, "NUL byte"),
    "amc invalid UTF-8": ("amc", AMC.encode() + b"\xff", 16, "binary data"),
    "amc header only": ("amc", ":FULLY-SPECIFIED\n:DEGREES\n", 2, "at least one frame"),
    "amc unknown header keyword": ("amc", sub(AMC, ":DEGREES", ":GRADIANS"), 3, "':GRADIANS'"),
    "amc truncated last frame": ("amc", AMC.rsplit("shin", 1)[0], 14, "bone 'shin' in frame 3"),
    "amc missing bone": ("amc", sub(AMC, "thigh 11 21 31\n", ""), 11, "bone 'thigh' in frame 2"),
    "amc extra value": ("amc", sub(AMC, "shin 40 5", "shin 40 5 6"), 7, "2 values"),
    "amc missing value": ("amc", sub(AMC, "shin 40 5", "shin 40"), 7, "2 values"),
    "amc value text": ("amc", sub(AMC, "shin 40 5", "shin 40 x"), 7, "'x'"),
    "amc value nan": ("amc", sub(AMC, "shin 40 5", "shin 40 nan"), 7, "finite"),
    "amc value inf": ("amc", sub(AMC, "shin 40 5", "shin 40 inf"), 7, "finite"),
    "amc value 1e400": ("amc", sub(AMC, "shin 40 5", "shin 40 1e400"), 7, "finite"),
    "amc value 1_000 (was: read as 1000)": (
        "amc",
        sub(AMC, "shin 40 5", "shin 40 1_000"),
        7,
        "'1_000'",
    ),
    "amc value Arabic-Indic digit (was: read as 5)": (
        "amc",
        sub(AMC, "shin 40 5", "shin 40 \u0665"),
        7,
        "expected a number",
    ),
    "amc value fullwidth digit": (
        "amc",
        sub(AMC, "shin 40 5", "shin 40 \uff15"),
        7,
        "expected a number",
    ),
    "amc value hex": ("amc", sub(AMC, "shin 40 5", "shin 40 0x5"), 7, "'0x5'"),
    "amc frame gap": ("amc", sub(AMC, "\n3\n", "\n4\n"), 12, "frame number 3"),
    "amc frame repeated": ("amc", sub(AMC, "\n3\n", "\n2\n"), 12, "frame number 3"),
    "amc frame beyond int64 (was: OverflowError)": (
        "amc",
        sub(AMC, "\n1\n", "\n99999999999999999999\n"),
        4,
        "below 2**63",
    ),
    "amc frame 2**63-1 then 2**63": (
        "amc",
        sub(sub(AMC, "\n1\n", "\n9223372036854775806\n"), "\n2\n", "\n9223372036854775807\n"),
        12,
        "expected frame number 9223372036854775808",
    ),
    "amc frame superscript two (was: ValueError)": (
        "amc",
        sub(AMC, "\n2\n", "\n\u00b2\n"),
        8,
        "'²'",
    ),
    "amc frame Arabic-Indic digit (was: read as 2)": (
        "amc",
        sub(AMC, "\n2\n", "\n\u0662\n"),
        8,
        "expected",
    ),
    "amc frame 1_0 (was: read as 10)": (
        "amc",
        sub(sub(sub(AMC, "\n1\n", "\n9\n"), "\n2\n", "\n1_0\n"), "\n3\n", "\n11\n"),
        8,
        "'1_0'",
    ),
    "amc first frame superscript": ("amc", sub(AMC, "\n1\n", "\n\u00b9\n"), 4, "frame number"),
    "amc unknown bone": ("amc", sub(AMC, "shin 40 5", "knee 40 5"), 7, "'knee'"),
    "amc bone without dofs": (
        "amc",
        sub(AMC, "shin 40 5", "shin 40 5\nhip 1"),
        8,
        "which has none",
    ),
    "amc bone twice in a frame": ("amc", sub(AMC, "shin 40 5", "shin 40 5\nshin 40 5"), 8, "twice"),
    "amc comment in the body": ("amc", sub(AMC, "shin 40 5", "shin 40 5\n# note"), 8, "'# note'"),
    "amc a form feed is not a line end": (
        "amc",
        sub(AMC, "shin 40 5", "shin 40 5\x0c7"),
        7,
        "expected 2 values for 'shin', found 3",
    ),
    "amc valid: bone order varies": (
        "amc",
        sub(AMC, "thigh 11 21 31\nshin 41 6", "shin 41 6\nthigh 11 21 31"),
        "ok",
        "",
    ),
    "amc valid: CRLF and tabs": ("amc", AMC.replace("\n", "\r\n").replace(" ", "\t"), "ok", ""),
    "amc valid: radians": ("amc", amc_in_radians(AMC), "ok", ""),
    "amc valid: +1 frame number": ("amc", sub(AMC, "\n1\n", "\n+1\n"), "ok", ""),
    "amc valid: exponents and signs": (
        "amc",
        sub(AMC, "shin 40 5", "shin +4.0e1 -.5E-0"),
        "ok",
        "",
    ),
}


@pytest.mark.parametrize("name", list(CASES))
def test_malformed_corpus(tmp_path: Path, capsys, name: str) -> None:
    which, text, line, needle = CASES[name]
    asf, amc = tmp_path / "a.asf", tmp_path / "m.amc"
    for p, t in ((asf, text if which == "asf" else ASF), (amc, text if which == "amc" else AMC)):
        p.write_bytes(t) if isinstance(t, bytes) else p.write_text(t, encoding="utf-8", newline="")
    out = tmp_path / "o.h5"
    rc = run(["convert", asf, amc, "-o", out])
    err = capsys.readouterr().err.strip()
    if line == "ok":
        assert rc == 0 and out.exists(), err
        return
    assert rc == 2 and not out.exists()
    lines = err.splitlines()
    assert len(lines) == 1, lines
    m = ERROR_LINE.fullmatch(lines[0])
    assert m, lines[0]
    named = asf if which == "asf" else amc
    if line is None:
        assert m["where"] == str(named), lines[0]
    else:
        assert (m["file"], m["line"]) == (str(named), str(line)), lines[0]
    assert needle in lines[0]
    assert " a AMC" not in lines[0] and " a ASF" not in lines[0]


def test_an_amc_that_is_a_folder_says_an_amc(tmp_path: Path, capsys) -> None:
    (tmp_path / "d").mkdir()
    assert run(["convert", FIXTURES / "tiny.asf", tmp_path / "d", "-o", tmp_path / "o.h5"]) == 2
    assert (
        capsys.readouterr().err.strip()
        == f"ERROR {tmp_path / 'd'}: expected an AMC file, found a folder"
    )
