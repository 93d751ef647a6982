"""``mgpipe info`` summarises every file mgpipe reads or writes (issue 22 #9), on the tiny
pipeline's own files."""

from __future__ import annotations

import json

import pytest

from mgpipe.cli.main import main


def _info(capsys, *argv) -> str:
    assert main(["info", *map(str, argv)]) == 0
    return capsys.readouterr().out


def test_info_segments_says_segments_clips_seconds_contacts(built, capsys):
    out = _info(capsys, built / "segments.h5")
    assert "18 segments of L = 30 frames" in out and "from 2 clips" in out
    assert "540 frames = 4.5 s at 120 fps" in out
    assert "contacts (heel or toe planted)" in out and "left foot" in out
    assert "@format: mgpipe-segments" in out  # and the layout below the summary


def test_info_distances_graph_walk(built, capsys):
    assert "18×18 joint_angle" in _info(capsys, built / "distances.h5")
    out = _info(capsys, built / "graph.graphml")
    assert "18 nodes, 22 transitions and 16 natural edges, over 2 clips" in out
    out = _info(capsys, built / "graph.json")
    assert out.startswith(f"{built / 'graph.json'}: graph summary")
    out = _info(capsys, built / "path.tsv")
    assert "600 output frames" in out and "8 transitions" in out and "1 distinct clip\n" in out


def test_info_text_formats(built, tmp_path, capsys):
    out = _info(capsys, built / "out.amc")
    assert "600 frames = 5.0 s at 120 fps" in out and "--asf" in out
    out = _info(capsys, built / "out.amc", "--asf", built / "tiny.asf", "--fps", "60")
    assert "600 frames = 10.0 s at 60 fps" in out and "root travels" in out
    assert "ASF skeleton" in _info(capsys, built / "tiny.asf")
    bvh = tmp_path / "c1.bvh"
    assert main(["export", str(built / "c1.h5"), "-o", str(bvh)]) == 0
    capsys.readouterr()
    assert "240 frames = 2.0 s at 120 fps" in _info(capsys, bvh)
    follow = tmp_path / "loop.json"
    follow.write_text(json.dumps({"shape": "circle", "size": 3}))
    assert "18.8 m, a loop" in _info(capsys, follow)


def test_info_metrics_json(built, tmp_path, capsys):
    js = tmp_path / "metrics.json"
    argv = ["metrics", "--asf", built / "tiny.asf", "--sources", built / "segments.h5"]
    argv += ["--path", built / "path.tsv", "--json", js, built / "out.amc"]
    assert main([str(a) for a in argv]) == 0
    capsys.readouterr()
    out = _info(capsys, js)
    assert "metrics (mgpipe metrics)" in out and "skating" in out


@pytest.mark.parametrize(
    "name, text, found",
    [
        ("notes.md", "# notes\n", "found .md"),
        ("other.json", '{"a": 1}', "found other JSON"),
        ("broken.json", "{\n  1", "broken.json:2: expected JSON"),
    ],
)
def test_info_refuses_in_one_line(tmp_path, capsys, name, text, found):
    p = tmp_path / name
    p.write_text(text)
    assert main(["info", str(p)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("ERROR ") and found in err[0], err
