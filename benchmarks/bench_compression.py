"""HDF5 settings for the per-frame arrays of clip and segments files: size and time, measured.

The arrays are a real segments file's (``mgpipe segment`` on the embedded walk's 16 clips,
7,208 frames), repeated to ``--frames`` frames (chunks are compressed one by one, and no chunk
holds a repeat, so the ratio is the data's). For each setting: the bytes of the file image,
the seconds to build it in memory (what ``io.h5.write_h5`` does), to read every array back
whole (``read_segments``) and to read ``--segments`` random segments' frames (a stage that reads
only what it uses). Every setting keeps fletcher32 (the corrupt-chunk errors need it).

Run: python benchmarks/bench_compression.py [--frames 200000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

REPO = Path(__file__).resolve().parents[1]
WALK = REPO / "data" / "walk"
ARRAYS = ("root_translation", "local_rotations", "positions", "contacts")

#: name → (h5py filter options, chunk rows)
SETTINGS = {
    "none, 1024 rows": ({}, 1024),
    "lzf, 1024": ({"compression": "lzf"}, 1024),
    "lzf+shuffle, 1024": ({"compression": "lzf", "shuffle": True}, 1024),
    "gzip 1, 1024": ({"compression": "gzip", "compression_opts": 1}, 1024),
    "gzip 1+shuffle, 1024 (old)": (
        {"compression": "gzip", "compression_opts": 1, "shuffle": True},
        1024,
    ),
    "none, 30 rows (a segment)": ({}, 30),
    "none, 240 (8 segments)": ({}, 240),
    "none, 4096": ({}, 4096),
    "lzf, 240": ({"compression": "lzf"}, 240),
}


def walk_arrays(tmp: Path) -> dict[str, np.ndarray]:
    """The per-frame arrays of a segments file of the whole embedded walk."""
    env = dict(os.environ)
    clips = []
    for amc in sorted(WALK.glob("*.amc")):
        out = tmp / f"{amc.stem}.h5"
        cmd = [sys.executable, "-m", "mgpipe", "convert", str(WALK / "16.asf"), str(amc)]
        subprocess.run(cmd + ["-o", str(out)], check=True, env=env, capture_output=True)
        clips.append(str(out))
    seg = tmp / "segments.h5"
    subprocess.run(
        [sys.executable, "-m", "mgpipe", "segment", *clips, "-o", str(seg)],
        check=True,
        env=env,
        capture_output=True,
    )
    with h5py.File(seg) as h5:
        return {k: h5[k][()] for k in ARRAYS}


def image(arrays: dict[str, np.ndarray], filters: dict, rows: int) -> bytes:
    h5 = h5py.File("bench.h5", "w", driver="core", backing_store=False)
    try:
        for k, a in arrays.items():
            chunks = (min(rows, len(a)),) + a.shape[1:]
            h5.create_dataset(
                k, data=a, chunks=chunks, fletcher32=True, track_times=False, **filters
            )
        h5.flush()
        return h5.id.get_file_image()
    finally:
        h5.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=200_000)
    ap.add_argument("--segments", type=int, default=1000, help="random segments read")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        base = walk_arrays(Path(tmp))
        reps = -(-args.frames // len(base["positions"]))
        arrays = {k: np.concatenate([v] * reps)[: args.frames] for k, v in base.items()}
        raw = sum(a.nbytes for a in arrays.values())
        rng = np.random.default_rng(0)
        starts = rng.integers(0, args.frames - 30, args.segments)
        path = Path(tmp) / "f.h5"
        print(
            f"{args.frames:,} frames, {raw / 1e6:.1f} MB raw; best of {args.repeat}; "
            f"load {os.getloadavg()[0]:.1f}"
        )
        print(f"{'setting':<28} {'MB':>7} {'ratio':>5} {'write s':>7} {'read s':>6} {'segs s':>6}")
        for name, (filters, rows) in SETTINGS.items():
            write = read = segs = float("inf")
            for _ in range(args.repeat):
                t = time.perf_counter()
                img = image(arrays, filters, rows)
                write = min(write, time.perf_counter() - t)
                path.write_bytes(img)
                t = time.perf_counter()
                with h5py.File(path) as h5:
                    back = {k: h5[k][()] for k in ARRAYS}
                read = min(read, time.perf_counter() - t)
                t = time.perf_counter()
                with h5py.File(path) as h5:
                    ds = [h5[k] for k in ARRAYS]
                    for s in starts.tolist():
                        for d in ds:
                            d[s : s + 30]
                segs = min(segs, time.perf_counter() - t)
            for k in ARRAYS:  # every setting gives the same values back
                assert np.array_equal(back[k], arrays[k]), (name, k)
            mb = len(img) / 1e6
            print(
                f"{name:<28} {mb:>7.1f} {raw / len(img):>5.2f} {write:>7.3f} {read:>6.3f} "
                f"{segs:>6.3f}"
            )


if __name__ == "__main__":
    main()
