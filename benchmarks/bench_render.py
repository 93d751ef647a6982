"""Render time for a walker set: all five figures and the 10 s / 30 fps GIF (target < 20 s).

Run: python benchmarks/bench_render.py [--dataset walker_fwd3] [--results results]
With --results, uses results/{ds}/segments.h5, distances.h5, graph.graphml, path.tsv and
results/{ds}.amc from a workflow run; otherwise builds them in a temporary directory with the real
stages (convert, segment L=30 Nb=10, distances, graph, synthesize 2400 frames, seed 0; needs
../shared/data). Prints seconds per output and the total.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")

from mgpipe.cli.main import main as mgpipe  # noqa: E402

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"


def build(ds: str, work: Path) -> dict[str, Path]:
    src = DATA / ds
    asf = next(p for p in src.iterdir() if p.suffix.lower() == ".asf")
    clips = []
    for amc in sorted(p for p in src.iterdir() if p.suffix.lower() == ".amc"):
        out = work / "clips" / f"{amc.stem}.h5"
        assert mgpipe(["convert", str(asf), str(amc), "-o", str(out)]) == 0
        clips.append(str(out))
    f = {
        "segments": work / "segments.h5",
        "distances": work / "distances.h5",
        "graph": work / "graph.graphml",
        "amc": work / f"{ds}.amc",
        "path": work / "path.tsv",
    }
    steps = [
        ["segment", *clips, "-o", str(f["segments"]), "--length", "30", "--blend", "10"],
        ["distances", str(f["segments"]), "-o", str(f["distances"]), "--no-progress"],
        ["graph", str(f["distances"]), str(f["segments"]), "-o", str(f["graph"])],
        [
            "synthesize",
            str(f["graph"]),
            str(f["segments"]),
            "-o",
            str(f["amc"]),
            "--frames",
            "2400",
            "--seed",
            "0",
            "--path",
            str(f["path"]),
        ],
    ]
    for argv in steps:
        assert mgpipe(argv) == 0, argv
    return f


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dataset", default="walker_fwd3")
    ap.add_argument("--results", help="a workflow results/ directory to take the inputs from")
    ap.add_argument(
        "--keep", help="write the rendered outputs here (default: a temporary directory)"
    )
    args = ap.parse_args()
    from mgpipe.viz.render import load_inputs, render_all

    ds = args.dataset
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        if args.results:
            r = Path(args.results)
            f = {
                "segments": r / ds / "segments.h5",
                "distances": r / ds / "distances.h5",
                "graph": r / ds / "graph.graphml",
                "amc": r / f"{ds}.amc",
                "path": r / ds / "path.tsv",
            }
        else:
            if not (DATA / ds).exists():
                print(f"skipped: {DATA / ds} not present")
                return 0
            print(f"building {ds} inputs with the real stages …", file=sys.stderr)
            f = build(ds, work)
        out = Path(args.keep) if args.keep else work / "render"
        t0 = time.perf_counter()
        inp = load_inputs(f["segments"], f["distances"], f["graph"], f["amc"], f["path"], ds)
        t_load = time.perf_counter() - t0
        times = render_all(inp, out / "plots", out / f"{ds}.gif", fps_out=30.0, seconds=10.0)
        total = time.perf_counter() - t0
    print(f"render {ds}: {inp.seg.n} segments, {inp.positions.shape[0]} output frames")
    print(f"  load inputs (segments, distances, graph, AMC + FK, path) {t_load:6.2f} s")
    for k, v in times.items():
        print(f"  {k:<12} {v:6.2f} s")
    print(f"total {total:.2f} s  [target < 20 s]")
    return 0


if __name__ == "__main__":
    sys.exit(main())
