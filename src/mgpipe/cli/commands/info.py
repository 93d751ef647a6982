"""info: a readable summary of any file mgpipe reads or writes."""

from __future__ import annotations

import argparse

from ..options import positive


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "info",
        help="summarise any file mgpipe reads or writes",
        description="What a file holds, read by the stages' own readers: an ASF, AMC or BVH "
        "(frames, bones, seconds), a clip, segments or distances HDF5 (segments, clips, "
        "seconds, contacts; the matrix), a GraphML graph or its graph.json, metrics.json, "
        "a path.tsv walk or a --follow path file.",
    )
    parser.add_argument(
        "file", help="the file: .asf, .amc, .bvh, .h5, .graphml, .json or .tsv (any case)"
    )
    parser.add_argument(
        "--asf", default=None, help="for an AMC: its skeleton, to say where the motion goes"
    )
    parser.add_argument(
        "--fps",
        type=positive,
        default=None,
        help="for an AMC: its frame rate (default: its '# fps:' comment, which mgpipe writes; "
        "else 120)",
    )
    parser.set_defaults(func=_info)


def _info(args: argparse.Namespace) -> int:
    from ...viz.summaries import summarise

    print(summarise(args.file, asf=args.asf, fps=args.fps))
    return 0
