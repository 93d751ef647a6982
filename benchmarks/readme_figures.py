"""Regenerate the README's measured tables: run the scripts that made them, print each as the
README's markdown with the line that says what made it, when, and how busy the machine was.

Run: nice -n 10 python benchmarks/readme_figures.py [--quick] [--only quality,studies,footskate]
     [--reuse] [--raw benchmarks/out/readme_figures]

Each table is made by its own script, called here as a user would call it (the logic stays
there; this file only formats what they print or write):

  quality    "Feet on the literature's figures": ``benchmarks/quality_table.py --seeds 0-4``
             (60-s walks, cleanup off and all, every shared set present); --quick: seeds 0-1
  studies    "Parameter studies": ``snakemake -c2 studies``, then each study's ``summary.tsv``
             (means over the seeds per grid point). Snakemake reruns a point when its inputs
             or parameters change, not mgpipe's code: move ``results/`` away to measure new code
  footskate  "Planted feet": ``benchmarks/footskate_table.py`` (seeds 0-4, cleanup off and all,
             the README's nine sets; ranges over the seeds); --quick: seeds 0-1

Each script's raw output is kept in ``--raw`` (``<name>.txt``, and ``<name>.json`` with the
command, date and load); ``--reuse`` formats the kept output again without rerunning. Expect
about 6 min for ``quality``, 6 for ``studies`` (from an empty ``results/``) and 11 for
``footskate`` (4 with --quick) on 2 cores at load 2-5 (measured 2026-12-22).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import shutil
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

from mgpipe.workflow.studies import COLUMNS as PARAMS

REPO = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent

# the README's names of the quality table's sets (benchmarks/quality_table.py's keys)
SET_NAMES = {
    "walk": "walk (CMU 16)",
    "walker_fwd3": "walker_fwd3",
    "walker_back_side": "walker_back_side",
    "cmu02": "CMU 02",
    "cmu03": "CMU 03",
    "cmu07": "CMU 07",
    "cmu09": "CMU 09",
    "cmu35": "CMU 35",
    "cmu127": "CMU 127",
}
FOOTSKATE_SETS = "walk,walker_fwd3,walker_back_side,cmu02,cmu03,cmu07,cmu09,cmu35,cmu127"


def commands(quick: bool, work: Path) -> dict[str, list[list[str]]]:
    """Table → the commands that make it (run from the repository's root, in this order). The
    benchmarks cache their stages in ``--work`` without checking the code that built them, so
    each run gets an empty one (``work``/name)."""
    seeds = "0-1" if quick else "0-4"
    py = sys.executable
    return {
        "quality": [
            [py, "benchmarks/quality_table.py", "--seeds", seeds, "--work", str(work / "quality")]
        ],
        "studies": [["snakemake", "-c2", "studies"]],
        "footskate": [
            [py, "benchmarks/footskate_table.py", "--datasets", FOOTSKATE_SETS]
            + ["--seeds", "0,1" if quick else "0,1,2,3,4", "--variants", "off,all"]
            + ["--work", str(work / "footskate")]
        ],
    }


def shown(argv: list[str]) -> str:
    """The command as a user types it (``python``, not this interpreter's path; no work dir)."""
    if "--work" in argv:
        argv = argv[: argv.index("--work")] + argv[argv.index("--work") + 2 :]
    return " ".join(["python" if a == sys.executable else a for a in argv])


def run(name: str, argv_list: list[list[str]], raw: Path) -> dict:
    """Run a table's commands, keep their output and what made it; return that record."""
    raw.mkdir(parents=True, exist_ok=True)
    shutil.rmtree(raw / "work" / name, ignore_errors=True)
    t0, commit = time.time(), git_commit()  # the code the run starts on
    out = []
    for argv in argv_list:
        print(f"[{name}] {shown(argv)}", file=sys.stderr, flush=True)
        p = subprocess.run(argv, cwd=REPO, capture_output=True, text=True)
        out.append(p.stdout)
        if p.returncode != 0:
            sys.stderr.write(p.stdout[-2000:] + p.stderr[-4000:])
            raise SystemExit(f"[{name}] {shown(argv)} exited {p.returncode}")
    meta = {
        "commands": [shown(a) for a in argv_list],
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime(t0)),
        "minutes": round((time.time() - t0) / 60, 1),
        "load": round(os.getloadavg()[0], 1),
        "cores": os.cpu_count(),
        "commit": commit,
        "machine": platform.machine(),
    }
    (raw / f"{name}.txt").write_text("".join(out), encoding="utf-8")
    (raw / f"{name}.json").write_text(json.dumps(meta, indent=1) + "\n", encoding="utf-8")
    return meta


def git_commit() -> str:
    p = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True)
    dirty = subprocess.run(["git", "status", "--porcelain", "src"], cwd=REPO, capture_output=True)
    return p.stdout.decode().strip() + ("+changes" if dirty.stdout.strip() else "")


def made_by(meta: dict, also: str = "") -> str:
    cmd = "; ".join(f"`{c}`" for c in meta["commands"])
    return (
        f"Made by {cmd}{also} on {meta['date']} (commit {meta['commit']}, {meta['minutes']} min, "
        f"load average {meta['load']} on {meta['cores']} cores)."
    )


# ------------------------------------------------------------------------------------------
# quality_table.py: its mean rows → the README's table


def parse_quality(text: str) -> dict[str, dict[str, dict[str, str]]]:
    """Set → cleanup → column → the printed value (its mean rows)."""
    out: dict[str, dict[str, dict[str, str]]] = {}
    name = None
    for line in text.splitlines():
        if line and not line.startswith(" ") and ": " in line and "clips" in line:
            name = line.split(":")[0].split(" ")[0]
            out[name] = {}
        f = line.split()
        if name and len(f) == 14 and f[0] == "mean":
            keys = ["sk", "skate", "pen", "float", "fd", "p", "r", "step", "acc"]
            out[name][f[1]] = dict(zip(keys, f[2:11]))
    return out


def quality_markdown(text: str) -> str:
    head = (
        "| dataset | skating (src) | skate mm (src) | pen mm (src) | float mm (src) "
        "| Fréchet ratio | precision | root step | acc p99.9 |\n" + "|---" * 9 + "|"
    )
    rows = [head]
    for name, by in parse_quality(text).items():
        off, on = by.get("off"), by.get("all")
        if off is None or on is None:
            continue
        cells = []
        for k in ("sk", "skate", "pen", "float", "fd", "p", "step", "acc"):
            a, _, src = off[k].partition("|")
            b = on[k].partition("|")[0]
            cells.append(f"{a} → **{b}**" + (f" ({src})" if src else ""))
        rows.append(f"| {SET_NAMES.get(name, name)} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


# ------------------------------------------------------------------------------------------
# the studies' summary.tsv: means over the seeds per grid point

STUDY_COLUMNS = [
    ("threshold_used", "threshold", "{:.2f}"),
    ("nodes", "nodes", "{:.0f}"),
    ("transitions_per_min", "transitions/min", "{:.0f}"),
    ("blend_share", "blended", "{:.0%}"),
    ("accel_p999", "acc p99.9 m/s²", "{:,.0f}"),
    ("skating", "skating m/s", "{:.3f}"),
    ("skating_planted", "planted skating m/s", "{:.3f}"),
    ("nodes_visited", "nodes visited", "{:.0f}"),
    ("clips_visited", "clips visited", "{:.1f}"),
]


def study_markdown(tsv: Path) -> str:
    """One row per grid point without the seed, means over the seeds."""
    with open(tsv, encoding="utf-8", newline="") as fh:
        rows = list(csv.DictReader(fh, delimiter="\t"))
    keys = [k for k in PARAMS if k != "synthesis_seed"]
    varied = [k for k in keys if len({r[k] for r in rows}) > 1]
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for r in rows:
        groups[tuple(r[k] for k in varied)].append(r)
    seeds = sorted({r["synthesis_seed"] for r in rows}, key=int)
    head = [*varied, *(label for _, label, _ in STUDY_COLUMNS)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for point, rs in groups.items():
        vals = [
            fmt.format(float(np.mean([float(r[c]) for r in rs]))) for c, _, fmt in STUDY_COLUMNS
        ]
        lines.append("| " + " | ".join([*point, *vals]) + " |")
    src = rows[0]
    lines.append(
        f"\n(means over seeds {', '.join(seeds)}; the sources' worst clip: acc p99.9 "
        f"{float(src['source_accel_p999']):,.0f} m/s², skating {float(src['source_skating']):.3f}"
        f" m/s, planted {float(src['source_skating_planted']):.3f} m/s)"
    )
    return "\n".join(lines)


def studies_markdown(_text: str) -> str:
    parts = []
    for tsv in sorted((REPO / "results" / "studies").glob("*/summary.tsv")):
        parts.append(
            f"**`{tsv.parent.name}`** (`{tsv.relative_to(REPO)}`)\n\n{study_markdown(tsv)}"
        )
    return "\n\n".join(parts)


# ------------------------------------------------------------------------------------------
# footskate_table.py: ranges over the seeds


def footskate_markdown(text: str) -> str:
    """Set → 'raw → cleaned' ranges of planted and old-rule skating, acc p99.9 and knee speed."""
    vals: dict[str, dict[str, list[tuple[float, ...]]]] = defaultdict(lambda: defaultdict(list))
    for line in text.splitlines():
        f = line.split()
        if len(f) == 14 and f[1] in ("plain", "contact") and f[4] in ("off", "all", "seams"):
            vals[f[0]][f[4]].append(tuple(float(x) for x in f[5:10]))

    def rng(xs: list[float]) -> str:
        a, b = min(xs), max(xs)
        return f"{a:.2f}" if f"{a:.2f}" == f"{b:.2f}" else f"{a:.2f}–{b:.2f}"

    lines = [
        "| dataset | planted-foot skating, raw → cleaned | skating (old rule), raw → cleaned "
        "| acc p99.9 | knee speed |",
        "|---|---|---|---|---|",
    ]
    for name, by in vals.items():
        off, on = np.array(by["off"]), np.array(by["all"])
        lines.append(
            f"| {SET_NAMES.get(name, name)} | {rng(off[:, 1])} → {rng(on[:, 1])} | "
            f"{rng(off[:, 0])} → {rng(on[:, 0])} | {rng(on[:, 2])} | {rng(on[:, 4])} |"
        )
    return "\n".join(lines)


FORMAT = {"quality": quality_markdown, "studies": studies_markdown, "footskate": footskate_markdown}
# table → the README section holding it (its note names this command with ``--only`` table)
SECTIONS = {
    "quality": "### Feet on the literature's figures",
    "studies": "### Parameter studies",
    "footskate": "### Planted feet",
}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="seeds 0-1 where the README has 0-4")
    ap.add_argument("--only", default=",".join(FORMAT), help=f"any of {','.join(FORMAT)}")
    ap.add_argument("--reuse", action="store_true", help="format the kept outputs, run nothing")
    ap.add_argument("--raw", default=str(HERE / "out" / "readme_figures"), help="kept outputs")
    args = ap.parse_args()
    raw = Path(args.raw)
    cmds = commands(args.quick, raw / "work")
    for name in args.only.split(","):
        if name not in FORMAT:
            raise SystemExit(f"--only: expected any of {','.join(FORMAT)}, found {name!r}")
        if args.reuse:
            meta = json.loads((raw / f"{name}.json").read_text(encoding="utf-8"))
        else:
            meta = run(name, cmds[name], raw)
        text = (raw / f"{name}.txt").read_text(encoding="utf-8")
        print(f"\n## {name}\n\n{FORMAT[name](text)}\n\n{made_by(meta)}\n", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
