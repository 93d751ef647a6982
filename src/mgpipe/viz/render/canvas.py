"""What every figure shares: sizes, one colour per clip, top-view axes, deterministic PNGs.

Figures use matplotlib's object API with the Agg canvas (no display, no pyplot global state). Top
views look down the −Y axis: x to the right, z downwards on screen (so left turns look like left
turns); both axes are metres at equal scale.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure

from ...io.atomic import atomic_path

DPI = 100
#: Figure sizes in inches (pixels = inches × DPI); ``graph`` grows with the number of clips.
FIGSIZE = {
    "distances": (12.0, 5.6),
    "trajectory": (8.0, 7.0),
    "transitions": (13.0, 8.5),
    "clips": (8.0, 7.0),
    "contacts": (13.0, 6.0),
    "turning": (8.0, 5.0),
}
PNG_METADATA = {"Software": None}


def clip_colors(n: int) -> np.ndarray:
    """(n, 3) RGB in 0…1, one per clip, the same in every figure and the animation."""
    cmap = matplotlib.colormaps["tab10" if n <= 10 else "tab20" if n <= 20 else "turbo"]
    if n <= 20:
        return np.asarray(cmap.colors)[:n, :3]
    return cmap(np.linspace(0.05, 0.95, n))[:, :3]


def new_figure(size: tuple[float, float]) -> Figure:
    return Figure(figsize=size, dpi=DPI, layout="constrained")


def save_figure(fig: Figure, path: str | os.PathLike) -> Path:
    """Atomic, deterministic PNG (explicit format because the temp name has no .png suffix). A
    name in a script the font lacks (CJK, emoji) draws as boxes, without one warning line per
    missing glyph on stderr."""
    with atomic_path(path) as tmp, warnings.catch_warnings():
        warnings.filterwarnings("ignore", r"Glyph \d+ .*missing from font", UserWarning)
        fig.savefig(tmp, format="png", dpi=DPI, metadata=PNG_METADATA)
    return Path(path)


def top_view(points: np.ndarray, mpu: float) -> tuple[np.ndarray, np.ndarray]:
    """Ground coordinates (x, z) in metres of points (…, 3) in ASF units."""
    return points[..., 0] * mpu, points[..., 2] * mpu


def top_axes(ax) -> None:
    """Equal-scale metre axes looking down −Y (z grows downwards on screen)."""
    ax.set_aspect("equal", adjustable="datalim")
    ax.invert_yaxis()
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)   [top view, looking down −Y]")
    ax.grid(True, lw=0.4, alpha=0.5)


def colored_path(
    ax, x: np.ndarray, z: np.ndarray, clip_index: np.ndarray, colors: np.ndarray, lw: float
) -> LineCollection:
    """A path (F,) drawn as F−1 pieces, each in the colour of the clip of its end frame."""
    pts = np.stack([x, z], axis=1)
    pieces = np.stack([pts[:-1], pts[1:]], axis=1)
    lines = LineCollection(pieces, colors=colors[clip_index[1:]], linewidths=lw, capstyle="round")
    ax.add_collection(lines)
    ax.update_datalim(pts)
    ax.autoscale_view()
    return lines
