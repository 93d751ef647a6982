"""What a graph's default walk will look like, told before any walk: the share of frames a
random walk spends blending, and the warnings ``graph.json``, the log and the batch summary
carry (docs/formats.md, Graph: ``warnings``).

A degenerate graph is not an error (a user may want it), but it must not pass silently: CMU 09's
auto threshold once took 46 % of all pairs and its walks blended 43 % of their frames.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .weights import Edges

MIN_SCC = 0.90  # warn when the graph keeps fewer of the segments than this …
MAX_BLENDED = 0.50  # … or a default walk would spend more of its frames blending


def stationary(edges: Edges, n: int, iterations: int = 2000, tol: float = 1e-12) -> np.ndarray:
    """(n,) the walk's long-run visit shares (power iteration on the lazy chain ½(I + P), which
    has P's stationary distribution and converges on periodic graphs too; deterministic)."""
    has = np.bincount(edges.src, minlength=n) > 0
    pi = has / max(int(has.sum()), 1)
    for _ in range(iterations):
        nxt = 0.5 * (pi + np.bincount(edges.dst, weights=pi[edges.src] * edges.weight, minlength=n))
        nxt /= nxt.sum()
        done = np.abs(nxt - pi).max() < tol
        pi = nxt
        if done:
            break
    return pi


def blended_share(edges: Edges, n: int, length: int, blend: int) -> tuple[float, float]:
    """(transitions per step, blended share of output frames) of a long random walk: a step
    outputs ``L`` frames, ``Nb`` fewer after a transition, and a transition blends ``Nb``
    (measured walks: walk 0.59 / 24 %, this gives 0.59 / 25 %; CMU 09 0.91 / 43 %, 44 %)."""
    if len(edges) == 0:
        return 0.0, 0.0
    pi = stationary(edges, n)
    p = float(np.sum(pi[edges.src] * edges.weight * ~edges.natural))
    return p, p * blend / max(length - p * blend, 1e-12)


def warnings(summary: dict[str, Any]) -> list[str]:
    """One sentence per problem, naming its cause and the way out."""
    out = []
    t = summary["threshold"]
    if summary["scc_fraction"] < MIN_SCC:
        why = (
            f"the auto threshold stopped at its ceiling {t:.4g} (the natural successors' "
            f"q{summary.get('auto_ceiling', 0):g}): more coverage needs transitions dearer than "
            "the data's own continuations"
            if summary.get("ceiling_bound")
            else f"transitions under the threshold {t:.4g} do not join the rest"
        )
        lost = list(summary.get("removed_by_clip", {}).items())
        where = ", ".join(f"{c} {r}/{t}" for c, (r, t) in lost[:4]) + (", …" if lost[4:] else "")
        out.append(
            f"the graph keeps {summary['nodes']} of {summary['segments']} segments "
            f"({summary['scc_fraction']:.0%} < {MIN_SCC:.0%}"
            + (f"; left out of {len(lost)} clips: {where}" if lost else "")
            + f"): {why}; set --threshold for coverage at any cost"
        )
    blended = summary.get("walk_blended_share")
    if blended is not None and blended > MAX_BLENDED:
        out.append(
            f"a default walk would spend {blended:.0%} of its frames blending (> "
            f"{MAX_BLENDED:.0%}; {summary['walk_transitions_per_step']:.2f} transitions per "
            f"step at threshold {t:.4g}, {summary['threshold_quantile']:.1%} of all pairs): "
            "the segments are too far apart to chain without blending most of the time"
        )
    return out
