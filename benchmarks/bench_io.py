"""Foundation figures: AMC parsing (fast vs line-by-line baseline), FK, convert of the largest clip.

Run: python benchmarks/bench_io.py   (needs ../shared/data)
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from common import DATA, best  # noqa: E402  (benchmarks/ is on sys.path when run)

from mgpipe.io.amc import parse_amc, parse_amc_baseline
from mgpipe.io.asf import parse_asf
from mgpipe.io.store import convert
from mgpipe.motion.kinematics import Rig, forward_kinematics, motion_to_pose


def main() -> int:
    walker = DATA / "walker_fwd3"
    if not walker.exists():
        print(f"skipped: {walker} not present")
        return 0
    skel = parse_asf(walker / "walker.ASF")
    amc = walker / "walk_fwd_circle.AMC"
    mb = amc.stat().st_size / 1e6
    fast = best(lambda: parse_amc(amc, skel))
    base = best(lambda: parse_amc_baseline(amc, skel), repeat=3)
    n = parse_amc(amc, skel).n_frames
    print(
        f"parse {amc.name} ({mb:.1f} MB, {n} frames): {fast * 1e3:.0f} ms "
        f"(line-by-line baseline {base * 1e3:.0f} ms, {base / fast:.1f}x faster)"
        "  [target < 250 ms, >= 5x]"
    )

    motion = parse_amc(amc, skel)
    rig = Rig.from_skeleton(skel)
    motion.channels = motion.channels[:5000]
    motion.frame_numbers = motion.frame_numbers[:5000]
    t, m = motion_to_pose(skel, motion, rig, as_matrix=True)
    fk = best(lambda: forward_kinematics(rig, t, m), repeat=10)
    fk_pos = best(lambda: forward_kinematics(rig, t, m, rotations=False), repeat=10)
    pose = best(lambda: motion_to_pose(skel, motion, rig, as_matrix=True), repeat=10)

    def naive():  # one frame at a time, same maths
        for f in range(0, 5000, 50):
            forward_kinematics(rig, t[f : f + 1], m[f : f + 1])

    naive_t = best(naive, repeat=3) * 50
    print(
        f"FK 5000 frames x {rig.n_joints} joints: {fk * 1e3:.1f} ms "
        f"(+ {pose * 1e3:.1f} ms AMC angles -> rotations); "
        f"per-frame loop {naive_t * 1e3:.0f} ms, {naive_t / fk:.0f}x  [target < 50 ms]; "
        f"positions only {fk_pos * 1e3:.1f} ms"
    )

    clips = sorted(
        (p for p in DATA.rglob("*") if p.suffix.lower() == ".amc"), key=lambda p: p.stat().st_size
    )
    big = clips[-1]
    asf = next(p for p in big.parent.iterdir() if p.suffix.lower() == ".asf")
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "big.h5"
        conv = best(lambda: convert(asf, big, out), repeat=3)
        size = out.stat().st_size / 1e6
    frames = parse_amc(big, parse_asf(asf)).n_frames
    print(
        f"convert largest shared clip {big.parent.name}/{big.name} "
        f"({big.stat().st_size / 1e6:.1f} MB, "
        f"{frames} frames): {conv * 1e3:.0f} ms -> {size:.1f} MB HDF5"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
