"""mgpipe against fairmotion's motion graph on one clip (CMU 01_01), CPU and wall, in one run.

Three builds from the same two files (``../shared/data/cmu_multi_subject/01``: 01.asf, 01_01.amc,
2,751 frames). Each of ``--repeat`` rounds runs mgpipe's two builds, fairmotion's, then mgpipe's
two again, so a load that comes and goes during fairmotion's minutes hits mgpipe's seconds too;
the fastest of each is kept:

(a) fairmotion 0.0.4 (``fairmotion.tasks.motion_graph``), a child process of its own venv
    (``--fairmotion-python``; it cannot share mgpipe's: its metadata pins torch 1.4.0), timed by
    ``os.wait4``'s rusage. It reports its parts itself: *load* (``asfamc.load`` and
    ``MotionWithVelocity.from_motion``, the per-frame velocities ``construct`` needs) and
    *construct* (``MotionGraph.construct`` with ``num_workers=1``, then ``reduce("scc")`` as its
    ``main.py`` does; user + system CPU of the process and its pool worker).
(b) mgpipe in this process through the library calls the stages make: ``convert`` →
    ``write_segments`` → ``write_distances`` → ``build_graph`` + ``write_graph`` (every file
    written as the CLI writes it; an untimed first run imports the modules, so this is the
    build alone).
(c) mgpipe's CLI: four processes ``mgpipe convert``, ``segment``, ``distances``, ``graph``, each
    timed by ``os.wait4``. "The CLI trio" (issue 24) is segment + distances + graph: the
    stages that build the graph from a clip file, the counterpart of fairmotion's *construct*;
    ``convert`` is the counterpart of its *load*, so the four together stand against load +
    construct.

Ratios are fairmotion / mgpipe in CPU (and wall): in-process build against load + construct; the
CLI trio against construct; the four CLI processes against load + construct and against
fairmotion's whole process (its interpreter start and imports too, as each CLI process pays its
own). Targets (issue 24): in-process ≥ 1000×, CLI trio ≥ 100× fairmotion's CPU.

Same configuration, as far as the two methods correspond:

- matched: the clip and its frame rate (120 fps: fairmotion's AMC reader stamps frames at 60 fps,
  so the child sets the motion's ``fps`` to 120 before the velocities); a node is 30 frames
  (``base_length = stride_length = 30/120 s``: non-overlapping windows, mgpipe's ``--length 30``);
  the pose comparison spans the 10 blend frames (``blend_length = compare_length = 10/120 s``,
  mgpipe's ``--blend 10``); one clip, one worker; the largest strongly connected component kept.
- not matched: the distance. mgpipe's default ``joint_angle`` is the mean geodesic angle per bone
  over all 10 blend frames, vectorised over every pair; fairmotion's is a weighted sum of joint
  angle and angular velocity differences, root and end-effector positions and velocities in the
  facing frame, and trajectory, at ``num_comparison=3`` sampled frames (4 of the 11, step 3),
  one pair and one joint at a time (scipy ``Rotation`` per joint). Weights and threshold are
  its ``main.py``'s defaults (``diff_threshold 5.0`` in its units); mgpipe's threshold is
  ``auto`` (a quantile with coverage). fairmotion evaluates every pair in full whatever the
  threshold, so its CPU does not depend on it; the edge counts are printed, not matched.
  fairmotion's nodes also stop ``compare_length + 1`` frames before the clip ends.
- a fix: fairmotion 0.0.4's ``Skeleton.num_end_effectors`` reads ``joint.child_joint``, which
  does not exist (its repository later spells it ``child_joints``), so ``construct`` raises
  ``AttributeError`` on any skeleton; the child replaces that one method with the corrected one.

The fairmotion venv, beside mgpipe's and never inside it (README, "Against fairmotion"):
    python3 -m venv .venv-fm && .venv-fm/bin/pip install --no-deps fairmotion==0.0.4
    .venv-fm/bin/pip install torch==2.13.0 networkx tqdm scipy numpy matplotlib

Run: python benchmarks/bench_fairmotion.py [--fairmotion-python .venv-fm/bin/python] [--repeat 2]
(fairmotion takes about 10 min of CPU per run, 40 min of wall at load 11 on 2 cores; skips,
saying why, without that python or ../shared)
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import DATA  # benchmarks/ is on sys.path when run

REPO = Path(__file__).resolve().parents[1]
CLIP = DATA / "cmu_multi_subject" / "01"
ASF, AMC = CLIP / "01.asf", CLIP / "01_01.amc"
FPS, LENGTH, BLEND = 120, 30, 10
#: fairmotion's main.py defaults (its command line's), in its own units
FM_WEIGHTS = dict(
    w_joint_pos=8.0,
    w_joint_vel=2.0,
    w_root_pos=0.5,
    w_root_vel=1.5,
    w_ee_pos=3.0,
    w_ee_vel=1.0,
    w_trajectory=1.0,
)
FM_THRESHOLD = 5.0


def _cpu_with_children() -> float:
    import resource

    a = resource.getrusage(resource.RUSAGE_SELF)
    b = resource.getrusage(resource.RUSAGE_CHILDREN)
    return a.ru_utime + a.ru_stime + b.ru_utime + b.ru_stime


def fairmotion_child() -> None:
    """Run in fairmotion's venv: load, construct, reduce; print one JSON line of its parts."""
    c0, w0 = _cpu_with_children(), time.perf_counter()
    from fairmotion.core import motion as fm_motion
    from fairmotion.core import velocity
    from fairmotion.data import asfamc
    from fairmotion.tasks.motion_graph import motion_graph

    def num_end_effectors(self) -> int:  # 0.0.4 reads j.child_joint (no such attribute)
        self.end_effectors = [j for j in self.joints if len(j.child_joints) == 0]
        return len(self.end_effectors)

    fm_motion.Skeleton.num_end_effectors = num_end_effectors
    c1, w1 = _cpu_with_children(), time.perf_counter()
    motion = asfamc.load(str(ASF), motion=str(AMC))
    motion.fps, motion.fps_inv = FPS, 1.0 / FPS  # its AMC reader assumes 60
    motion = velocity.MotionWithVelocity.from_motion(motion)
    c2, w2 = _cpu_with_children(), time.perf_counter()
    mg = motion_graph.MotionGraph(
        motions=[motion],
        motion_files=[str(AMC)],
        skel=motion.skel,
        fps=FPS,
        base_length=LENGTH / FPS,
        stride_length=LENGTH / FPS,
        blend_length=BLEND / FPS,
        compare_length=BLEND / FPS,
    )
    mg.construct(w_joints=None, **FM_WEIGHTS, diff_threshold=FM_THRESHOLD, num_workers=1)
    nodes, edges = mg.graph.number_of_nodes(), mg.graph.number_of_edges()
    mg.reduce(method="scc")
    c3, w3 = _cpu_with_children(), time.perf_counter()
    out = {
        "frames": motion.num_frames(),
        "nodes": nodes,
        "edges": edges,
        "scc_nodes": mg.graph.number_of_nodes(),
        "scc_edges": mg.graph.number_of_edges(),
        "import": (c1 - c0, w1 - w0),
        "load": (c2 - c1, w2 - w1),
        "construct": (c3 - c2, w3 - w2),
    }
    print("FAIRMOTION " + json.dumps(out), flush=True)


def timed(cmd: list[str], env: dict[str, str] | None = None) -> tuple[float, float, str]:
    """(CPU s, wall s, stdout) of one child process and the children it waited for."""
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        t = time.perf_counter()
        proc = subprocess.Popen(cmd, env=env, stdout=out, stderr=err)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t
        out.seek(0)
        err.seek(0)
        text, error = out.read().decode(), err.read().decode()
    if status:
        raise SystemExit(f"{' '.join(cmd[:4])} … failed ({status}): {error[-3000:]}")
    return usage.ru_utime + usage.ru_stime, wall, text


def run_fairmotion(python: str) -> dict:
    env = dict(os.environ, MPLBACKEND="Agg")
    cpu, wall, out = timed([python, __file__, "--child"], env)
    line = next(s for s in out.splitlines() if s.startswith("FAIRMOTION "))
    info = json.loads(line.removeprefix("FAIRMOTION "))
    info["process"] = (cpu, wall)
    return info


def mgpipe_in_process(tmp: Path) -> dict:
    """The four stages' library calls in this process; (CPU, wall) each and the graph's size."""
    from mgpipe.graph.build import build_graph
    from mgpipe.graph.distance import write_distances
    from mgpipe.graph.distances_file import open_distances
    from mgpipe.graph.graph_file import write_graph
    from mgpipe.graph.segments import write_segments
    from mgpipe.io.store import convert

    parts, marks = {}, [(time.process_time(), time.perf_counter())]

    def mark(name: str) -> None:
        marks.append((time.process_time(), time.perf_counter()))
        parts[name] = tuple(b - a for a, b in zip(marks[-2], marks[-1]))

    clip = tmp / "01_01.h5"
    convert(ASF, AMC, clip)
    mark("convert")
    seg = write_segments(tmp / "segments.h5", [clip], LENGTH, BLEND)
    mark("segment")
    write_distances(tmp / "distances.h5", seg, "joint_angle", {})
    mark("distances")
    with open_distances(tmp / "distances.h5") as df:
        result = build_graph(df.distances[()], seg)
        extra = {"metric": df.metric, "units": df.units}
    write_graph(
        tmp / "graph.graphml", result, seg, segments_fingerprint=seg.fingerprint, extra=extra
    )
    mark("graph")
    s = result.summary
    parts["summary"] = {k: s[k] for k in ("segments", "nodes", "transitions", "threshold")}
    return parts


def mgpipe_cli(tmp: Path) -> dict:
    py = [sys.executable, "-m", "mgpipe"]
    t = str(tmp)
    steps = {
        "convert": ["convert", str(ASF), str(AMC), "-o", f"{t}/c.h5"],
        "segment": ["segment", f"{t}/c.h5", "-o", f"{t}/s.h5", "-L", str(LENGTH), "-b", str(BLEND)],
        "distances": ["distances", f"{t}/s.h5", "-o", f"{t}/d.h5"],
        "graph": ["graph", f"{t}/d.h5", f"{t}/s.h5", "-o", f"{t}/g.graphml"],
    }
    out = {}
    for name, argv in steps.items():
        cpu, wall, _ = timed(py + argv)
        out[name] = (cpu, wall)
    return out


def _best(runs: list[dict], key: str) -> tuple[float, float]:
    return min(r[key][0] for r in runs), min(r[key][1] for r in runs)


def _sum(*pairs: tuple[float, float]) -> tuple[float, float]:
    return sum(p[0] for p in pairs), sum(p[1] for p in pairs)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument(
        "--fairmotion-python",
        default=str(REPO / ".venv-fm" / "bin" / "python"),
        help="python of a venv with fairmotion (default: the repository's .venv-fm)",
    )
    ap.add_argument("--repeat", type=int, default=1, help="rounds of mgpipe, fairmotion, mgpipe")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        return fairmotion_child()
    if not AMC.exists():
        print(f"skipped: {AMC} is absent (../shared/data not beside the repository)")
        return
    fm_py = args.fairmotion_python
    if not Path(fm_py).exists():
        print(
            f"skipped: no fairmotion python at {fm_py} (--fairmotion-python PATH; "
            "this script's docstring makes its venv)"
        )
        return
    check = subprocess.run([fm_py, "-c", "import fairmotion, torch"], capture_output=True)
    if check.returncode:
        print(f"skipped: {fm_py} cannot import fairmotion and torch")
        return
    fm, inproc, cli = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        runs = 0

        def mgpipe_round() -> None:  # both mgpipe builds, into fresh folders
            nonlocal runs
            for out, fn in ((inproc, mgpipe_in_process), (cli, mgpipe_cli)):
                runs += 1
                d = Path(tmp) / f"run{runs}"
                d.mkdir()
                out.append(fn(d))

        mgpipe_in_process(Path(tmp))  # imports, untimed
        for _ in range(args.repeat):  # mgpipe on both sides of each fairmotion run
            mgpipe_round()
            fm.append(run_fairmotion(fm_py))
            mgpipe_round()
    report(fm, inproc, cli, args.repeat)


def report(fm: list[dict], inproc: list[dict], cli: list[dict], repeat: int) -> None:
    f = fm[0]
    s = inproc[0]["summary"]
    stages = ("convert", "segment", "distances", "graph")
    load, construct, process = (_best(fm, k) for k in ("load", "construct", "process"))
    fm_build = _sum(load, construct)
    ip = {k: _best(inproc, k) for k in stages}
    ip_build = _sum(*ip.values())
    cl = {k: _best(cli, k) for k in stages}
    trio = _sum(cl["segment"], cl["distances"], cl["graph"])
    four = _sum(trio, cl["convert"])
    print(
        f"CMU 01_01: {f['frames']} frames, L={LENGTH} Nb={BLEND} at {FPS} fps; best of {repeat} "
        f"(fairmotion), {2 * repeat} (mgpipe); "
        f"load average {os.getloadavg()[0]:.1f}"
    )
    print(
        f"fairmotion: {f['nodes']} nodes, {f['edges']} edges under {FM_THRESHOLD:g} "
        f"(SCC {f['scc_nodes']} nodes, {f['scc_edges']} edges)"
    )
    print(
        f"mgpipe: {s['segments']} segments, auto threshold {s['threshold']:.3f}: "
        f"{s['nodes']} nodes, {s['transitions']} transitions"
    )
    rows = [
        ("fairmotion load (asfamc + velocities)", load),
        ("fairmotion construct + reduce", construct),
        ("fairmotion load + construct", fm_build),
        ("fairmotion whole process", process),
        *((f"mgpipe in-process {k}", v) for k, v in ip.items()),
        ("mgpipe in-process build", ip_build),
        *((f"mgpipe CLI {k}", v) for k, v in cl.items()),
        ("mgpipe CLI trio (segment+distances+graph)", trio),
        ("mgpipe CLI four (convert+trio)", four),
    ]
    print(f"{'':<44} {'CPU s':>9} {'wall s':>9}")
    for name, (c, w) in rows:
        print(f"{name:<44} {c:>9.3f} {w:>9.3f}")
    ratios = [
        ("in-process build vs load+construct", fm_build, ip_build, 1000),
        ("CLI trio vs construct", construct, trio, 100),
        ("CLI four vs load+construct", fm_build, four, None),
        ("CLI four vs whole process", process, four, None),
    ]
    print(f"{'fairmotion / mgpipe':<44} {'CPU':>9} {'wall':>9}  target (CPU)")
    for name, a, b, target in ratios:
        rc, rw = a[0] / b[0], a[1] / b[1]
        verdict = "" if target is None else f"≥ {target}×: {'met' if rc >= target else 'MISSED'}"
        print(f"{name:<44} {rc:>8.0f}× {rw:>8.0f}×  {verdict}")


if __name__ == "__main__":
    sys.exit(main())
