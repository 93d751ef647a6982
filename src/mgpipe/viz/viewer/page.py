"""The page: ``page.html`` (a ``str.format`` template) around ``viewer.css`` and ``player.js``,
the plotly.js bundle, the embedded data and figures.

The CSS and JavaScript are package data, plain files a linter and ``node --check`` read
(tests/test_viewer.py); the few UPPER_CASE tokens in them (the element ids, the blend colour)
are filled in here, each checked to occur, so the files stay valid CSS and JavaScript.
"""

from __future__ import annotations

import functools
import html
import json
import os
import time
from importlib import resources

from ...io.atomic import write_text
from .data import BLEND_COLOR, DATA_ID, FIGURES_ID, SCENE_ID, TIMELINE_ID, viewer_data
from .figures import scene_figure, timeline_figure
from .motion import ViewerMotion, load_motion

#: The package data files the page is made of (pyproject.toml declares them).
ASSETS = ("page.html", "viewer.css", "player.js")


@functools.cache
def asset(name: str) -> str:
    """One of ``ASSETS``, as text."""
    return resources.files(__package__).joinpath(name).read_text(encoding="utf-8")


def _fill(text: str, tokens: dict[str, str]) -> str:
    """``text`` with each token replaced, in order; a token that does not occur is a bug."""
    for token, value in tokens.items():
        if token not in text:
            raise AssertionError(f"viewer asset lost its {token} token")
        text = text.replace(token, value)
    return text


def player_js() -> str:
    return _fill(
        asset("player.js"),
        {
            "DATA_ID": DATA_ID,
            "FIGURES_ID": FIGURES_ID,
            "SCENE_ID": SCENE_ID,
            "TIMELINE_ID": TIMELINE_ID,
        },
    )


def viewer_css() -> str:
    tokens = {"BLEND_COLOR": BLEND_COLOR, "SCENE_ID": SCENE_ID, "TIMELINE_ID": TIMELINE_ID}
    return _fill(asset("viewer.css"), tokens)


def _json(obj) -> str:
    """Compact JSON that is safe inside a <script> element."""
    text = json.dumps(obj, separators=(",", ":"), ensure_ascii=False, allow_nan=False)
    return text.replace("<", "\\u003c")


def _checked(fig: dict) -> dict:
    """The figure through plotly's validators (a misspelt attribute fails here, not silently in
    the browser), as plain JSON-ready data."""
    import plotly.graph_objects as go

    return json.loads(go.Figure(fig).to_json(validate=False))


def build_html(m: ViewerMotion, fps_view: float = 30.0) -> tuple[str, dict]:
    """The page and its embedded data."""
    from plotly.offline import get_plotlyjs

    data = viewer_data(m, fps_view)
    figures = {
        "scene": _checked(scene_figure(data, m)),
        "timeline": _checked(timeline_figure(data, m)),
    }
    title = f"mgpipe viewer — {m.title}"
    page = asset("page.html").format(
        title=html.escape(title),
        summary=html.escape(summary_text(data)),
        css=viewer_css(),
        plotlyjs=get_plotlyjs(),
        scene_id=SCENE_ID,
        timeline_id=TIMELINE_ID,
        data_id=DATA_ID,
        data=_json(data),
        figures_id=FIGURES_ID,
        figures=_json(figures),
        player=player_js(),
    )
    return page, data


def every(step: int) -> str:
    """'every frame', 'every 2nd frame', 'every 4th frame'."""
    if step == 1:
        return "every frame"
    suffix = {1: "st", 2: "nd", 3: "rd"}.get(step % 10 if step % 100 not in (11, 12, 13) else 0)
    return f"every {step}{suffix or 'th'} frame"


def summary_text(data: dict) -> str:
    n, k = data["n_frames"], len(data["frames"])
    return (
        f"{n} frames at {data['fps']:g} fps ({n / data['fps']:.1f} s), {len(data['windows'])} "
        f"transitions; {k} frames embedded ({every(data['step'])}: {data['fps_view']:g} per "
        "second), played at real speed. Drag to orbit, scroll to zoom; space: play/pause, "
        "←/→: step; click the timeline to jump."
    )


def write_viewer(
    out: str | os.PathLike,
    segments: str | os.PathLike,
    amc: str | os.PathLike,
    path: str | os.PathLike,
    title: str = "",
    fps_view: float = 30.0,
) -> dict:
    """Build and atomically write the viewer; returns figures for the command's summary."""
    t0 = time.perf_counter()
    m = load_motion(segments, amc, path, title)
    page, data = build_html(m, fps_view)
    write_text(out, page)
    return {
        "frames": data["n_frames"],
        "embedded": len(data["frames"]),
        "step": data["step"],
        "fps_view": data["fps_view"],
        "bytes": len(page.encode("utf-8")),
        "seconds": time.perf_counter() - t0,
    }
