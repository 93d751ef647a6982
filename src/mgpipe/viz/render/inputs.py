"""Reading the stage outputs the figures and the animation show, once, with clear errors.

``load_inputs`` re-reads the synthesized AMC and runs FK on it, so the pictures show the file that
was written, not the arrays synthesis held in memory.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from ...core.checks import name_problem
from ...core.errors import InputError
from ...graph import graph_file as graph_mod
from ...graph.distances_file import open_distances, sample_rows
from ...graph.segments import Segments, read_segments
from ...io.amc import parse_amc
from ...io.graphml import GraphArrays, read_graph_arrays
from ...io.jsontext import read_json
from ...io.pathtable import read_path
from ...motion.kinematics import motion_positions
from ...synth.ground_path import GroundPath


@dataclass
class PathTable:
    """The walk (``path.tsv``): one row per visited segment, frame ranges in output frames."""

    node: np.ndarray  # (S,) segment index
    clip: list[str]  # (S,) clip name
    output_start: np.ndarray  # (S,)
    output_stop: np.ndarray  # (S,)
    transition: np.ndarray  # (S,) bool: entered through a blended transition

    @property
    def n(self) -> int:
        return int(self.node.shape[0])


@dataclass
class RenderInputs:
    """Everything the figures need, read once."""

    dataset: str
    seg: Segments
    distances: np.ndarray  # (S, S): rows and columns ``distance_rows`` of the matrix
    distance_units: str
    metric: str
    graph: GraphArrays  # the pruned graph's nodes and edges as arrays
    threshold: float
    removed: np.ndarray  # segment indices not in the pruned graph
    positions: np.ndarray  # (F, J, 3) synthesized global joint positions, ASF units
    path: PathTable
    graph_summary: dict = field(default_factory=dict)
    distance_rows: np.ndarray | None = None  # (S,) segments of the rows above (None: all N)
    distance_values: np.ndarray | None = None  # off-diagonal values of those rows, all columns
    target: GroundPath | None = None  # the path on the ground it was to follow, if any

    @property
    def fps(self) -> float:
        return self.seg.fps

    @property
    def mpu(self) -> float:
        return self.seg.meters_per_unit


def read_path_table(
    path: str | os.PathLike, seg: Segments | None = None, n_frames: int | None = None
) -> PathTable:
    """``path.tsv`` (``io.pathtable.read_path``) as arrays, checked as a walk of ``seg``'s
    clips and nodes covering ``n_frames`` (when given)."""
    clip_frames = None
    if seg is not None:
        clip_frames = dict(zip(seg.clip_names, np.diff(seg.clip_offset).tolist()))
    rows = read_path(
        path,
        n_frames=n_frames,
        clip_frames=clip_frames,
        n_nodes=None if seg is None else seg.n,
    )
    col = {
        name: np.array([row[name] for row in rows], dtype=np.int64)
        for name in ("node", "output_start", "output_stop", "transition")
    }
    return PathTable(
        node=col["node"],
        clip=[str(row["clip"]) for row in rows],
        output_start=col["output_start"],
        output_stop=col["output_stop"],
        transition=col["transition"].astype(bool),
    )


def read_graph_and_summary(path: str | os.PathLike) -> tuple[GraphArrays, dict]:
    """The pruned graph as arrays, and its summary (``graph.json`` beside it, else GraphML
    attrs)."""
    graph = read_graph_arrays(path)
    summary = dict(graph.attrs)
    side = graph_mod.json_path(path)
    source: str | os.PathLike = path
    if side.exists():
        found = read_json(side, "a JSON graph summary (from 'mgpipe graph')")
        if not isinstance(found, dict):
            raise InputError(
                side,
                None,
                "expected a JSON object (the graph summary)",
                f"found {type(found).__name__}",
            )
        summary.update(found)
        source = side
    for key, required in (("threshold", True), ("scc_fraction", False)):
        v = summary.get(key)
        if v is None and not required:
            continue
        ok = isinstance(v, int | float) and not isinstance(v, bool) and 0 <= v <= 1e300
        if not ok:
            raise InputError(
                source,
                None,
                f"expected '{key}' a finite number ≥ 0 in graph.json or the GraphML attributes",
                f"found {v!r:.40}" if key in summary else "none",
            )
    return graph, summary


def removed_nodes(graph: GraphArrays, n_segments: int) -> np.ndarray:
    """Segments not in the pruned graph (what the summary's ``removed_nodes`` lists)."""
    return np.setdiff1d(np.arange(n_segments, dtype=np.int64), graph.nodes.astype(np.int64))


def load_inputs(
    segments: str | os.PathLike,
    distances: str | os.PathLike,
    graph: str | os.PathLike,
    amc: str | os.PathLike,
    path: str | os.PathLike,
    dataset: str,
) -> RenderInputs:
    """Read every stage's output the figures use; the AMC is re-read so the figures show the
    file."""
    if (why := name_problem(dataset)) is not None:  # a title line: Pillow's layout fails on one
        raise InputError.of_param(
            "dataset", "expected a name with no control character", f"found {why}"
        )
    seg = read_segments(segments, frames=("positions",))  # the figures use only the positions
    rows = sample_rows(seg.n)  # the auto threshold's sample: every row while N ≤ 2000
    with open_distances(distances) as dist_file:
        units, metric, src = dist_file.units, dist_file.metric, dist_file.distances
        shape = tuple(src.shape)
        if shape == (seg.n, seg.n):  # both layouts: the sampled rows in full, never N×N at once
            step = int(rows[1] - rows[0]) if rows.size > 1 else 1
            full = src.sample if dist_file.layout == "csr" else np.asarray(src[0 : seg.n : step])
            dist = np.ascontiguousarray(full[:, rows])
            off = np.ones(full.shape, dtype=bool)
            off[np.arange(rows.size), rows] = False
            values = full[off & np.isfinite(full)]
    if shape != (seg.n, seg.n):
        raise InputError(
            distances,
            None,
            f"expected a {seg.n}×{seg.n} matrix (one row per segment)",
            f"found shape {shape}",
        )
    motion_graph, summary = read_graph_and_summary(graph)
    skel = seg.skeleton
    positions = motion_positions(skel, parse_amc(amc, skel), seg.rig)
    table = read_path_table(path, seg, positions.shape[0])
    return RenderInputs(
        dataset=dataset,
        seg=seg,
        distances=dist,
        distance_units=units,
        metric=metric,
        graph=motion_graph,
        threshold=float(summary["threshold"]),
        removed=removed_nodes(motion_graph, seg.n),
        positions=positions,
        path=table,
        graph_summary=summary,
        distance_rows=rows,
        distance_values=values,
    )


def output_clip_index(inp: RenderInputs) -> np.ndarray:
    """(F,) source clip index of each output frame (a blend window belongs to the segment
    entered)."""
    frames = np.arange(inp.positions.shape[0])
    step = np.searchsorted(inp.path.output_start, frames, side="right") - 1
    return inp.seg.seg_clip[inp.path.node][np.clip(step, 0, None)]


def transition_windows(inp: RenderInputs) -> np.ndarray:
    """(T, 2) output frame ranges [start, stop) of the blends (the first Nb frames of an entered
    segment)."""
    start = inp.path.output_start[inp.path.transition]
    return np.stack([start, np.minimum(start + inp.seg.blend, inp.positions.shape[0])], axis=1)
