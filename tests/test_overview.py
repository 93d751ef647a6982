"""``mgpipe overview`` (issue 22 #3): a page small enough for the single-file report that plays
the motion and shows the metrics and graph summary as tables; played in Chromium, also as the
``data:`` URL the report makes of it."""

from __future__ import annotations

import base64
import json
from pathlib import Path

import numpy as np
import pytest

from mgpipe.cli.main import main

DATA_URL_LIMIT = 2 * 1024 * 1024  # Chromium loads no data: URL over 2 MB into a frame


@pytest.fixture(scope="module")
def page(built: Path, tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("overview")
    m = d / "metrics.json"
    argv = ["metrics", "--asf", built / "tiny.asf", "--sources", built / "segments.h5"]
    assert (
        main(
            [str(a) for a in argv + ["--path", built / "path.tsv", "--json", m, built / "out.amc"]]
        )
        == 0
    )
    out = d / "overview.html"
    argv = ["overview", "--segments", built / "segments.h5", "--amc", built / "out.amc"]
    argv += ["--path", built / "path.tsv", "--metrics", m, "--graph-summary", built / "graph.json"]
    assert main([str(a) for a in argv + ["-o", out, "--title", "tiny"]]) == 0
    return out


def _data(page: Path) -> dict:
    text = page.read_text(encoding="utf-8")
    start = text.index('<script id="motion" type="application/json">') + 44
    return json.loads(text[start : text.index("</script>", start)])


def test_small_enough_for_a_data_url_twice_over(page):
    size = page.stat().st_size
    assert size * 4 / 3 * 4 / 3 < DATA_URL_LIMIT, size  # base64 of base64 still fits


def test_embeds_the_motion_at_30_fps_in_centimetres(built, page):
    from mgpipe.graph.segments import read_segments
    from mgpipe.io.amc import parse_amc
    from mgpipe.motion.kinematics import motion_positions

    seg = read_segments(built / "segments.h5", frames=False)
    pos = motion_positions(seg.skeleton, parse_amc(built / "out.amc", seg.skeleton), seg.rig)
    pos = pos * seg.meters_per_unit
    d = _data(page)
    shown = np.frombuffer(base64.b64decode(d["positions"]), "<i2").reshape(-1, len(d["parents"]), 3)
    assert d["fps"] == 30.0 and shown.shape[0] == 150  # 600 frames at 120 fps, every 4th
    assert np.abs(shown / 100.0 - pos[::4]).max() <= 0.005 + 1e-9


def test_tables_not_downloads(page):
    text = page.read_text(encoding="utf-8")
    assert "<th>graph.json</th>" in text and "<td>nodes</td>" in text
    assert "<pre>" in text and "skating" in text  # the metrics table mgpipe metrics prints
    assert "True" not in text.split("<h3>Graph</h3>")[1].split("<h3>Metrics")[0]  # yes/no


def _browser():
    from browser import Chromium, chromium_path

    if chromium_path() is None:
        pytest.skip("chromium is not installed (Debian: apt-get install -y chromium)")
    pytest.importorskip("websocket", reason="websocket-client is not installed (the test extra)")
    return Chromium(900, 700)


@pytest.mark.slow
@pytest.mark.parametrize("as_data_url", [False, True])
def test_plays_in_chromium(page, tmp_path, as_data_url):
    """The frame moves on with the clock and the canvas shows a skeleton, opened as a file or
    as the report opens it (a data: URL)."""
    from PIL import Image

    with _browser() as b:
        if as_data_url:
            url = "data:text/html;base64," + base64.b64encode(page.read_bytes()).decode()
            since = len(b.events)
            b.send("Page.navigate", url=url)
            b.wait_event("Page.loadEventFired", since)
        else:
            b.open(page)
        first = int(b.evaluate("document.body.dataset.frame"))
        b.evaluate("new Promise(r => setTimeout(r, 1200))")
        later = int(b.evaluate("document.body.dataset.frame"))
        shot = np.asarray(Image.open(b.screenshot(tmp_path / "overview.png")).convert("RGB"))
        errors = b.errors()
    assert errors == []
    assert later > first + 10, (first, later)  # about 36 frames at 30 fps in 1.2 s
    grey = (np.abs(shot.astype(int) - 0x55).max(axis=-1) <= 24).sum()
    assert grey > 200, "no skeleton drawn"
