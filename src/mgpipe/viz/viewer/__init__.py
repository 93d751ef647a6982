"""A self-contained HTML viewer of a synthesized motion: the skeleton in 3D, orbit, play, scrub.

One file, no network: plotly.js (shipped inside the ``plotly`` Python package) is inlined, the
motion is embedded once as JSON (``<script type="application/json" id="mgpipe-viewer-data">``)
and a small player script moves the skeleton with ``Plotly.update`` on the browser's animation
clock. The clock decides the frame (frame = elapsed real time × embedded fps), so playback runs at
real speed however fast the machine draws; a slow machine shows fewer frames, never slower motion.
Plotly's own animation frames play every frame in turn, so slow drawing slows the motion; they
were measured slower and larger (docs/formats.md, benchmarks/bench_viewer.py).

Frames are subsampled to ``fps_view`` (every ``step``-th output frame), and positions are stored
as integers of 0.1 mm (``scale`` = 1e-4 m), so the file stays small and parsing the data back
gives the FK positions to 5e-5 m. Equal inputs give byte-identical files (fixed element ids,
no timestamps).

The package holds the page's parts as files: ``page.html``, ``viewer.css`` and ``player.js``
(package data, linted as JavaScript by eslint and checked by ``node --check``), and the Python
that fills them in:

- ``motion``: the stage outputs read into a ``ViewerMotion`` (``load_motion``)
- ``data``: the embedded JSON (``viewer_data``, ``read_viewer_data``), the ids and colours
- ``figures``: the plotly scene and timeline
- ``page``: the assets put together (``build_html``, ``write_viewer``)
"""

from __future__ import annotations

from .data import (
    BLEND_COLOR,
    DATA_ID,
    FIGURES_ID,
    SCALE,
    SCENE_ID,
    SEAM_COLOR,
    SHADOW_COLOR,
    SIDE_COLORS,
    TIMELINE_ID,
    frame_step,
    read_viewer_data,
    viewer_data,
    views,
)
from .figures import scene_figure, timeline_figure
from .motion import ViewerMotion, load_motion
from .page import build_html, every, summary_text, write_viewer

__all__ = [
    "BLEND_COLOR",
    "DATA_ID",
    "FIGURES_ID",
    "SCALE",
    "SCENE_ID",
    "SEAM_COLOR",
    "SHADOW_COLOR",
    "SIDE_COLORS",
    "TIMELINE_ID",
    "ViewerMotion",
    "build_html",
    "every",
    "frame_step",
    "load_motion",
    "read_viewer_data",
    "scene_figure",
    "summary_text",
    "timeline_figure",
    "viewer_data",
    "views",
    "write_viewer",
]
