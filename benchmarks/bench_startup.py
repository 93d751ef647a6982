"""Start-up of each ``mgpipe`` stage: what a process pays before its stage does any work.

Each stage first runs for real once on two short clips of the embedded walk (``-X importtime``
records every module the run imports, those imported inside functions included). Its start-up is
then a fresh interpreter that imports exactly those modules and builds the parser the way
``mgpipe <stage>`` does (``--help`` of the stage), timed as wall and CPU (the median of
``--repeat`` runs, interleaved with ``python -c pass`` so a load that comes and goes hits both
alike). Target (issue 24): ≤ 0.3 s per stage on an idle machine; on a loaded one the ratio to
``python -c pass`` is the figure to compare.

``--src DIR`` measures another checkout's ``src/`` (e.g. main's, for a before/after).

Run: python benchmarks/bench_startup.py [--repeat 7] [--src ../main/src]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
WALK = REPO / "data" / "walk"
CUT = 400  # frames of each clip: enough for segments, a graph and a walk


def _cut(src: Path, dest: Path) -> Path:
    out, n = [], 0
    for line in src.read_text().splitlines():
        if line.strip().isdigit():
            n += 1
            if n > CUT:
                break
        out.append(line)
    dest.write_text("\n".join(out) + "\n")
    return dest


def stages(tmp: Path) -> dict[str, list[str]]:
    """Stage → its command line on the small inputs in ``tmp``, in pipeline order."""
    asf = str(WALK / "16.asf")
    a = _cut(WALK / "16_21.amc", tmp / "a.amc")
    b = _cut(WALK / "16_22.amc", tmp / "b.amc")
    t = str(tmp)
    return {
        "convert": ["convert", asf, str(a), "-o", f"{t}/a.h5"],
        "convert ": ["convert", asf, str(b), "-o", f"{t}/b.h5"],  # the second clip, not timed
        "segment": ["segment", f"{t}/a.h5", f"{t}/b.h5", "-o", f"{t}/s.h5"],
        "distances": ["distances", f"{t}/s.h5", "-o", f"{t}/d.h5"],
        "graph": ["graph", f"{t}/d.h5", f"{t}/s.h5", "-o", f"{t}/g.graphml"],
        "synthesize": ["synthesize", f"{t}/g.graphml", f"{t}/s.h5", "-o", f"{t}/w.amc"]
        + ["--frames", "600", "--path", f"{t}/p.tsv"],
        "metrics": ["metrics", f"{t}/w.amc", "--asf", asf, "--sources", f"{t}/s.h5"]
        + ["--path", f"{t}/p.tsv"],
        "render": ["render", "--segments", f"{t}/s.h5", "--distances", f"{t}/d.h5"]
        + ["--graph", f"{t}/g.graphml", "--amc", f"{t}/w.amc", "--path", f"{t}/p.tsv"]
        + ["--dataset", "w", "--plots-dir", f"{t}/plots", "--no-mp4"],
        "viewer": ["viewer", "--segments", f"{t}/s.h5", "--amc", f"{t}/w.amc"]
        + ["--path", f"{t}/p.tsv", "-o", f"{t}/v.html"],
    }


def imported(env: dict[str, str], argv: list[str]) -> list[str]:
    """The modules a real run of ``mgpipe argv`` imports, in import order."""
    proc = subprocess.run(
        [sys.executable, "-X", "importtime", "-m", "mgpipe", *argv],
        env=env,
        capture_output=True,
        text=True,
    )
    if proc.returncode != 0:
        raise SystemExit(f"mgpipe {' '.join(argv)} failed: {proc.stderr[-2000:]}")
    names = []
    for line in proc.stderr.splitlines():
        if line.startswith("import time:") and line.count("|") == 2:
            name = line.split("|")[2].strip()
            if name not in ("imported package", "__main__", "mgpipe.__main__"):
                names.append(name)
    return names


def timed(cmd: list[str], env: dict[str, str]) -> tuple[float, float]:
    """(wall s, CPU s) of one process."""
    t = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    if status != 0:
        raise SystemExit(f"{cmd[:4]} failed ({status})")
    return time.perf_counter() - t, usage.ru_utime + usage.ru_stime


def startup_command(stage: str, modules: list[str]) -> list[str]:
    """A process that imports ``modules`` and builds the parser as ``mgpipe <stage>`` does."""
    code = (
        "import importlib, sys\n"
        f"for m in {modules!r}:\n"
        "    try:\n        importlib.import_module(m)\n"
        "    except Exception:\n        pass\n"  # e.g. '__main__'-only or platform modules
        "from mgpipe.cli.main import main\n"
        f"sys.exit(main([{stage!r}, '--help']))\n"
    )
    return [sys.executable, "-c", code]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--src", type=Path, default=None, help="another checkout's src/ to measure")
    args = ap.parse_args()
    env = dict(os.environ, MPLBACKEND="Agg")
    if args.src is not None:
        env["PYTHONPATH"] = str(args.src.resolve())
    with tempfile.TemporaryDirectory() as tmp:
        lines = stages(Path(tmp))
        mods = {name: imported(env, argv) for name, argv in lines.items()}
    mods.pop("convert ")
    cmds = {"python -c pass": [sys.executable, "-c", "pass"]}
    cmds.update({s: startup_command(s, m) for s, m in mods.items()})
    runs: dict[str, list[tuple[float, float]]] = {k: [] for k in cmds}
    for _ in range(args.repeat):
        for k, cmd in cmds.items():
            runs[k].append(timed(cmd, env))
    med = {
        k: (statistics.median(w for w, _ in v), statistics.median(c for _, c in v))
        for k, v in runs.items()
    }
    base_w, base_c = med["python -c pass"]
    where = args.src or REPO / "src"
    print(f"start-up per stage ({where}; median of {args.repeat}; load {os.getloadavg()[0]:.1f})")
    print(
        f"{'stage':<12} {'modules':>7} {'wall s':>7} {'CPU s':>6} {'wall/pass':>9} {'CPU/pass':>8}"
    )
    for k, (w, c) in med.items():
        n = len(mods.get(k, []))
        print(f"{k:<12} {n:>7} {w:>7.3f} {c:>6.3f} {w / base_w:>9.1f} {c / base_c:>8.1f}")


if __name__ == "__main__":
    main()
