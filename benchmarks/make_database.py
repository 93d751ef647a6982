"""Build a large motion database from real clips on ONE skeleton, for the scale benchmarks.

Run: python benchmarks/make_database.py OUT_DIR [--frames 1000000] [--length 30] [--blend 10]
     python benchmarks/make_database.py OUT_DIR --pool --mirror --frames 3900000
         (CMU-sized: every clip of every shared set, pooled on walker.ASF, mirrored)
     python benchmarks/make_database.py OUT_DIR --export-amc 0.8,1.0087,1.1652
         (writes OUT_DIR/amc/*.amc for the clips at those speeds: the sources for
          ``mgpipe metrics`` on motion synthesized from this database)

Source: the 14 clips of ../shared/data/walker_fwd3 and walker_back_side (one subject, one
skeleton ``walker.ASF``, 42,818 frames of forward, backward and sideways walking at 120 fps).
Each clip is resampled at S playback speeds evenly spaced in 0.8…1.2× (S = the fewest that reach
``--frames``; 23 for one million): output frame k is the source at time k·speed, root position
interpolated linearly and every joint's local rotation by slerp (``mgpipe.motion.rotations``),
then written back as AMC channels (``pose_to_channels``) and converted like any clip
(``store.write_clip``: FK once). Clips are taken speed by speed, clip by clip, and the last one is
cut so the database has exactly ``--frames`` frames.

``--pool`` takes every clip the shared sets have instead (walker_fwd3, walker_back_side, cmu16_walk
and the 15 subjects of cmu_multi_subject: 178 clips, 160,140 frames), each CMU clip retargeted onto
walker.ASF (``mgpipe.motion.retarget``: every subject fits it). ``--mirror`` appends each clip's
left–right mirror in the segments (``write_segments(mirror=True)``, as ``segment.mirror`` does),
so half of ``--frames`` is resampled and the mirrors make the rest. The CMU part of AMASS is about
3.9 M frames at 120 Hz (1,983 motions): ``--pool --mirror --frames 3900000`` is a database of
its size. Output: ``OUT_DIR/clips/*.h5`` and
``OUT_DIR/segments.h5`` (``write_segments`` at L, Nb). Deterministic: no randomness at all.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np
from common import DATA

from mgpipe.graph.segments import write_segments
from mgpipe.io.amc import parse_amc
from mgpipe.io.asf import parse_asf
from mgpipe.io.store import write_clip
from mgpipe.motion.kinematics import Rig, motion_to_pose, pose_to_channels
from mgpipe.motion.rotations import slerp

SOURCES = ("walker_fwd3", "walker_back_side")
POOLED = (*SOURCES, "cmu16_walk", "cmu_multi_subject")
TARGET = DATA / "walker_fwd3" / "walker.ASF"


def source_clips(sets: tuple[str, ...] = SOURCES) -> list[Path]:
    out = []
    for name in sets:
        folder = DATA / name
        if not folder.exists():
            sys.exit(f"needs {folder} (../shared/data)")
        out += sorted(p for p in folder.rglob("*") if p.suffix.lower() == ".amc")
    return out


def _asf_of(amc: Path) -> Path:
    """The skeleton beside a clip (one .asf/.ASF per folder in the shared sets)."""
    found = sorted(p for p in amc.parent.iterdir() if p.suffix.lower() == ".asf")
    if len(found) != 1:
        sys.exit(f"expected one .asf beside {amc}, found {len(found)}")
    return found[0]


def load_motions(amcs: list[Path], skel):
    """Each clip as a Motion on ``skel``: parsed on its own skeleton, retargeted where that is
    another one."""
    from mgpipe.motion.retarget import plan_retarget, retarget_motion

    skels, plans, out = {}, {}, []
    for p in amcs:
        asf = _asf_of(p)
        if asf.resolve() == Path(skel.path).resolve():
            out.append(parse_amc(p, skel))
            continue
        if asf not in skels:
            skels[asf] = parse_asf(asf)
            plans[asf] = plan_retarget(skels[asf], skel)
        out.append(retarget_motion(skels[asf], parse_amc(p, skels[asf]), skel, plans[asf])[0])
    return out


def resample(root_t: np.ndarray, local: np.ndarray, speed: float, frames: int | None = None):
    """(F', 3), (F', J, 4): the clip played at ``speed`` (frame k = source time k·speed)."""
    n = root_t.shape[0]
    t = np.arange(0.0, n - 1 + 1e-9, speed)
    if frames is not None:
        t = t[:frames]
    i0 = np.minimum(np.floor(t).astype(np.int64), n - 2)
    f = t - i0
    rt = (1 - f)[:, None] * root_t[i0] + f[:, None] * root_t[i0 + 1]
    q = slerp(local[i0], local[i0 + 1], f[:, None])
    return rt, q


def speeds_for(total: int, source_frames: int) -> np.ndarray:
    """The fewest speeds in 0.8…1.2 whose resampled clips reach ``total`` frames."""
    for s in range(1, 1000):
        sp = np.linspace(0.8, 1.2, s) if s > 1 else np.array([1.0])
        if sum(int(source_frames / x) for x in sp) >= total:
            return sp
    raise ValueError(total)


def export_amc(out: Path, speeds: list[str]) -> None:
    """AMC files of the database's clips at ``speeds`` (suffix of their names, e.g. 0.8000)."""
    from mgpipe.io.amc import write_amc
    from mgpipe.io.store import read_clip

    (out / "amc").mkdir(exist_ok=True)
    done = 0
    for s in speeds:
        for h5 in sorted((out / "clips").glob(f"*_x{float(s):.4f}.h5")):
            write_amc(out / "amc" / f"{h5.stem}.amc", read_clip(h5).motion)
            done += 1
    print(f"wrote {done} AMC files to {out / 'amc'} (walker.ASF is their skeleton)")


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--export-amc", default=None, help="comma-separated speeds (see above)")
    ap.add_argument("--frames", type=int, default=1_000_000)
    ap.add_argument("--length", type=int, default=30)
    ap.add_argument("--blend", type=int, default=10)
    ap.add_argument("--pool", action="store_true", help="every shared clip, on walker.ASF")
    ap.add_argument("--mirror", action="store_true", help="append each clip's mirror")
    args = ap.parse_args(argv)
    if args.export_amc:
        export_amc(args.out, args.export_amc.split(","))
        return 0
    t0 = time.perf_counter()
    amcs = source_clips(POOLED if args.pool else SOURCES)
    skel = parse_asf(TARGET)
    rig = Rig.from_skeleton(skel)
    motions = load_motions(amcs, skel)
    poses = [motion_to_pose(skel, m, rig) for m in motions]
    src_frames = sum(m.n_frames for m in motions)
    plain = args.frames // 2 if args.mirror else args.frames
    speeds = speeds_for(plain, src_frames)
    clips_dir = args.out / "clips"
    clips_dir.mkdir(parents=True, exist_ok=True)
    files, left = [], plain
    for s in speeds:
        for amc, m, (rt, q) in zip(amcs, motions, poses):
            if left <= args.blend:
                break
            rt2, q2 = resample(rt, q, float(s), left)
            ch = pose_to_channels(rig, m, rt2, q2)
            m2 = dataclasses.replace(m, channels=ch, frame_numbers=np.arange(1, len(ch) + 1))
            name = f"{amc.parent.name}-{amc.stem}_x{s:.4f}" if args.pool else f"{amc.stem}_x{s:.4f}"
            out = clips_dir / f"{name}.h5"
            write_clip(out, skel, m2, fps=120.0, name=name, source_sha256=f"{name}:{ch.shape}")
            files.append(out)
            left -= len(ch)
    t1 = time.perf_counter()
    print(f"{len(files)} clips written in {t1 - t0:.0f} s; segmenting", flush=True)
    seg = write_segments(args.out / "segments.h5", files, args.length, args.blend, args.mirror)
    print(
        f"{len(files)} clips ({len(speeds)} speeds {speeds[0]:.2f}–{speeds[-1]:.2f}× of "
        f"{len(amcs)} sources, {src_frames} frames), {int(seg.clip_offset[-1])} frames, "
        f"{seg.n} segments (L={args.length}, Nb={args.blend}{', mirrored' if args.mirror else ''})"
        f" in {time.perf_counter() - t0:.0f} s (segments {time.perf_counter() - t1:.0f} s)"
        f" → {args.out / 'segments.h5'}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
