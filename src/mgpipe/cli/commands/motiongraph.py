"""distances, graph: segments → distance matrix → motion graph (GraphML + JSON summary)."""

from __future__ import annotations

import argparse
import time

from ...core.errors import InputError
from ...graph.blocks import MAX_SHARDS, parse_shard
from ...graph.build import build_graph, check_graph_options, format_summary
from ...graph.distance import parse_weights, write_distances
from ...graph.distances_file import open_distances
from ...graph.graph_file import json_path, write_graph
from ...graph.merge import merge_distances
from ...graph.metrics import DEFAULT_METRIC, METRICS, describe
from ...graph.metrics.root_motion import parse_root_motion
from ...graph.segments import read_segments
from ...graph.sparse import AUTO_SPARSE_N, KEEP_QUANTILE, PIVOTS, choose_method, write_sparse
from ...graph.sparse_layout import SparseDistances
from ...graph.threshold import AUTO_CEILING, AUTO_COVERAGE, AUTO_DEGREE, AUTO_QUANTILE
from ...graph.weights import SUCCESSOR_FACTOR
from ...motion.contacts import CONTACT_PENALTY, ContactPenalty, window_labels
from ..options import fraction, integer, non_negative, positive


def _threshold(text: str) -> float | str:
    if text == "auto":
        return text
    try:
        return non_negative(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(
            f"expected a finite number ≥ 0 or 'auto', found {text!r}"
        ) from None


def _graph_io(a: argparse.Namespace) -> tuple[list, dict, tuple]:
    return [a.distances, a.segments], {"-o": a.output, "-o's .json": json_path(a.output)}, ()


def register(sub: argparse._SubParsersAction) -> None:
    _register_distances(sub)
    _register_merge(sub)
    _register_graph(sub)


def _register_distances(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("distances", help="segment-to-segment transition distances (N×N)")
    parser.add_argument("segments", help="segments HDF5 (from 'mgpipe segment')")
    parser.add_argument("-o", "--output", required=True, help="distances HDF5 to write")
    parser.add_argument(
        "--metric",
        choices=tuple(METRICS),
        default=DEFAULT_METRIC,
        help=describe(),
    )
    parser.add_argument("--weights", default=None, help="per-bone weights, e.g. lfemur=2,rfemur=2")
    parser.add_argument(
        "--root-motion",
        default=None,
        help="root-motion weights over the blend window, e.g. horizontal=10,vertical=10,turn=6,"
        "feet=0 (joint_angle: degrees per m/s, turn per rad/s; pointcloud: seconds; unnamed "
        "groups keep the metric's default; all 0: pose only)",
    )
    parser.add_argument(
        "--method",
        choices=("auto", "dense", "sparse"),
        default="auto",
        help=f"dense N×N matrix, or sparse (every pair under a radius, found with a k-d tree); "
        f"auto: sparse from N = {AUTO_SPARSE_N} segments",
    )
    parser.add_argument(
        "--shard",
        default=None,
        metavar="K/S",
        help=f"compute only the K-th of S shards of the rows, S ≤ {MAX_SHARDS} (join the S "
        "files with 'mgpipe merge-distances': identical to one run)",
    )
    parser.add_argument(
        "--keep-quantile",
        type=fraction,
        default=None,
        help="sparse: keep every pair under at least this quantile of the sampled distances "
        "(default: only what the graph's auto threshold needs, --auto-*; with --auto-ceiling 0 "
        f"a sharded run keeps {KEEP_QUANTILE})",
    )
    parser.add_argument(
        "--keep-radius",
        type=non_negative,
        default=None,
        help="sparse: keep every pair under at least this distance (for a fixed --threshold)",
    )
    parser.add_argument(
        "--pivots",
        type=integer(1, 4096, "a pivot count"),
        default=PIVOTS,
        help=f"sparse: pivot windows (default {PIVOTS})",
    )
    add_auto_options(parser, sparse=True)
    parser.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="progress bar (default: on a terminal for large inputs)",
    )
    parser.add_argument(
        "--threads",
        type=integer(1, 256, "a thread count"),
        default=None,
        help="row threads (default: the CPUs this process may use, at most 4)",
    )
    parser.set_defaults(func=_distances, io=lambda a: ([a.segments], {"-o": a.output}, ()))


def add_auto_options(parser: argparse.ArgumentParser, sparse: bool = False) -> None:
    """The auto threshold's options: the graph stage's, and the sparse distances stage's, which
    stores every pair the graph can choose with them (the same values give the dense graph)."""
    pre = "sparse (stores what the graph's auto threshold needs with the same value): " * sparse
    parser.add_argument(
        "--auto-quantile",
        type=fraction,
        default=AUTO_QUANTILE,
        help=pre + f"auto: lower bound as a quantile of the distances (default {AUTO_QUANTILE})",
    )
    parser.add_argument(
        "--auto-degree",
        type=float,
        default=AUTO_DEGREE,
        help=pre
        + "auto: the quantile is lowered so that segments get at most this many transitions "
        f"on average (default {AUTO_DEGREE:g}; 0: no cap; it matters from "
        f"{int(AUTO_DEGREE / AUTO_QUANTILE) + 1:,} segments)",
    )
    parser.add_argument(
        "--auto-ceiling",
        type=fraction,
        default=AUTO_CEILING,
        help=pre + "auto: never above the larger of the quantile part and this quantile of the "
        f"natural-successor distances (default {AUTO_CEILING:g}; 0: no ceiling); the graph "
        "keeps fewer segments instead, with a warning",
    )
    parser.add_argument(
        "--auto-coverage",
        type=fraction,
        default=AUTO_COVERAGE,
        help=pre + f"auto: node fraction the largest SCC must reach (default {AUTO_COVERAGE})",
    )


def _register_merge(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "merge-distances", help="join distance shards (--shard K/S) into one distances file"
    )
    parser.add_argument("parts", nargs="+", help="the S files of 'mgpipe distances --shard K/S'")
    parser.add_argument("-o", "--output", required=True, help="distances HDF5 to write")
    parser.set_defaults(func=_merge, io=lambda a: (a.parts, {"-o": a.output}, ()))


def _register_graph(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("graph", help="motion graph from distances (GraphML + JSON summary)")
    parser.add_argument("distances", help="distances HDF5 (from 'mgpipe distances')")
    parser.add_argument("segments", help="the segments HDF5 the distances were computed from")
    parser.add_argument(
        "-o", "--output", required=True, help="GraphML to write (summary: same stem .json)"
    )
    parser.add_argument(
        "--threshold",
        "-t",
        type=_threshold,
        default="auto",
        help="transition threshold t (distance units) or 'auto' (default): the larger of "
        "the --auto-quantile of all distances and the smallest t whose largest "
        "strongly connected component holds --auto-coverage of the nodes",
    )
    add_auto_options(parser)
    parser.add_argument(
        "--successor-factor",
        type=positive,
        default=SUCCESSOR_FACTOR,
        help="natural successor weight = factor × max transition weight (default 7)",
    )
    parser.add_argument(
        "--contact-aware",
        action=argparse.BooleanOptionalAction,
        default=False,
        help="penalise transitions whose blend pairs different foot contact states: "
        f"d' = d·(1 + {CONTACT_PENALTY:g}·mismatch) (labels from segments.h5)",
    )
    parser.add_argument("--self-edges", action="store_true", help="allow i→i transitions")
    parser.add_argument(
        "--local-minima",
        action="store_true",
        help="keep only transitions at local minima of the distance map (Kovar)",
    )
    parser.add_argument(
        "--no-prune",
        dest="prune",
        action="store_false",
        help="keep nodes outside the largest strongly connected component",
    )
    parser.set_defaults(func=_graph, io=_graph_io)


def _distances(args: argparse.Namespace) -> int:
    check_graph_options(
        auto_quantile=args.auto_quantile,
        auto_coverage=args.auto_coverage,
        auto_degree=args.auto_degree,
        auto_ceiling=args.auto_ceiling,
    )
    seg = read_segments(args.segments)
    shard = parse_shard(args.shard)
    method = choose_method(args.method, seg.n)
    t0 = time.perf_counter()
    weights = parse_weights(args.weights)
    root_motion = parse_root_motion(args.root_motion)
    if method == "dense":
        info = write_distances(
            args.output,
            seg,
            args.metric,
            weights,
            progress=args.progress,
            shard=shard,
            threads=args.threads,
            root_motion=root_motion,
        )
        lo, hi = info["rows"]
        extra = f"range {info['min']:.4g}–{info['max']:.4g}" if hi > lo else "no rows"
    else:
        info = write_sparse(
            args.output,
            seg,
            args.metric,
            weights,
            keep_quantile=args.keep_quantile,
            keep_radius=args.keep_radius,
            pivots=args.pivots,
            shard=shard,
            progress=args.progress,
            threads=args.threads,
            root_motion=root_motion,
            auto_quantile=args.auto_quantile,
            auto_degree=args.auto_degree,
            auto_ceiling=args.auto_ceiling,
            auto_coverage=args.auto_coverage,
        )
        extra = (
            f"sparse: {info['nnz']} pairs ≤ radius {info['radius']:.4g} "
            f"({info['rounds']} search{'es' if info['rounds'] > 1 else ''}), "
            f"{info['candidates']} candidates from the k-d tree, {info['bound_passed']} passed "
            f"the bound, {info['cells_evaluated']} computed; seconds: "
            + ", ".join(f"{k} {v:.1f}" for k, v in info["seconds"].items())
        )
    part = "" if shard is None else f" shard {shard[0]}/{shard[1]} of"
    print(
        f"distances:{part} {seg.n}×{seg.n} {args.metric} ({info['units']}), {extra}, "
        f"{time.perf_counter() - t0:.2f} s"
    )
    return 0


def contact_penalised(dist, seg, segments_path: str, distances_path: str) -> ContactPenalty:
    """The distances with contact mismatch penalised (``contacts.ContactPenalty``)."""
    if isinstance(dist, SparseDistances):  # the penalty is defined on every pair, not the stored
        raise InputError(
            distances_path,
            None,
            "expected dense distances for --contact-aware",
            "found the sparse layout; rerun 'mgpipe distances' with --method dense",
        )
    if seg.contacts is None:
        raise InputError(
            segments_path,
            None,
            "expected contact labels in the segments file for --contact-aware",
            "found none; rebuild it with 'mgpipe segment'",
        )
    first, last = window_labels(seg.contacts, seg.seg_row_start, seg.seg_row_stop, seg.blend)
    return ContactPenalty(dist, first, last, CONTACT_PENALTY)


def _merge(args: argparse.Namespace) -> int:
    info = merge_distances(args.parts, args.output)
    print(
        f"merge-distances: {info['shards']} shards → {args.output} "
        f"({info['segments']} rows, {info['layout']})"
    )
    return 0


def _graph(args: argparse.Namespace) -> int:
    check_graph_options(
        args.threshold,
        args.successor_factor,
        args.auto_quantile,
        args.auto_coverage,
        args.auto_degree,
        args.auto_ceiling,
    )  # before the files are read
    seg = read_segments(args.segments, frames=False)
    with open_distances(args.distances) as df:
        if df.segments_fingerprint != seg.fingerprint:
            raise InputError(
                args.distances,
                None,
                f"expected distances made from {args.segments} (segments fingerprint "
                f"{seg.fingerprint})",
                f"found fingerprint {df.segments_fingerprint}; rerun 'mgpipe distances'",
            )
        n = df.distances.shape[0]
        if n != seg.n:
            raise InputError(
                args.distances, None, f"expected a {seg.n}×{seg.n} matrix", f"found {n}×{n}"
            )
        dist = df.distances[()] if df.layout == "dense" and n <= 8000 else df.distances
        if args.contact_aware:
            dist = contact_penalised(dist, seg, args.segments, args.distances)
        try:
            result = build_graph(
                dist,
                seg,
                threshold=args.threshold,
                successor_factor=args.successor_factor,
                self_edges=args.self_edges,
                local_minima=args.local_minima,
                prune=args.prune,
                auto_quantile=args.auto_quantile,
                auto_coverage=args.auto_coverage,
                auto_degree=args.auto_degree,
                auto_ceiling=args.auto_ceiling,
            )
        except InputError as err:
            if err.file is None and err.option is None:
                raise InputError(args.distances, err.line, err.expected, err.found) from None
            raise
        extra = {
            "metric": df.metric,
            "units": df.units,
            "contact_aware": bool(args.contact_aware),
            "contact_penalty": CONTACT_PENALTY if args.contact_aware else 0.0,
        }
    jp = write_graph(args.output, result, seg, segments_fingerprint=seg.fingerprint, extra=extra)
    print(format_summary(result.summary, result.removed))
    print(f"wrote {args.output} and {jp}")
    return 0
