"""The motion graph: segments as nodes, the report's transition rules as edges
(docs/design.md §1.3–1.4).

With threshold ``t`` and distances ``d``:

1. ``d_ij < t`` → edge ``i→j`` with ``w = 1/d_ij²`` (no self edge unless asked). ``d`` is floored
   at ``ZERO_FLOOR · t`` first, so an exact match (``d = 0``, e.g. duplicated frames) gets a large
   but finite weight instead of a division by zero.
2. The natural successor ``i→i+1`` (same clip), if rule 1 did not add it, gets
   ``successor_factor · max{w_ij out of i}``; when i has no other edge it gets 1 (probability 1).
3. Out-weights are normalised to transition probabilities.

Then (default) the graph is pruned to its largest strongly connected component, so a walk never
hits a dead end, and renormalised. Everything runs on row blocks of the distance matrix, which may
be an in-memory array or an h5py dataset (large N never needs N² memory at once).

The steps live beside this module: rule 1 in ``edges``, rules 2–3 and the pruning in ``weights``,
the auto threshold in ``threshold``; the files written in ``graph_file``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..core.errors import InputError
from .distances_file import check_distances
from .edges import MinimaPool, candidate_edges, natural_distances, row_spans
from .health import blended_share, warnings
from .segments import Segments
from .sparse_layout import SparseDistances
from .threshold import (
    AUTO_CEILING,
    AUTO_COVERAGE,
    AUTO_DEGREE,
    AUTO_QUANTILE,
    auto_threshold,
    offdiagonal_sample,
)
from .weights import SUCCESSOR_FACTOR, Edges, largest_scc, normalise, report_weights


@dataclass
class GraphResult:
    """The pruned graph's edges and nodes, and the numbers worth reporting."""

    edges: Edges
    nodes: np.ndarray  # kept segment indices, sorted
    threshold: float
    summary: dict[str, Any] = field(default_factory=dict)
    removed: dict[str, list[int]] = field(default_factory=dict)


@dataclass
class _Options:
    """build_graph's rule options, as the steps and the summary need them."""

    successor_factor: float
    self_edges: bool
    local_minima: bool
    prune: bool
    auto_quantile: float
    auto_coverage: float
    auto_degree: float
    auto_ceiling: float


def build_graph(
    dist: Any,
    seg: Segments | None = None,
    *,
    natural_next: np.ndarray | None = None,
    seg_clip: np.ndarray | None = None,
    threshold: float | str = "auto",
    successor_factor: float = SUCCESSOR_FACTOR,
    self_edges: bool = False,
    local_minima: bool = False,
    prune: bool = True,
    auto_quantile: float = AUTO_QUANTILE,
    auto_coverage: float = AUTO_COVERAGE,
    auto_degree: float = AUTO_DEGREE,
    auto_ceiling: float = AUTO_CEILING,
) -> GraphResult:
    """The report's graph over ``dist`` (N×N array or dataset), pruned to its largest SCC."""
    if seg is not None:
        natural_next = seg.natural_next()
        seg_clip = seg.seg_clip
    assert natural_next is not None
    n = natural_next.size
    if seg_clip is None:
        seg_clip = np.zeros(n, dtype=np.int64)
    opt = _Options(
        successor_factor,
        self_edges,
        local_minima,
        prune,
        auto_quantile,
        auto_coverage,
        auto_degree,
        auto_ceiling,
    )
    check_graph_options(
        threshold, successor_factor, auto_quantile, auto_coverage, auto_degree, auto_ceiling
    )
    _check_inputs(dist, seg, natural_next, opt)
    pool = MinimaPool.of(dist, natural_next, self_edges) if local_minima else None
    t, info = _choose_threshold(dist, natural_next, threshold, opt, pool)
    s, d_, dd = candidate_edges(
        dist,
        t,
        self_edges=self_edges,
        local_minima=local_minima,
        natural_next=natural_next,
        pool=pool,
    )
    edges = report_weights(
        s, d_, dd, natural_next, t, successor_factor, natural_distances(dist, natural_next)
    )
    dead = np.flatnonzero(np.bincount(edges.src, minlength=n) == 0)
    edges, nodes = _prune(edges, n, t) if prune else (edges, np.arange(n, dtype=np.int64))
    removed = _removed(n, nodes, dead)
    summary = _summary(edges, n, nodes, seg_clip, t, info, dead, opt)
    if seg is not None:
        p, share = blended_share(edges, n, seg.length, seg.blend)
        summary["walk_transitions_per_step"], summary["walk_blended_share"] = p, share
        summary["removed_by_clip"] = removed_by_clip(seg, nodes)
    summary["warnings"] = warnings(summary)
    return GraphResult(edges=edges, nodes=nodes, threshold=t, summary=summary, removed=removed)


def check_graph_options(
    threshold: float | str = "auto",
    successor_factor: float = SUCCESSOR_FACTOR,
    auto_quantile: float = AUTO_QUANTILE,
    auto_coverage: float = AUTO_COVERAGE,
    auto_degree: float = AUTO_DEGREE,
    auto_ceiling: float = AUTO_CEILING,
) -> None:
    """``build_graph``'s values, each named by its own error, checked before any file is read
    (a bad one is reported at once, not after the distances)."""
    opt = _Options(
        successor_factor,
        False,
        False,
        True,
        auto_quantile,
        auto_coverage,
        auto_degree,
        auto_ceiling,
    )
    factor = opt.successor_factor
    if not (factor > 0 and np.isfinite(factor)):
        raise InputError.of_param(
            "successor_factor", "expected --successor-factor > 0", f"found {factor}"
        )
    if isinstance(threshold, str):
        if threshold != "auto":
            raise InputError.of_param(
                "threshold", "expected --threshold a number or 'auto'", f"found {threshold!r}"
            )
        _check_auto(opt)
    elif not (np.isfinite(float(threshold)) and float(threshold) >= 0):
        raise InputError.of_param(
            "threshold", "expected --threshold ≥ 0 (or 'auto')", f"found {float(threshold)}"
        )


def removed_by_clip(seg: Segments, nodes: np.ndarray) -> dict[str, list[int]]:
    """Clip name → [segments removed, segments], for clips that lost any (most removed first):
    which part of the data a pruned graph leaves out."""
    total = np.bincount(seg.seg_clip, minlength=len(seg.clip_names))
    kept = np.bincount(seg.seg_clip[nodes], minlength=len(seg.clip_names))
    order = sorted(np.flatnonzero(kept < total), key=lambda c: (-(total[c] - kept[c]), c))
    return {str(seg.clip_names[c]): [int(total[c] - kept[c]), int(total[c])] for c in order}


def _check_inputs(dist: Any, seg: Segments | None, natural_next: np.ndarray, opt: _Options) -> None:
    """Segments, a matrix of their size holding distances, and a usable successor factor."""
    n = natural_next.size
    if n == 0:
        raise InputError(
            (seg.path if seg is not None else None) or "segments",
            None,
            "expected at least one segment",
            "found none",
        )
    if tuple(dist.shape) != (n, n):
        raise InputError(
            None,
            None,
            f"expected a {n}×{n} distance matrix (one row per segment)",
            f"found {tuple(dist.shape)}",
        )
    factor = opt.successor_factor
    if factor <= 0 or not np.isfinite(factor):
        raise InputError.of_param(
            "successor_factor", "expected --successor-factor > 0", f"found {factor}"
        )
    if isinstance(dist, SparseDistances):
        check_distances(dist.data[None], 0, dist.path)
        check_distances(dist.sample, 0, dist.path)
        check_distances(dist.natural[natural_next >= 0][None], 0, dist.path)
    else:
        for a, b in row_spans(n):
            check_distances(np.asarray(dist[a:b], dtype=float), a)


def _check_auto(opt: _Options) -> None:
    """The auto threshold's parameters, each named by its own error."""
    if not 0 < opt.auto_quantile <= 1:
        raise InputError.of_param(
            "auto_quantile", "expected 0 < --auto-quantile ≤ 1", f"found {opt.auto_quantile}"
        )
    if not 0 <= opt.auto_coverage <= 1:
        raise InputError.of_param(
            "auto_coverage", "expected 0 ≤ --auto-coverage ≤ 1", f"found {opt.auto_coverage}"
        )
    if not opt.auto_degree >= 0:
        raise InputError.of_param(
            "auto_degree", "expected --auto-degree ≥ 0", f"found {opt.auto_degree}"
        )
    if not 0 <= opt.auto_ceiling <= 1:
        raise InputError.of_param(
            "auto_ceiling", "expected 0 ≤ --auto-ceiling ≤ 1", f"found {opt.auto_ceiling}"
        )


def _choose_threshold(
    dist: Any,
    natural_next: np.ndarray,
    threshold: float | str,
    opt: _Options,
    pool: MinimaPool | None,
) -> tuple[float, dict[str, Any]]:
    """(t, how it was chosen): ``auto_threshold``, or the given t and its quantile level."""
    if isinstance(threshold, str):
        if threshold != "auto":
            raise InputError.of_param(
                "threshold", "expected --threshold a number or 'auto'", f"found {threshold!r}"
            )
        _check_auto(opt)
        return auto_threshold(
            dist,
            natural_next,
            self_edges=opt.self_edges,
            local_minima=opt.local_minima,
            quantile=opt.auto_quantile,
            coverage=opt.auto_coverage,
            pool=pool,
            degree=opt.auto_degree,
            ceiling=opt.auto_ceiling,
        )
    t = float(threshold)
    if not np.isfinite(t) or t < 0:
        raise InputError.of_param("threshold", "expected --threshold ≥ 0 (or 'auto')", f"found {t}")
    vals = offdiagonal_sample(dist)
    return t, {"quantile": float(np.searchsorted(vals, t) / vals.size) if vals.size else 1.0}


def _prune(edges: Edges, n: int, t: float) -> tuple[Edges, np.ndarray]:
    """The edges inside the largest SCC, renormalised, and its nodes (an error if it has no
    cycle: a walk would stop at once)."""
    nodes = largest_scc(n, edges.src, edges.dst)
    if nodes.size == 1 and not np.any((edges.src == nodes[0]) & (edges.dst == nodes[0])):
        raise InputError.of_param(
            "threshold",
            "expected a graph with a cycle (raise --threshold)",
            f"found no strongly connected component larger than one node at t={t:g}",
        )
    inside = np.zeros(n, dtype=bool)
    inside[nodes] = True
    edges = edges.subset(inside[edges.src] & inside[edges.dst])
    edges.weight = normalise(edges.src, edges.weight, n)
    return edges, nodes


def _removed(n: int, nodes: np.ndarray, dead: np.ndarray) -> dict[str, list[int]]:
    """The nodes not kept, by reason (docs/formats.md, Graph)."""
    kept = np.zeros(n, dtype=bool)
    kept[nodes] = True
    removed_all = np.flatnonzero(~kept)
    is_dead = np.zeros(n, dtype=bool)
    is_dead[dead] = True
    return {
        "dead_end": removed_all[is_dead[removed_all]].tolist(),
        "not_in_largest_scc": removed_all[~is_dead[removed_all]].tolist(),
    }


def _summary(
    edges: Edges,
    n: int,
    nodes: np.ndarray,
    seg_clip: np.ndarray,
    t: float,
    info: dict[str, Any],
    dead: np.ndarray,
    opt: _Options,
) -> dict[str, Any]:
    """The graph's numbers, in the order of the GraphML header and the JSON summary."""
    kept = np.zeros(n, dtype=bool)
    kept[nodes] = True
    trans = ~edges.natural
    cross = trans & (seg_clip[edges.src] != seg_clip[edges.dst])
    # How often a walk stays on its clip: mean over kept nodes of P(natural successor).
    p_nat = np.bincount(edges.src[edges.natural], weights=edges.weight[edges.natural], minlength=n)
    auto = (
        {
            "auto_coverage": float(opt.auto_coverage),
            "auto_coverage_reached": bool(info["coverage_reached"]),
            "auto_ceiling": float(opt.auto_ceiling),
            "ceiling": float(info["ceiling"]) if "ceiling" in info else None,
            "ceiling_bound": bool(info.get("ceiling_bound", False)),
        }
        if "coverage_reached" in info
        else {}
    )
    return {
        "segments": n,
        "nodes": int(nodes.size),
        "edges": len(edges),
        "natural_edges": int(edges.natural.sum()),
        "transitions": int(trans.sum()),
        "cross_clip_transitions": int(cross.sum()),
        "scc_fraction": float(nodes.size / n),
        "dead_ends_before_pruning": int(dead.size),
        "removed_nodes": ",".join(str(i) for i in np.flatnonzero(~kept)),
        "threshold": float(t),
        "threshold_rule": info.get("rule", "given"),
        "threshold_quantile": float(info.get("quantile", np.nan)),
        "threshold_probes": int(info.get("probes", 0)),
        **auto,
        "successor_factor": float(opt.successor_factor),
        "self_edges": bool(opt.self_edges),
        "local_minima": bool(opt.local_minima),
        "pruned": bool(opt.prune),
        "clips": int(np.unique(seg_clip[nodes]).size),
        "mean_out_degree": float(len(edges) / max(nodes.size, 1)),
        "mean_natural_probability": float(p_nat[nodes].mean()) if nodes.size else 0.0,
    }


def format_summary(summary: dict[str, Any], removed: dict[str, Sequence[int]]) -> str:
    """The summary as ``mgpipe graph`` prints it."""
    lines = [
        f"graph: {summary['nodes']}/{summary['segments']} nodes kept "
        f"({100 * summary['scc_fraction']:.1f}% in the largest SCC), {summary['edges']} edges = "
        f"{summary['natural_edges']} natural + {summary['transitions']} transitions "
        f"({summary['cross_clip_transitions']} across clips), "
        f"threshold {summary['threshold']:.4g} ({summary['threshold_rule']})",
        f"dead ends before pruning: {summary['dead_ends_before_pruning']}; removed: "
        f"{len(removed.get('dead_end', []))} dead ends, "
        f"{len(removed.get('not_in_largest_scc', []))} outside the largest SCC",
    ]
    for reason, nodes in removed.items():
        if nodes:
            shown = ", ".join(str(i) for i in nodes[:20]) + (", …" if len(nodes) > 20 else "")
            lines.append(f"  removed ({reason.replace('_', ' ')}): {shown}")
    lines += [f"warning: {w}" for w in summary.get("warnings", [])]
    return "\n".join(lines)
