"""fetch: CMU clips from a mirror (URL or local folder) into a local folder, once."""

from __future__ import annotations

import argparse

from ...io.fetch import DEFAULT_MIRROR, LAYOUT, fetch
from ..options import positive


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "fetch",
        help="download a CMU subject's ASF and AMC trials (only missing files)",
        description=f"Mirror layout: {LAYOUT}. Each file is parsed before it is kept, "
        "and its sha256 is recorded in DEST/SUBJECT/SHA256SUMS.",
    )
    parser.add_argument("subject", help="CMU subject number, e.g. 16")
    parser.add_argument("trials", nargs="*", help="trial numbers, e.g. 15 16 (none: the ASF only)")
    parser.add_argument(
        "--mirror",
        default=DEFAULT_MIRROR,
        help=f"URL or local folder with the CMU layout (default: {DEFAULT_MIRROR})",
    )
    parser.add_argument(
        "--dest", default="resources/cmu", help="folder to fill (default: resources/cmu)"
    )
    parser.add_argument(
        "--timeout",
        type=positive,
        default=10.0,
        help="seconds each file's whole download may take (> 0; default 10)",
    )
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    fetch(args.mirror, args.subject, args.trials, args.dest, timeout=args.timeout)
    return 0
