"""serve: steer a character live in the browser, replanned every 0.1 s (docs/serve.md)."""

from __future__ import annotations

import argparse

from ...motion.blend import DEFAULT_TRANSITION, TRANSITIONS
from ...synth.footskate.params import DEFAULT_FOOT_CLEANUP, FOOT_CLEANUP
from ..options import integer

DEFAULT_OUT = "steered.amc"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "serve",
        help="steer the motion live in the browser (keys or clicks), save it as AMC",
        description="Serve a page on 127.0.0.1 that plays a motion planned from the graph as "
        "you steer it: arrow keys or WASD set the direction (Shift: faster), a click on the map "
        "sets a target. The walk is replanned every 0.1 s from the current pose with the "
        "path-following search, blended and foot-cleaned as 'mgpipe synthesize' does; the "
        "page's save button writes the motion so far (--out) and its path.tsv. Ctrl-C stops.",
    )
    p.add_argument("graph", help="GraphML motion graph (from 'mgpipe graph')")
    p.add_argument("segments", help="the segments HDF5 the graph was built from")
    p.add_argument(
        "--port",
        type=integer(0, 65535, "a port"),
        default=0,
        help="TCP port (default 0: any free one; the URL is printed)",
    )
    p.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to bind: only 127.0.0.1 is accepted (the page steers and writes files)",
    )
    p.add_argument(
        "--out", default=DEFAULT_OUT, help=f"the .amc a save writes (default ./{DEFAULT_OUT})"
    )
    p.add_argument(
        "--path", default=None, help="its path.tsv (default: the --out name with .path.tsv)"
    )
    p.add_argument(
        "--start",
        type=integer(0, None, "a segment index"),
        default=None,
        help="start node (default: the graph's first)",
    )
    p.add_argument(
        "--foot-cleanup",
        choices=list(FOOT_CLEANUP),
        default=DEFAULT_FOOT_CLEANUP,
        help=f"as for synthesize (default {DEFAULT_FOOT_CLEANUP})",
    )
    p.add_argument(
        "--transition",
        choices=list(TRANSITIONS),
        default=DEFAULT_TRANSITION,
        help=f"as for synthesize (default {DEFAULT_TRANSITION})",
    )
    p.set_defaults(
        func=_serve,
        io=lambda a: ([a.graph, a.segments], {"--out": a.out, "--path": _tsv(a)}, ()),
    )


def _tsv(args: argparse.Namespace) -> str:
    if args.path is not None:
        return args.path
    stem = args.out[:-4] if args.out.lower().endswith(".amc") else args.out
    return stem + ".path.tsv"


def _serve(args: argparse.Namespace) -> int:
    import signal
    import sys

    from ...graph.segments import read_segments
    from ...synth.live import LiveSession
    from ...synth.walkgraph import load_graph
    from ...viz.live.server import LiveServer, check_host

    check_host(args.host)  # before any file is read
    seg = read_segments(args.segments)
    graph = load_graph(args.graph, seg)
    session = LiveSession(
        graph, seg, start=args.start, foot_cleanup=args.foot_cleanup, transition=args.transition
    )
    server = LiveServer(session, args.out, _tsv(args), host=args.host, port=args.port)
    # Ctrl-C stops it even when started with SIGINT ignored (a shell's background job), and
    # SIGTERM stops it the same way (a service manager's stop)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    print(f"mgpipe serve: steer at {server.url} (Ctrl-C stops)", flush=True)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.close()
    st = session.stats
    print(
        f"mgpipe serve: stopped after {session.motion.final / seg.fps:.1f} s of motion, "
        f"{len(st.replan_s)} replans, {st.stalls} stalls",
        file=sys.stderr,
    )
    return 0
