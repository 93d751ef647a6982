"""What the root-motion term's defaults were chosen from (docs/design.md §1.2, "Root motion").

Run: nice -n 10 python benchmarks/root_motion_weights.py SEGMENTS.h5 [SEGMENTS.h5 …]

Per segments file and metric, with the pose-only cost (every root-motion weight 0): the auto
threshold, the natural-successor distances (median, p90), and per root-motion group the feature
difference |Δf| (m/s, turn rad/s) over the auto graph's transitions and over natural successors.
The defaults make walk's p90 transition |Δ horizontal| cost its median natural-successor distance.
"""

from __future__ import annotations

import sys

import numpy as np

from mgpipe.graph.build import build_graph
from mgpipe.graph.metrics.root_motion import GROUPS, window_features
from mgpipe.graph.plan import DistancePlan, window_rows
from mgpipe.graph.segments import read_segments

ZERO = dict.fromkeys(GROUPS, 0.0)


def diff(g: str, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|Δf| per pair (feet: summed over the two feet)."""
    if g == "feet":
        return np.linalg.norm((a - b).reshape(-1, 2, 2), axis=2).sum(1)
    return np.linalg.norm(a - b, axis=1)


def q(x: np.ndarray) -> str:
    return f"median {np.median(x):.4g} p90 {np.percentile(x, 90):.4g}"


def main() -> int:
    for path in sys.argv[1:]:
        seg = read_segments(path)
        nn = seg.natural_next()
        last, first = window_rows(seg)
        fe, fs = window_features(seg, last), window_features(seg, first)
        i = np.flatnonzero(nn >= 0)
        for metric in ("joint_angle", "pointcloud"):
            d = DistancePlan(seg, metric, {}, ZERO).cross(slice(0, seg.n), slice(0, seg.n))[0]
            t = build_graph(d, seg, threshold="auto", auto_ceiling=0).summary["threshold"]
            m = d <= t
            np.fill_diagonal(m, False)
            m[i, nn[i]] = False
            a, b = np.nonzero(m)
            print(f"{path} {metric}: N={seg.n} t={t:.4g} natural {q(d[i, nn[i]])}; {a.size} edges")
            for g in fe:
                print(
                    f"  {g}: edges {q(diff(g, fe[g][a], fs[g][b]))}; "
                    f"natural {q(diff(g, fe[g][i], fs[g][nn[i]]))}",
                    flush=True,
                )
    return 0


if __name__ == "__main__":
    sys.exit(main())
