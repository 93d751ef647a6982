"""The README's measured tables and the one command that regenerates them (issue 22 #11):
``benchmarks/readme_figures.py`` reads what the benchmarks print as they print it, and every
measured table in the README says what made it and when."""

from __future__ import annotations

import re
import runpy
import sys

from conftest import REPO

BENCH = REPO / "benchmarks"


def _module(name: str) -> dict:
    sys.path.insert(0, str(BENCH))
    try:
        return runpy.run_path(str(BENCH / f"{name}.py"), run_name=name)
    finally:
        sys.path.remove(str(BENCH))


def test_quality_rows_are_read_as_the_benchmark_prints_them():
    """A mean row made by quality_table.py's own ``row`` comes back cell for cell."""
    qt, rf = _module("quality_table"), _module("readme_figures")
    f = dict(sk=0.2013, sk_src=0.164, skate=26.72, skate_src=21.2, pen=0.1, pen_src=0.2)
    f.update(float=13.6, float_src=113.9, fd=1.22, p=0.62, r=0.82, step=0.76, acc=0.41)
    f.update(blend=0.24, trpm=173.5, time=2.7)
    head = "walk: 16 clips, 232 segments, threshold 6.63 (…), built in 9 s"
    on = dict(f, sk=0.18, skate=19.7)
    text = "\n".join([head, qt["HEAD"], qt["row"]("mean", "off", f), qt["row"]("mean", "all", on)])
    got = rf["parse_quality"](text)
    assert got["walk"]["off"]["sk"] == "0.201|0.164"
    assert got["walk"]["off"]["float"] == "13.6|113.9"
    assert got["walk"]["all"]["skate"] == "19.7|21.2" and got["walk"]["all"]["acc"] == "0.41"
    table = rf["quality_markdown"](text)
    assert "| walk (CMU 16) | 0.201 → **0.180** (0.164) | 26.7 → **19.7** (21.2) |" in table


def test_every_measured_table_says_what_made_it_and_when():
    """Each README section with a table the command makes names the command for that table and
    a date (``Made by … on 2026-…`` or ``Measured on 2026-… before …``)."""
    rf = _module("readme_figures")
    text = (REPO / "README.md").read_text(encoding="utf-8")
    for name, heading in rf["SECTIONS"].items():
        assert heading in text, heading
        section = " ".join(text.split(heading, 1)[1].split("\n### ", 1)[0].split())
        assert re.search(rf"readme_figures\.py (--quick )?--only {name}\b", section), name
        assert re.search(r"(Made by|[Mm]easured) .*?on \d{4}-\d\d-\d\d", section, re.S), name
    assert "python benchmarks/readme_figures.py" in text.split("## Benchmarks", 1)[1]
