"""segment: clips → the graph's nodes."""

from __future__ import annotations

import argparse

from ...core.words import plural
from ...graph.segments import write_segments
from ..options import integer


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("segment", help="cut clips into segments (the motion graph's nodes)")
    parser.add_argument("clips", nargs="+", help="clip HDF5 files (one skeleton)")
    parser.add_argument("-o", "--output", required=True, help="segments HDF5 to write")
    parser.add_argument(
        "--length",
        "-L",
        type=integer(1, 10**9, "a frame count"),
        default=30,
        help="segment length L in frames (≥ 1)",
    )
    parser.add_argument(
        "--blend",
        "-b",
        type=integer(1, 10**9, "a frame count"),
        default=10,
        help="blend window Nb in frames (1 ≤ Nb ≤ L)",
    )
    parser.add_argument(
        "--mirror",
        action="store_true",
        help="add each clip's left-right mirror (<clip>~mirror: l*/r* bones swapped)",
    )
    parser.set_defaults(func=_run, io=lambda a: (a.clips, {"-o": a.output}, ()))


def _run(args: argparse.Namespace) -> int:
    seg = write_segments(
        args.output, args.clips, args.length, args.blend, mirror=args.mirror, read_back=False
    )
    mirrored = int(seg.clip_mirrored.sum())
    print(
        f"{plural(seg.n, 'segment')} from {plural(len(seg.clip_names), 'clip')}"
        f"{f' ({mirrored} mirrored)' if mirrored else ''} (L={seg.length}, Nb={seg.blend})"
    )
    return 0
