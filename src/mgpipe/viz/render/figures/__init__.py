"""The six diagnostic figures, one question each: is the threshold sensible (``distances``), is
the graph well connected (``graph``), where does the motion go (``trajectory``, ``clips``), are
the seams smooth (``transitions``), do planted feet stay planted (``contacts``)."""

from __future__ import annotations

from ...registry import REGISTRY
from .contacts import plot_contacts
from .distances import plot_distances
from .graph import graph_figsize, graph_layout, plot_graph
from .paths import plot_clips, plot_trajectory
from .seams import plot_transitions, seam_peaks, source_values

#: name → ``fn(inputs, out_png) -> Path``, from the figure registry (``mgpipe.viz.registry``);
#: files are ``{plots_dir}/{name}.png``.
FIGURES = {f.name: f.load() for f in REGISTRY}

__all__ = [
    "FIGURES",
    "graph_figsize",
    "graph_layout",
    "plot_clips",
    "plot_contacts",
    "plot_distances",
    "plot_graph",
    "plot_trajectory",
    "plot_transitions",
    "seam_peaks",
    "source_values",
]
