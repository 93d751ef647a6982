"""The auto threshold's parameters and the largest threshold it can choose (docs/formats.md,
Graph): the graph stage (``threshold``) searches under this cap, and the sparse stage stores every
pair under it, so that the graph from sparse distances is the dense stage's. Both compute it from
the same numbers (the quantile sample's rows and the natural-successor distances), so the same
way, bit for bit."""

from __future__ import annotations

import numpy as np

# auto threshold: at least this quantile of the off-diagonal distances … (0.3 %: on walker_fwd3 the
# 1 % level gave foot skating 1.31–1.63× the worst source over seeds 0–3, 0.3 % gives 1.01–1.24×
# over seeds 0–7 with every 1-minute walk still visiting all three clips; coverage below keeps it
# connected)
AUTO_QUANTILE = 0.003
AUTO_COVERAGE = 0.90  # … and at least enough for the largest SCC to hold this node fraction
# … but never a quantile giving more than this many transitions per segment: a fixed quantile's
# out-degree grows with the database (0.3 % of 33,175 segments: 99 per node, and walks that take a
# transition at nearly every segment skated 0.70–0.97× the median source in 2 of 5 seeds even
# after the footskate cleanup; 10 per node: docs/design.md §2). Below 3,334 segments it is inert.
AUTO_DEGREE = 10.0
# … and never above the larger of t_q and this quantile of the natural-successor distances
# d(i, i+1): a transition costlier than 90 % of the data's own continuations is not added to
# reach coverage; the graph keeps fewer segments instead (issue 21: CMU 09's auto 15.06 became
# 8.13, its walks' precision 0.10 → 0.45; walker_back_side 3.37 → 3.05, P 0.50 → 0.83). 0: none.
AUTO_CEILING = 0.9


def lowered_quantile(quantile: float, degree: float, n: int) -> float:
    """The quantile part's level: ``quantile``, lowered to ``degree / (N − 1)`` (0: no cap)."""
    if degree > 0 and n > 1:
        return min(quantile, degree / (n - 1))
    return quantile


def quantile_levels(quantile: float) -> np.ndarray:
    """The quantile levels probed: 0.1 % steps, plus ``quantile`` when it is off them."""
    levels = np.round(np.arange(1, 1001) / 1000, 3)
    if not np.isclose(levels, quantile, rtol=0, atol=1e-12).any():  # off the 0.1 % steps
        levels = np.sort(np.append(levels, quantile))
    return levels


def first_level(levels: np.ndarray, quantile: float) -> int:
    """The index of ``quantile`` among ``levels`` (the quantile part's level)."""
    return min(int(np.searchsorted(levels, quantile - 1e-12)), len(levels) - 1)


def level_threshold(vals: np.ndarray, levels: np.ndarray, k: int) -> float:
    """The threshold of level ``k`` over the sorted sample ``vals`` (the last: above them all)."""
    if k >= len(levels) - 1:
        return float(np.nextafter(vals[-1], np.inf))
    return float(np.quantile(vals, levels[k]))


def ceiling_cap(
    vals: np.ndarray, natural: np.ndarray, quantile: float, ceiling: float
) -> float | None:
    """``max(t_q, the ceiling quantile of the finite natural distances)``: auto never chooses
    more (None: no ceiling, or no natural successor). ``quantile``: already lowered."""
    nat = natural[np.isfinite(natural)] if ceiling > 0 else np.zeros(0)
    if not nat.size:
        return None
    levels = quantile_levels(quantile)
    t_q = level_threshold(vals, levels, first_level(levels, quantile))
    return max(t_q, float(np.quantile(nat, ceiling)))
