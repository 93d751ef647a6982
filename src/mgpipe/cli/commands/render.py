"""render: diagnostic figures and the animation of a synthesized motion."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from ..options import follow_file, positive


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "render",
        help="figures (PNG) and an animation (GIF) of a graph and its synthesized motion",
        description=f"Write {_figure_names()} into --plots-dir, and the animation to --gif "
        "(plus an .mp4 beside it when ffmpeg is on PATH).",
    )
    parser.add_argument("--segments", required=True, help="segments.h5 (holds the ASF text)")
    parser.add_argument("--distances", required=True, help="distances.h5")
    parser.add_argument(
        "--graph", required=True, help="graph.graphml (graph.json beside it is read when present)"
    )
    parser.add_argument("--amc", required=True, help="synthesized .amc")
    parser.add_argument("--path", required=True, help="path.tsv written by synthesize")
    parser.add_argument("--dataset", required=True, help="dataset name shown in titles")
    parser.add_argument("--plots-dir", required=True, help="directory for the PNG figures")
    parser.add_argument("--gif", help="animation to write (omit for figures only)")
    parser.add_argument(
        "--mp4", help="also write this MP4 (default: the GIF's name with .mp4, when ffmpeg exists)"
    )
    parser.add_argument("--no-mp4", action="store_true", help="never write an MP4")
    parser.add_argument(
        "--fps-out", type=positive, default=30.0, help="animation frame rate (default 30)"
    )
    parser.add_argument(
        "--seconds",
        type=positive,
        default=10.0,
        help="animation length in output seconds (default 10)",
    )
    parser.add_argument(
        "--follow",
        metavar="PATH",
        default=None,
        help="the path the motion follows (as for synthesize --follow): drawn under the "
        "trajectory and on the animation's ground",
    )
    parser.set_defaults(func=_run, io=_io)


def _figure_names() -> str:
    """'distances.png, graph.png, … and contacts.png': the figure registry's, in drawing order."""
    from ...viz.registry import REGISTRY

    names = [f"{f.name}.png" for f in REGISTRY]
    return ", ".join(names[:-1]) + f" and {names[-1]}"


def _mp4(args: argparse.Namespace) -> str | None:
    """The MP4 to write: --mp4, else the GIF's name with .mp4 when ffmpeg exists."""
    import shutil

    if not args.gif or args.no_mp4:
        return None
    if args.mp4:
        return args.mp4
    return str(Path(args.gif).with_suffix(".mp4")) if shutil.which("ffmpeg") else None


def _io(args: argparse.Namespace) -> tuple[list, dict, tuple]:
    from ...graph.graph_file import json_path
    from ...viz.render import FIGURES

    inputs = [args.segments, args.distances, args.graph, json_path(args.graph), args.amc]
    outputs = {"--plots-dir": args.plots_dir}
    for name in FIGURES:
        outputs[f"--plots-dir's {name}.png"] = str(Path(args.plots_dir) / f"{name}.png")
    outputs.update({"--gif": args.gif, "--mp4": _mp4(args)})
    return inputs + [args.path] + follow_file(args.follow), outputs, ("--plots-dir",)


def _run(args: argparse.Namespace) -> int:
    import shutil

    os.environ.setdefault("MPLBACKEND", "Agg")
    from ...viz.render import load_inputs, render_all

    mp4 = _mp4(args)
    if args.gif and args.mp4 and not args.no_mp4 and not shutil.which("ffmpeg"):
        print(f"WARNING no ffmpeg on PATH: {args.mp4} is not written", file=sys.stderr)
    from ...synth.ground_path import load_path

    target = load_path(args.follow) if args.follow is not None else None  # fails before any work
    inp = load_inputs(args.segments, args.distances, args.graph, args.amc, args.path, args.dataset)
    inp.target = target
    times = render_all(
        inp, args.plots_dir, args.gif, fps_out=args.fps_out, seconds=args.seconds, mp4=mp4
    )
    print(
        "rendered "
        + ", ".join(f"{k} {v:.2f} s" for k, v in times.items())
        + f"; total {sum(times.values()):.2f} s"
    )
    return 0
