"""viewer: a self-contained HTML page to look at a synthesized motion in 3D in any browser."""

from __future__ import annotations

import argparse

from ..options import positive


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "viewer",
        help="a self-contained HTML 3D viewer of a synthesized motion (no network needed)",
        description="Write one HTML file (plotly.js inlined) that shows the motion of --amc in 3D: "
        "the skeleton on a 1 m ground grid, orbit and zoom, play/pause at real speed, a time "
        "slider, the root trail, the current source clip and blends, the transitions on a "
        "timeline. Any AMC with its path.tsv works (a synthesized walk, a path-following one).",
    )
    p.add_argument("--segments", required=True, help="segments.h5 (skeleton, fps, clip names)")
    p.add_argument("--amc", required=True, help="the motion (.amc written by synthesize)")
    p.add_argument("--path", required=True, help="its path.tsv (the walk: clips and transitions)")
    p.add_argument("-o", "--output", required=True, help="HTML file to write")
    p.add_argument("--title", default="", help="shown in the page (default: the AMC's stem)")
    p.add_argument(
        "--fps-view",
        type=positive,
        default=30.0,
        help="embedded frames per second of motion (default 30: every 4th frame at 120 fps)",
    )
    p.set_defaults(func=_run, io=lambda a: ([a.segments, a.amc, a.path], {"-o": a.output}, ()))

    p = sub.add_parser(
        "overview",
        help="a small HTML page: the motion playing, the graph and metrics as tables",
        description="Write one small HTML file (well under the 2 MB a browser allows a data URL, "
        "so Snakemake's single-file report shows it inline) with the motion's first minute "
        "playing on a canvas (left side blue, right red), graph.json and metrics.json as tables.",
    )
    p.add_argument("--segments", required=True, help="segments.h5 (skeleton, fps, clip names)")
    p.add_argument("--amc", required=True, help="the motion (.amc written by synthesize)")
    p.add_argument("--path", required=True, help="its path.tsv (the walk)")
    p.add_argument("--metrics", required=True, help="its metrics.json (from mgpipe metrics)")
    p.add_argument("--graph-summary", required=True, help="graph.json (from mgpipe graph)")
    p.add_argument("-o", "--output", required=True, help="HTML file to write")
    p.add_argument("--title", default="", help="shown in the page (default: the AMC's stem)")
    p.set_defaults(
        func=_overview,
        io=lambda a: (
            [a.segments, a.amc, a.path, a.metrics, a.graph_summary],
            {"-o": a.output},
            (),
        ),
    )


def _overview(args: argparse.Namespace) -> int:
    from ...viz.overview import write_overview

    r = write_overview(
        args.output,
        args.segments,
        args.amc,
        args.path,
        args.metrics,
        args.graph_summary,
        args.title,
    )
    print(
        f"wrote {args.output}: {r['frames']} frames ({r['seconds']:.1f} s), "
        f"{r['bytes'] / 1e6:.2f} MB"
    )
    return 0


def _run(args: argparse.Namespace) -> int:
    from ...viz.viewer import every, write_viewer

    r = write_viewer(args.output, args.segments, args.amc, args.path, args.title, args.fps_view)
    fps = r["fps_view"] * r["step"]
    print(
        f"wrote {args.output}: {r['frames']} frames ({r['frames'] / fps:.1f} s at {fps:g} fps), "
        f"{r['embedded']} embedded ({every(r['step'])}, {r['fps_view']:g} per second), "
        f"{r['bytes'] / 1e6:.1f} MB, {r['seconds']:.2f} s"
    )
    return 0
