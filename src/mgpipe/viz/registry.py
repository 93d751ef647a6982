"""The render stage's figures, one list: what ``mgpipe render`` draws, what the workflow asks for
(``mgpipe.workflow.targets``) and which caption the report shows with each.

A new figure is a ``plot_*`` function in a module of ``mgpipe.viz.render.figures``, one line
here and its caption file in ``workflow/report/``; tests/test_render.py checks all three.

The functions are named, not imported: the workflow reads this list on every plan, and importing
the figures (matplotlib) would cost it two seconds. The code hash of the render stage
(``mgpipe.workflow.codehash``) counts a module named this way as imported.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Figure:
    name: str  # the file: {plots_dir}/{name}.png
    function: str  # "module:function", called as fn(inputs, out_png) -> Path
    caption: str  # its report caption: workflow/report/{caption}

    def load(self) -> Callable[..., Path]:
        module, function = self.function.split(":")
        return getattr(importlib.import_module(module), function)


#: In drawing order: is the threshold sensible, is the graph well connected, where does the
#: motion go, are the seams smooth, which clips does it visit, do planted feet stay planted,
#: which corners can the data take.
REGISTRY: tuple[Figure, ...] = (
    Figure("distances", "mgpipe.viz.render.figures.distances:plot_distances", "plot_distances.rst"),
    Figure("graph", "mgpipe.viz.render.figures.graph:plot_graph", "plot_graph.rst"),
    Figure("trajectory", "mgpipe.viz.render.figures.paths:plot_trajectory", "plot_trajectory.rst"),
    Figure(
        "transitions", "mgpipe.viz.render.figures.seams:plot_transitions", "plot_transitions.rst"
    ),
    Figure("clips", "mgpipe.viz.render.figures.paths:plot_clips", "plot_clips.rst"),
    Figure("contacts", "mgpipe.viz.render.figures.contacts:plot_contacts", "plot_contacts.rst"),
    Figure("turning", "mgpipe.viz.render.figures.turning:plot_turning", "plot_turning.rst"),
)
