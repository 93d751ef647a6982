"""Hostile files and endless inputs (issue 23): each case is a file or value an attacker (or an
unlucky user) hands a command; the command refuses it with one typed error line and exit 2,
reads no other file, and leaves no output. Numbers in the case names are the issue's items
(fetch's cases, 5, 11 and 22's half, are in test_fetch.py; 17 in test_sparse.py)."""

from __future__ import annotations

import json
import os
import warnings
from pathlib import Path

import h5py
import numpy as np
import pytest
from hostile import ERROR_LINE, run

SYN = ["synthesize", "graph.graphml", "segments.h5", "-o", "s.amc"]
MET = ["metrics", "out.amc", "--asf", "tiny.asf", "--sources", "w1.amc", "w2.amc"]
RENDER = ["render", "--segments", "segments.h5", "--distances", "distances.h5"]
RENDER += ["--graph", "graph.graphml", "--amc", "out.amc", "--path", "path.tsv"]
RENDER += ["--dataset", "t", "--no-mp4", "--plots-dir", "pl"]
SEGMENT = ["segment", "c1.h5", "-o", "s2.h5"]
DISTANCES = ["distances", "segments.h5", "-o", "d2.h5"]
#: what each command writes: none of it may exist after a refusal
OUTPUTS = ("s.amc", "s2.h5", "d2.h5", "x.amc", "c.h5", "g.graphml", "pl", "a.gif")


def h5edit(name: str, fn):
    def edit(d: Path) -> None:
        with h5py.File(d / name, "r+") as h5:
            fn(h5)

    return edit


def replace(name: str, key: str, data=None, **kw):
    """Dataset ``key`` of ``name`` replaced by ``data`` (or by h5py keywords: external=…)."""

    def fn(h5) -> None:
        del h5[key]
        if data is None:
            h5.create_dataset(key, **kw)
        else:
            h5.create_dataset(key, data=data, **kw)

    return h5edit(name, fn)


def edit_array(name: str, key: str, fn):
    def change(h5) -> None:
        a = h5[key][()]
        fn(a)
        h5[key][...] = a

    return h5edit(name, change)


def set_attr(name: str, key: str, value):
    return h5edit(name, lambda h5: h5.attrs.__setitem__(key, value))


def write(name: str, data: bytes | str):
    def edit(d: Path) -> None:
        p = d / name
        p.write_bytes(data) if isinstance(data, bytes) else p.write_text(data, encoding="utf-8")

    return edit


def symlink(name: str, target: str):
    def edit(d: Path) -> None:
        (d / name).unlink(missing_ok=True)
        (d / name).symlink_to(target)

    return edit


def fifo(name: str):
    def edit(d: Path) -> None:
        (d / name).unlink(missing_ok=True)
        os.mkfifo(d / name)

    return edit


def virtual(name: str, key: str):
    """``key`` made a virtual dataset mapped from another file (``src.h5``)."""

    def edit(d: Path) -> None:
        with h5py.File(d / name, "r+") as h5:
            shape, dtype = h5[key].shape, h5[key].dtype
            with h5py.File(d / "src.h5", "w") as src:
                src.create_dataset("x", shape=shape, dtype=dtype)
            layout = h5py.VirtualLayout(shape=shape, dtype=dtype)
            layout[...] = h5py.VirtualSource(str(d / "src.h5"), "x", shape=shape)
            del h5[key]
            h5.create_virtual_dataset(key, layout)

    return edit


def path_row(col: str, value: str, row: int = -1):
    """path.tsv with column ``col`` of data row ``row`` set to ``value``."""

    def edit(d: Path) -> None:
        lines = (d / "path.tsv").read_text().splitlines()
        head = lines[0].split("\t")
        cells = lines[row].split("\t")
        cells[head.index(col)] = value
        lines[row] = "\t".join(cells)
        (d / "path.tsv").write_text("\n".join(lines) + "\n")

    return edit


def graph_json(**changes):
    def edit(d: Path) -> None:
        summary = json.loads((d / "graph.json").read_text())
        summary.update(changes)
        (d / "graph.json").write_text(json.dumps(summary))

    return edit


def graphml_node_id(old: str, new: str):
    def edit(d: Path) -> None:
        text = (d / "graph.graphml").read_text(encoding="utf-8")
        assert f'<node id="{old}"' in text
        text = text.replace(f'<node id="{old}"', f'<node id="{new}"')
        text = text.replace(f'source="{old}"', f'source="{new}"')
        (d / "graph.graphml").write_text(text.replace(f'target="{old}"', f'target="{new}"'))

    return edit


def asf_line(old: str, new: str):
    def edit(d: Path) -> None:
        text = (d / "tiny.asf").read_text()
        assert old in text
        (d / "tiny.asf").write_text(text.replace(old, new, 1))

    return edit


BONE_ORDER = "amc_bone_order"
CASES = {
    # 1: no file read through an HDF5 file
    "1 export: bone names in external storage (/etc/passwd)": (
        ["export", "c1.h5", "-o", "x.amc"],
        replace("c1.h5", BONE_ORDER, shape=(3,), dtype="S8", external=[("/etc/passwd", 0, 24)]),
        ["c1.h5: expected every object", f"'{BONE_ORDER}' is a dataset with external storage"],
    ),
    "1 segment: positions in external storage": (
        SEGMENT,
        replace(
            "c1.h5",
            "positions",
            shape=(240, 4, 3),
            dtype="f8",
            external=[("/dev/zero", 0, 240 * 4 * 3 * 8)],
        ),
        ["'positions' is a dataset with external storage"],
    ),
    "1 distances: segments with external storage": (
        DISTANCES,
        replace(
            "segments.h5", "clip_names", shape=(2,), dtype="S8", external=[("/etc/hosts", 0, 16)]
        ),
        ["segments.h5: expected every object", "external storage"],
    ),
    "1 segment: a virtual dataset": (
        SEGMENT,
        virtual("c1.h5", "positions"),
        ["'positions' is a virtual dataset"],
    ),
    "1 segment: an external link": (
        SEGMENT,
        h5edit("c1.h5", lambda h5: h5.__setitem__("extra", h5py.ExternalLink("/etc/x.h5", "/"))),
        ["'extra' is an external link"],
    ),
    "1 info: an external link": (
        ["info", "c1.h5"],
        h5edit("c1.h5", lambda h5: h5.__setitem__("extra", h5py.ExternalLink("o.h5", "/a"))),
        ["'extra' is an external link"],
    ),
    # 2, 13: names at the door
    "2 convert: an AMC name that is not UTF-8": (
        ["convert", "tiny.asf", os.fsdecode(b"caf\xe9.amc"), "-o", "c.h5"],
        lambda d: (d / os.fsdecode(b"caf\xe9.amc")).write_bytes((d / "w1.amc").read_bytes()),
        ["expected a file name in UTF-8", "found a byte that is not UTF-8"],
    ),
    "2 convert: an ASF name that is not UTF-8": (
        ["convert", os.fsdecode(b"sk\xff.asf"), "w1.amc", "-o", "c.h5"],
        lambda d: (d / os.fsdecode(b"sk\xff.asf")).write_bytes((d / "tiny.asf").read_bytes()),
        ["expected a file name in UTF-8"],
    ),
    "13 convert: a tab in the AMC's name": (
        ["convert", "tiny.asf", "a\tb.amc", "-o", "c.h5"],
        lambda d: (d / "a\tb.amc").write_bytes((d / "w1.amc").read_bytes()),
        ["expected a file name usable as the clip name", "or --name", "'\\t'"],
    ),
    "13 convert --name with a newline": (
        ["convert", "tiny.asf", "w1.amc", "-o", "c.h5", "--name", "a\nb"],
        None,
        ["ERROR --name: expected a name with no control character", "'\\n'"],
    ),
    "13 convert --subject with a CR": (
        ["convert", "tiny.asf", "w1.amc", "-o", "c.h5", "--subject", "a\rb"],
        None,
        ["ERROR --subject:"],
    ),
    "3 convert --name with U+2029": (
        ["convert", "tiny.asf", "w1.amc", "-o", "c.h5", "--name", "a\u2029b"],
        None,
        ["ERROR --name:", "'\\u2029'"],
    ),
    "3 render --dataset with U+2029 (was: raqm_layout crash)": (
        [*RENDER[:-5], "--dataset", "a\u2029b", "--no-mp4", "--plots-dir", "pl"],
        None,
        ["ERROR --dataset: expected a name with no control character"],
    ),
    "13 segment: a clip named with a tab (a crafted file)": (
        SEGMENT,
        set_attr("c1.h5", "name", "a\tb"),
        ["c1.h5:"],
    ),
    "3 render: a clip named with U+2029 in a crafted segments file": (
        RENDER,
        replace(
            "segments.h5",
            "clip_names",
            np.array([b"w1", "w\u2029".encode()], dtype=h5py.string_dtype("utf-8", 8)),
            chunks=True,
            fletcher32=True,
        ),
        ["segments.h5: expected"],
    ),
    "13 metrics: a path.tsv clip name with a CR": (
        [*MET, "--path", "path.tsv"],
        path_row("clip", "w\r2", 1),
        ["path.tsv:"],
    ),
    # 4: shards
    "4 distances --shard beyond 1000": (
        [*DISTANCES, "--shard", "1/10000000000000000000"],
        None,
        ["ERROR --shard: expected --shard K/S with 1 ≤ K ≤ S ≤ 1000"],
    ),
    "4 distances --shard with other digits": (
        [*DISTANCES, "--shard", "1/\u0663"],
        None,
        ["ERROR --shard:"],
    ),
    # 6, 9: --follow bounds
    **{
        f"6/9 synthesize --follow {spec}": (
            [*SYN, "--follow", spec],
            None,
            ["ERROR --follow: expected"],
        )
        for spec in (
            "circle:1e308",
            "circle:1e-300",
            "line:1e300",
            "circle:1e5",
            "line:1e7",
            "zigzag:1e-6:100",
            "figure8:1e4",
        )
    },
    "6 --follow file: a point at 1e200": (
        [*SYN, "--follow", "p.json"],
        write("p.json", '{"points": [[0, 0], [1e200, 0]]}'),
        ["p.json: expected a number in"],
    ),
    "6 --follow file: length 1e308": (
        [*SYN, "--follow", "p.json"],
        write("p.json", '{"shape": "circle", "size": 2, "length": 1e308}'),
        ["p.json: expected"],
    ),
    "9 --follow longer than --frames can walk": (
        [*SYN, "--follow", "line:1000", "-n", "100"],
        None,
        ["ERROR "],
    ),
    # 7: JSON
    "7 --follow file nested 100,000 deep (was: RecursionError)": (
        [*SYN, "--follow", "p.json"],
        write("p.json", "[" * 100_000 + "]" * 100_000),
        ["p.json: expected JSON nested less deep"],
    ),
    "7 render: graph.json not UTF-8": (
        RENDER,
        write("graph.json", b"\xff\xfe{}"),
        ["graph.json:1:"],
    ),
    "7 render: graph.json a list": (
        RENDER,
        write("graph.json", "[1,2,3]"),
        ["graph.json: expected a JSON object"],
    ),
    "7 render: graph.json with a 5,000-digit integer": (
        RENDER,
        write("graph.json", '{"threshold": 1' + "0" * 5000 + "}"),
        ["graph.json: expected JSON with finite numbers"],
    ),
    "7 render: graph.json threshold a string": (
        RENDER,
        graph_json(threshold="x"),
        ["graph.json: expected 'threshold' a finite number"],
    ),
    "16 render: graph.json with NaN (was: rendered silently)": (
        RENDER,
        lambda d: (d / "graph.json").write_text('{"threshold": NaN}'),
        ["graph.json:1: expected JSON with finite numbers, found NaN"],
    ),
    # 8, 14: HDF5 layouts
    "8 segment: positions as strings": (
        SEGMENT,
        replace("c1.h5", "positions", np.full((240, 4, 3), b"x")),
        ["c1.h5: expected dataset 'positions' of floats"],
    ),
    "8 segment: positions 4-D": (
        SEGMENT,
        replace("c1.h5", "positions", np.zeros((240, 4, 3, 1))),
        ["expected dataset 'positions'"],
    ),
    "8 segment: positions a scalar": (
        SEGMENT,
        replace("c1.h5", "positions", np.float64(1.0)),
        ["expected dataset 'positions'"],
    ),
    "8 segment: @fps = 'abc'": (
        SEGMENT,
        set_attr("c1.h5", "fps", "abc"),
        ["c1.h5: expected @fps finite and > 0, found 'abc'"],
    ),
    "8 segment: a soft link to itself": (
        SEGMENT,
        h5edit("c1.h5", lambda h5: h5.__setitem__("loop", h5py.SoftLink("/loop"))),
        ["'loop' is a soft link"],
    ),
    "8 distances: segment_clip out of range": (
        DISTANCES,
        edit_array("segments.h5", "segment_clip", lambda a: a.__setitem__(1, 99)),
        ["segments.h5: expected numbers in 0…1 in dataset 'segment_clip', found 99 at row 1"],
    ),
    "8 distances: clip_offset decreasing": (
        DISTANCES,
        edit_array("segments.h5", "clip_offset", lambda a: a.__setitem__(1, 0)),
        ["segments.h5: expected"],
    ),
    "8 distances: @blend 0 (was: two RuntimeWarnings first)": (
        DISTANCES,
        set_attr("segments.h5", "blend", 0),
        ["segments.h5: expected @blend an integer in 1…30, found 0"],
    ),
    "8 distances: @blend > length": (
        DISTANCES,
        set_attr("segments.h5", "blend", 31),
        ["segments.h5: expected @blend"],
    ),
    "8 distances: clip_names too short": (
        DISTANCES,
        replace("segments.h5", "clip_names", np.array([b"w1"]), chunks=True, fletcher32=True),
        ["segments.h5: expected dataset 'clip_offset' of shape (2)"],  # clips = names
    ),
    "8 graph: distances as strings": (
        ["graph", "distances.h5", "segments.h5", "-o", "g.graphml"],
        replace("distances.h5", "distances", np.full((18, 18), b"1.0")),
        ["distances.h5: expected"],
    ),
    "14 segment: parents forming a cycle": (
        SEGMENT,
        edit_array("c1.h5", "parents", lambda a: a.__setitem__(slice(1, 3), [2, 1])),
        ["c1.h5: expected parents of the stored ASF's hierarchy"],
    ),
    "14 segment: parents out of range": (
        SEGMENT,
        edit_array("c1.h5", "parents", lambda a: a.__setitem__(2, 40)),
        ["c1.h5: expected parents"],
    ),
    "14 segment: 3 joint names for 4 joints": (
        SEGMENT,
        replace("c1.h5", "joint_names", np.array([b"a", b"b", b"c"])),
        ["c1.h5: expected dataset 'joint_names'"],
    ),
    "14 segment: positions int8": (
        SEGMENT,
        replace("c1.h5", "positions", np.zeros((240, 4, 3), np.int8)),
        ["found int8"],
    ),
    "14 segment: positions complex": (
        SEGMENT,
        replace("c1.h5", "positions", np.zeros((240, 4, 3), complex)),
        ["found complex128"],
    ),
    "14 segment: positions (F, J, 2)": (
        SEGMENT,
        replace("c1.h5", "positions", np.zeros((240, 4, 2))),
        ["found shape (240, 4, 2)"],
    ),
    "14 segment: @meters_per_unit nan": (
        SEGMENT,
        set_attr("c1.h5", "meters_per_unit", float("nan")),
        ["expected @meters_per_unit finite and > 0"],
    ),
    "14 segment: @n_frames -5": (
        SEGMENT,
        set_attr("c1.h5", "n_frames", -5),
        ["expected @n_frames an integer ≥ 1, found -5"],
    ),
    "14 distances: a negative segment_start": (
        DISTANCES,
        edit_array("segments.h5", "segment_start", lambda a: a.__setitem__(1, -3)),
        ["expected numbers ≥ 0 in dataset 'segment_start', found -3 at row 1"],
    ),
    # 10: endless inputs and what is not a regular file
    "10 convert: the AMC is /dev/zero": (
        ["convert", "tiny.asf", "/dev/zero", "-o", "c.h5"],
        None,
        ["/dev/zero: expected an AMC file, found a character device"],
    ),
    "10 convert: the ASF is /dev/urandom": (
        ["convert", "/dev/urandom", "w1.amc", "-o", "c.h5"],
        None,
        ["/dev/urandom: expected an ASF file, found a character device"],
    ),
    "10 convert: the AMC is a FIFO": (
        ["convert", "tiny.asf", "f.amc", "-o", "c.h5"],
        fifo("f.amc"),
        ["f.amc: expected an AMC file, found a pipe"],
    ),
    "10 synthesize: the GraphML is /dev/zero": (
        ["synthesize", "/dev/zero", "segments.h5", "-o", "s.amc", "-n", "100"],
        None,
        ["/dev/zero: expected a GraphML file"],
    ),
    "10 metrics: path.tsv a link to /dev/zero": (
        [*MET, "--path", "path.tsv"],
        symlink("path.tsv", "/dev/zero"),
        ["path.tsv: expected a path.tsv", "character device"],
    ),
    "10 synthesize: --follow /dev/zero": (
        [*SYN, "--follow", "/dev/zero"],
        None,
        ["/dev/zero: expected a path JSON file", "character device"],
    ),
    "10 segment: the clip is a FIFO": (SEGMENT, fifo("c1.h5"), ["c1.h5:", "found a pipe"]),
    # 12: declared sizes against the stored data
    "12 segment: 3,000,000 frames declared, none stored": (
        SEGMENT,
        replace("c1.h5", "positions", shape=(3_000_000, 4, 3), dtype="f8", chunks=(4096, 4, 3)),
        ["expected dataset 'positions' stored whole", "found 0 of its 733 chunks stored"],
    ),
    "12 segment: 10**12 frames declared": (
        SEGMENT,
        replace("c1.h5", "positions", shape=(10**12, 4, 3), dtype="f8", chunks=(1 << 16, 4, 3)),
        ["expected dataset 'positions' stored whole"],
    ),
    # 15: one path.tsv reader
    **{
        f"15 {cmd}: path.tsv {what}": (argv, setup, [needle])
        for cmd, argv in (("metrics", [*MET, "--path", "path.tsv"]), ("render", RENDER))
        for what, setup, needle in (
            ("empty", write("path.tsv", ""), "path.tsv:1: expected the header columns"),
            (
                "rows not tiling the output",
                lambda d: (d / "path.tsv").write_text(
                    "".join(
                        ln
                        for k, ln in enumerate((d / "path.tsv").open())
                        if k != 2  # the second row gone
                    )
                ),
                "path.tsv:3: expected output_start",
            ),
            ("output_stop 10**17", path_row("output_stop", str(10**17)), "path.tsv:"),
        )
    },
    "15 metrics: a clip not in the segments": (
        [
            "metrics",
            "out.amc",
            "--asf",
            "tiny.asf",
            "--sources",
            "segments.h5",
            "--path",
            "path.tsv",
        ],
        path_row("clip", "zz", 1),
        "path.tsv:2: expected clips of the segments".split("|"),
    ),
    "15 render: a clip not in the segments": (
        RENDER,
        path_row("clip", "zz", 1),
        "path.tsv:2: expected clips of the segments".split("|"),
    ),
    # 16: ASCII node ids, ASF limits
    "16 synthesize: GraphML node id ٣": (
        [*SYN, "-n", "100"],
        graphml_node_id("3", "\u0663"),
        ["graph.graphml: expected node ids that are segment indices (ASCII digits)"],
    ),
    "16 convert: words after the limits pairs": (
        ["convert", "tiny.asf", "w1.amc", "-o", "c.h5"],
        asf_line("limits (-160.0 20.0)", "limits (-160.0 20.0) extra 7"),
        ["tiny.asf:", "expected '(min max)' limits (pairs only)"],
    ),
    "16 convert: a number after the last pair": (
        ["convert", "tiny.asf", "w1.amc", "-o", "c.h5"],
        asf_line("limits (-160.0 20.0)", "limits (-160.0 20.0) 5"),
        ["tiny.asf:", "(pairs only)"],
    ),
    # 21: one stderr line
    "21 graph --auto-degree nan: named as itself, before the distances are read": (
        ["graph", "distances.h5", "segments.h5", "-o", "g.graphml", "--auto-degree", "nan"],
        replace("distances.h5", "distances", np.full((18, 18), b"x")),  # read first: named
        ["ERROR --auto-degree: expected --auto-degree ≥ 0, found nan"],
    ),
    "21 graph --successor-factor 0 before the distances are read": (
        ["graph", "distances.h5", "segments.h5", "-o", "g.graphml", "--successor-factor", "0"],
        replace("distances.h5", "distances", np.full((18, 18), b"x")),
        ["ERROR --successor-factor:"],
    ),
}


def _one_error(capsys, needles) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and ERROR_LINE.fullmatch(err[0]), err
    for n in needles:
        assert n in err[0], (n, err[0])
    return err[0]


@pytest.mark.parametrize("name", list(CASES))
def test_hostile_input_is_one_typed_error_and_no_output(work: Path, capsys, name: str) -> None:
    argv, setup, needles = CASES[name]
    if setup:
        setup(work)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a warning would be a second stderr line
        assert run(argv) == 2
    _one_error(capsys, needles)
    assert not [p for p in OUTPUTS if (work / p).exists()], name
    assert not list(work.rglob(".*.tmp"))


def test_a_file_name_that_is_utf8_but_not_ascii_converts(work: Path, capsys) -> None:
    """The door refuses what cannot be written, not what is merely unusual."""
    (work / "データ🙂.amc").write_bytes((work / "w1.amc").read_bytes())
    assert run(["convert", "tiny.asf", "データ🙂.amc", "-o", "c.h5"]) == 0
    with h5py.File(work / "c.h5") as h5:
        assert h5.attrs["name"] == "データ🙂"


def test_a_segment_of_too_short_clips_prints_only_the_error(work: Path, capsys) -> None:
    (work / "short.amc").write_text("".join((work / "w1.amc").open().readlines()[:30]))
    assert run(["convert", "tiny.asf", "short.amc", "-o", "short.h5"]) == 0
    capsys.readouterr()
    assert run(["segment", "short.h5", "-o", "s2.h5"]) == 2
    line = _one_error(capsys, ["short.h5: expected at least one clip long enough"])
    assert "WARNING" not in line and not (work / "s2.h5").exists()
    assert run(["segment", "short.h5", "c1.h5", "-o", "s2.h5"]) == 0  # kept: the warning alone
    assert capsys.readouterr().err.startswith("WARNING short.h5: skipped")


def test_figures_with_names_the_font_lacks_print_no_warning(tmp_path: Path) -> None:
    from mgpipe.viz.render.canvas import new_figure, save_figure

    fig = new_figure((2.0, 2.0))
    fig.suptitle("数据 🙂")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        save_figure(fig, tmp_path / "t.png")
    assert (tmp_path / "t.png").stat().st_size > 0


def test_a_shard_beyond_the_segments_is_an_empty_shard(work: Path, capsys) -> None:
    """More shards than segments (was: a crash): the shard beyond the rows holds none."""
    assert run([*DISTANCES, "--shard", "1/1000"]) == 0
    with h5py.File(work / "d2.h5") as h5:
        assert h5.attrs["row_start"] == h5.attrs["row_stop"]


def test_the_schema_bounds_shards_as_the_cli_does() -> None:
    import yaml

    from mgpipe.graph.blocks import MAX_SHARDS

    schema = Path(__file__).resolve().parents[1] / "workflow/schemas/config.schema.yaml"
    shards = yaml.safe_load(schema.read_text())["properties"]["distance"]["properties"]["shards"]
    assert shards["maximum"] == MAX_SHARDS == 1000


def test_render_refused_on_a_full_disk_keeps_none_of_its_figures(
    work: Path, capsys, monkeypatch
) -> None:
    """The GIF is written last; the disk fills there: the five PNGs written before go too."""
    import errno

    import mgpipe.viz.render as render_pkg
    from mgpipe.io.atomic import atomic_path

    def full(inp, gif, **kw) -> None:
        with atomic_path(gif) as tmp:
            tmp.write_bytes(b"GIF89a")
            raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(render_pkg, "render_animation", full)
    assert run([*RENDER, "--gif", "a.gif"]) == 2
    _one_error(capsys, ["a.gif:", "disk"])
    assert not (work / "a.gif").exists()
    assert not list(work.glob("pl/*.png"))
    assert not list(work.rglob(".*.tmp"))


def test_a_graph_whose_summary_cannot_be_written_keeps_no_graphml(built: Path, tmp_path) -> None:
    """GraphML and graph.json are one output: the JSON refused, the GraphML goes too."""
    from mgpipe.core.errors import InputError
    from mgpipe.graph.build import build_graph
    from mgpipe.graph.distances_file import open_distances
    from mgpipe.graph.graph_file import write_graph
    from mgpipe.graph.segments import read_segments

    seg = read_segments(built / "segments.h5", frames=False)
    with open_distances(built / "distances.h5") as df:
        result = build_graph(df.distances[()], seg)
    (tmp_path / "g.json").mkdir()  # where the summary goes: a folder
    with pytest.raises(InputError, match="g.json"):
        write_graph(tmp_path / "g.graphml", result, seg, segments_fingerprint=seg.fingerprint)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.json"]
