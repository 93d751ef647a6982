"""Rendered diagnostics: figures a reader checks a motion graph and its synthesized motion with,
and an animation to see the motion itself (layouts: docs/formats.md, "Render").

- ``inputs``: reading the stage outputs once (``load_inputs`` → ``RenderInputs``)
- ``figures``: the six PNGs (``FIGURES``), on the shared ``canvas``
- ``camera``: the chase camera and the projection
- ``animation``: the GIF (and an MP4 when ffmpeg is there)

All outputs are deterministic for equal inputs and written atomically.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from ...io.atomic import all_or_nothing
from .animation import GIF_SIZE, render_animation
from .canvas import DPI, FIGSIZE
from .figures import FIGURES
from .inputs import PathTable, RenderInputs, load_inputs, read_path_table

__all__ = [
    "DPI",
    "FIGSIZE",
    "FIGURES",
    "GIF_SIZE",
    "PathTable",
    "RenderInputs",
    "load_inputs",
    "read_path_table",
    "render_all",
    "render_animation",
]


def render_all(
    inp: RenderInputs,
    plots_dir: str | os.PathLike,
    gif: str | os.PathLike | None,
    fps_out: float = 30.0,
    seconds: float = 10.0,
    mp4: str | os.PathLike | None = None,
) -> dict[str, float]:
    """Write every figure (``plots_dir/{name}.png``) and the animation; returns seconds per
    output."""
    times: dict[str, float] = {}
    with all_or_nothing():  # a refusal (a full disk) keeps none of the figures
        for name, fn in FIGURES.items():
            t0 = time.perf_counter()
            fn(inp, Path(plots_dir) / f"{name}.png")
            times[name] = time.perf_counter() - t0
        if gif is not None:
            t0 = time.perf_counter()
            render_animation(inp, gif, fps_out=fps_out, seconds=seconds, mp4=mp4)
            times["animation"] = time.perf_counter() - t0
    return times
