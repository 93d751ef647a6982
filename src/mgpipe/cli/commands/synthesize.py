"""synthesize, metrics: walk the motion graph into new motion, and judge it against its sources."""

from __future__ import annotations

import argparse

from ...core.words import plural
from ...motion.blend import DEFAULT_TRANSITION, TRANSITIONS
from ...synth.footskate.params import DEFAULT_FOOT_CLEANUP, FOOT_CLEANUP
from ...synth.walk import MAX_FRAMES
from ..options import SEED_HELP, follow_file, integer, non_negative, positive, seed

#: Output length without --frames: the workflow's default (synthesis.frames: 20 s at 120 fps).
DEFAULT_FRAMES = 2400
#: The path search's defaults (``synth.follow.FollowParams``; tests/test_cli_help.py checks they
#: agree), shown in the help without importing the search.
FOLLOW_DEFAULTS = {"horizon": None, "commit": 1.0, "transition_cost": 0.01, "tolerance": 0.5}
#: How the help says the automatic horizon (``synth.follow.auto_horizon``).
AUTO_HORIZON = "auto: 2.5 s on a graph with 4 or more successors per node, else 3 s"


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "synthesize", help="walk the motion graph: blended motion as AMC (or BVH, glTF)"
    )
    parser.add_argument("graph", help="GraphML motion graph (from 'mgpipe graph')")
    parser.add_argument("segments", help="the segments HDF5 the graph was built from")
    parser.add_argument(
        "-o", "--output", required=True, help="motion file to write (.amc, .bvh or .glb)"
    )
    parser.add_argument(
        "--frames",
        "-n",
        dest="n_frames",  # the library's name: its errors then name this flag
        metavar="N",
        type=integer(1, MAX_FRAMES, "a frame count"),
        default=None,
        help=f"output length N in frames, 1 ≤ N ≤ {MAX_FRAMES:,} (default {DEFAULT_FRAMES}: 20 s "
        "at 120 fps); with --follow a cap (default: the motion ends with the path)",
    )
    parser.add_argument("--seed", type=seed, default=0, help=SEED_HELP + "; --follow draws nothing")
    parser.add_argument(
        "--start",
        type=integer(0, None, "a segment index"),
        default=None,
        help="start node (segment index; default: drawn with the seed)",
    )
    parser.add_argument("--path", default=None, help="write the walk as TSV (one row per segment)")
    parser.add_argument(
        "--format",
        dest="fmt",
        choices=["amc", "bvh", "glb"],
        default=None,
        help="default: from the output's extension (.bvh → bvh, .glb → glTF, else amc)",
    )
    parser.add_argument(
        "--hard-cut",
        action="store_true",
        help="no blending: cut to the aligned segment (a baseline for 'mgpipe metrics')",
    )
    parser.add_argument(
        "--transition",
        choices=list(TRANSITIONS),
        default=DEFAULT_TRANSITION,
        help=f"how a transition is smoothed (default {DEFAULT_TRANSITION}): "
        + "; ".join(f"{name}: {_summary(fn)}" for name, fn in TRANSITIONS.items()),
    )
    parser.add_argument(
        "--foot-cleanup",
        choices=list(FOOT_CLEANUP),
        default=DEFAULT_FOOT_CLEANUP,
        help="pin planted feet (footskate cleanup, two-bone leg IK): all: every contact; "
        "seams: only contacts near a blend (elsewhere the output stays the source, bit for bit); "
        f"off (default {DEFAULT_FOOT_CLEANUP})",
    )
    group = parser.add_argument_group("path following (docs/follow.md)")
    group.add_argument(
        "--follow",
        metavar="PATH",
        default=None,
        help="walk along a path on the ground: a JSON file, inline JSON or SHAPE:SIZE[:LENGTH] "
        "(line, circle, figure8, zigzag; metres)",
    )
    for flag, kind, text in (
        ("--horizon", positive, "seconds of motion searched ahead"),
        ("--commit", positive, "seconds of the best walk kept per search"),
        ("--transition-cost", non_negative, "cost of one blended transition, m²·s (0: free)"),
        ("--tolerance", positive, "metres: warn when the 95th percentile deviation exceeds it"),
    ):
        default = FOLLOW_DEFAULTS[flag[2:].replace("-", "_")]
        shown = AUTO_HORIZON if default is None else f"{default:g}"
        group.add_argument(flag, type=kind, default=None, help=f"{text} (default {shown})")
    parser.set_defaults(
        func=_synthesize,
        io=lambda a: (
            [a.graph, a.segments, *follow_file(a.follow)],
            {"-o": a.output, "--path": a.path},
            (),
        ),
    )

    parser = sub.add_parser("metrics", help="smoothness, foot skating and diversity vs the sources")
    parser.add_argument("motion", help="synthesised AMC")
    parser.add_argument(
        "--asf",
        required=True,
        help="skeleton of the motion and the sources: an .asf, or a clip or segments HDF5 "
        "(a BVH dataset's rig)",
    )
    parser.add_argument(
        "--sources",
        nargs="+",
        default=[],
        help="source AMC clips to compare with, or clip/segments HDF5 files (a segments file: "
        "every clip of the graph, retargeted and mirrored ones included)",
    )
    parser.add_argument(
        "--path", default=None, help="the walk's path.tsv (adds clips/nodes visited)"
    )
    parser.add_argument("--json", default=None, help="also write the figures as JSON")
    parser.add_argument(
        "--fps",
        type=positive,
        default=None,
        help="frame rate, > 0 (default: the AMC's '# fps:' comment, which mgpipe writes; else 120)",
    )
    parser.add_argument(
        "--follow",
        metavar="PATH",
        default=None,
        help="the path the motion was to follow (as for synthesize): adds deviation and progress",
    )
    parser.set_defaults(
        func=_metrics,
        io=lambda a: (
            [a.motion, a.asf, *a.sources, a.path, *follow_file(a.follow)],
            {"--json": a.json},
            (),
        ),
    )


def _summary(fn) -> str:
    """A transition function's help: its docstring's first line."""
    first = (fn.__doc__ or "").strip().split("\n")[0].rstrip(".").replace("``", "")
    return (first[:1].lower() + first[1:]).replace("%", "%%")


def _synthesize(args: argparse.Namespace) -> int:
    from ...graph.segments import read_segments
    from ...synth.synthesis import write_synthesis
    from ...synth.walkgraph import load_graph
    from .clip import output_format

    fmt = args.fmt or output_format(args.output)
    if args.follow is not None:
        return _follow(args, fmt)
    if args.n_frames is None:
        args.n_frames = DEFAULT_FRAMES
    seg = read_segments(args.segments)
    graph = load_graph(args.graph, seg)

    def note(w) -> str:
        return (
            f"frames={args.n_frames} seed={args.seed} start={w.start} "
            f"segments={seg.fingerprint}{' hard-cut' if args.hard_cut else ''} "
            f"{_transition_note(args)}foot-cleanup={args.foot_cleanup}"
        )

    w = write_synthesis(
        args.output,
        graph,
        seg,
        args.n_frames,
        args.seed,
        args.start,
        hard_cut=args.hard_cut,
        fmt=fmt,
        path_tsv=args.path,
        note=note,
        foot_cleanup=args.foot_cleanup,
        transition=args.transition,
    )
    print(
        f"{args.output}: {w.n_frames} frames ({w.n_frames / seg.fps:.1f} s), "
        f"{plural(w.segments, 'segment')}, {plural(w.transitions, 'transition')}, "
        f"{plural(len(w.clips), 'clip')}, {w.cleaned} frames cleaned (feet pinned)"
    )
    return 0


def _transition_note(args: argparse.Namespace) -> str:
    """The header's word for a transition method other than the report's (none for it, so the
    report's outputs keep their bytes)."""
    return "" if args.transition == DEFAULT_TRANSITION else f"transition={args.transition} "


def _follow(args: argparse.Namespace, fmt: str) -> int:
    """Plan a walk along the path, assemble it in memory and write it as a random one is."""
    import sys
    import time

    from ...graph.segments import read_segments
    from ...synth.assembly import assemble
    from ...synth.corners import CUT_M, PACE_BAR, corner_lines, corner_metrics
    from ...synth.follow import FollowParams, plan_follow
    from ...synth.footskate.params import cleanup_params
    from ...synth.ground_path import check_walkable, follow_metrics, load_path
    from ...synth.synthesis import clean_synthesis
    from ...synth.walkgraph import load_graph
    from ...synth.writer import MotionWriter, write_outputs

    path = load_path(args.follow)
    given = {
        k: getattr(args, k)
        for k in ("horizon", "commit", "transition_cost", "tolerance")
        if getattr(args, k) is not None
    }
    params = FollowParams(**given)
    params.check()
    seg = read_segments(args.segments)
    check_walkable(path, args.n_frames, seg.fps)  # before any planning
    MotionWriter(seg, fmt, 1)  # an unknown format fails before any work
    graph = load_graph(args.graph, seg)
    t0 = time.perf_counter()
    walk, stats = plan_follow(graph, seg, path, params, max_frames=args.n_frames, start=args.start)
    took = time.perf_counter() - t0
    synth = assemble(seg, walk, hard_cut=args.hard_cut, transition=args.transition)
    cleanup = cleanup_params(args.foot_cleanup)
    if cleanup is not None:
        synth = clean_synthesis(seg, synth, cleanup)
    note = (
        f"follow={path.describe()} horizon={stats.horizon:g} commit={params.commit:g} "
        f"transition_cost={params.transition_cost:g} frames={args.n_frames} "
        f"start={int(walk.nodes[0])} segments={seg.fingerprint}"
        f"{' hard-cut' if args.hard_cut else ''} {_transition_note(args)}"
        f"foot-cleanup={args.foot_cleanup}"
    )
    write_outputs(args.output, seg, synth, fmt=fmt, path_tsv=args.path, note=note)
    used = walk.output_start < walk.n_frames
    print(
        f"{args.output}: {walk.n_frames} frames ({walk.n_frames / seg.fps:.1f} s), "
        f"{plural(int(used.sum()), 'segment')}, "
        f"{plural(int(walk.transition[used].sum()), 'transition')}, "
        f"{plural(len({int(seg.seg_clip[i]) for i in walk.nodes[used]}), 'clip')}, "
        f"{synth.cleanup.frames if synth.cleanup is not None else 0} frames cleaned (feet pinned)"
    )
    xz = synth.root_translation[:, [0, 2]] * seg.meters_per_unit
    m = follow_metrics(path, xz, seg.fps, stats.source_speed)
    corners = corner_metrics(path, xz, seg.fps, stats.source_speed, stats.turning)
    finished = bool(m["finished"] or stats.finished)
    print(
        f"{_followed(m, path.length, finished, args.n_frames)}: "
        f"deviation mean {m['deviation_mean_m']:.3f} m, p95 {m['deviation_p95_m']:.3f} m, "
        f"max {m['deviation_max_m']:.3f} m; planned in {took:.2f} s "
        f"({stats.searches} searches, {stats.candidates} candidate steps, "
        f"{stats.capped_levels} of {stats.levels} levels capped at {params.max_frontier})"
    )
    if corners:
        kept = sum(c["outcome"] == "kept" for c in corners)
        gone = sum(not c["reached"] for c in corners)
        print(
            f"corners: {kept} of {len(corners)} kept within {CUT_M:g} m at ≥ {PACE_BAR:g}× the "
            "sources' median speed" + (f" ({gone} not reached)" if gone else "")
        )
    for line in corner_lines(corners):
        print(f"WARNING {args.output}: {line}", file=sys.stderr)
    if m["deviation_p95_m"] > params.tolerance:
        print(
            f"WARNING {args.output}: the graph does not follow this path within "
            f"{params.tolerance:g} m: 95% of frames within {m['deviation_p95_m']:.2f} m, "
            f"worst {m['deviation_max_m']:.2f} m (the best motion found is written)",
            file=sys.stderr,
        )
    if not finished and args.n_frames is None:
        print(
            f"WARNING {args.output}: the path is not finished: {m['progress_m']:.1f} of "
            f"{path.length:.1f} m in {m['seconds']:.1f} s (the frame cap without --frames)",
            file=sys.stderr,
        )
    return 0


def _followed(m: dict, length: float, finished: bool, cap: int | None) -> str:
    """How far the motion went, in words that say whether that was the plan: the whole path,
    or the part the --frames cap asked for."""
    if finished:
        return f"followed the whole path ({length:.1f} m) in {m['seconds']:.1f} s"
    if cap is not None:
        return (
            f"followed the first {m['progress_m']:.1f} m of the {length:.1f} m path in "
            f"{m['seconds']:.1f} s, as long as --frames {cap} asked"
        )
    return f"followed {m['progress_m']:.1f} of {length:.1f} m in {m['seconds']:.1f} s"


def _metrics(args: argparse.Namespace) -> int:
    from ...evaluate.metrics import evaluate, format_report, write_json

    report = evaluate(
        args.motion, args.asf, args.sources, path=args.path, fps=args.fps, follow=args.follow
    )
    print(format_report(report))
    if args.json:
        write_json(args.json, report)
    return 0
