"""What each job asks a cluster for: memory and time from the size of its inputs.

A scheduler runs a job only where its request fits and kills it when it outgrows it, so a
request far above the need queues jobs one at a time, and one below kills them. Each stage's
figures are measured (``logs/{ds}/*.benchmark.tsv`` of the embedded walk, and the 1M-frame
database of README "Big databases"), as a base plus a slope per MB of input, doubled on each
retry (``attempt``). ``cpus_per_task`` is the rule's ``threads`` (the Slurm plugin's default);
the rules pass these callables as their ``resources`` (workflow/rules/*.smk), so a
``--default-resources slurm_account=…`` on the command line leaves them in place.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class Need:
    """``mem_mb`` = mem_base + mem_per_mb × input MB; ``runtime`` (minutes) likewise."""

    mem_base: float
    mem_per_mb: float
    minutes_base: float
    minutes_per_mb: float


#: stage → its measured need. The bases hold the interpreter and libraries (0.1–0.3 GB peak on
#: the walk); the slopes come from the 1M-frame database (segments.h5 of 1,000,000 frames:
#: SEGMENTS_MB_PER_MFRAME below): distances and graph 3.2 GB, synthesize 2.3 GB, render 2.5 GB,
#: each with a margin of 1.5×; minutes at a quarter of the measured speed on 2 cores.
SEGMENTS_MB_PER_MFRAME = 1500.0
NEEDS: dict[str, Need] = {
    "convert": Need(500, 40, 5, 1),  # input: one AMC (≈ 0.2 MB per 1,000 frames)
    "segment": Need(500, 3.0, 5, 0.01),  # input: the clips' HDF5
    "distances": Need(1000, 3.2, 10, 0.02),  # input: segments.h5
    "merge-distances": Need(500, 1.5, 5, 0.005),  # input: the shards
    "graph": Need(1000, 0.5, 10, 0.01),  # input: distances.h5 + segments.h5
    "synthesize": Need(1000, 2.3, 10, 0.01),  # input: graph + segments.h5
    "metrics": Need(1000, 2.0, 10, 0.01),  # input: the motion + segments.h5
    "render": Need(1000, 2.5, 15, 0.02),  # input: segments, distances, graph, motion
    "viewer": Need(1000, 1.0, 10, 0.005),
}


def _size_mb(input) -> float:
    try:
        return float(input.size_mb)
    except (AttributeError, FileNotFoundError, TypeError):
        return 0.0


def job_mem_mb(stage: str) -> Callable:
    """The rule's ``mem_mb``: a callable Snakemake evaluates once the inputs exist."""
    need = NEEDS[stage]

    def mem(wildcards, input, attempt) -> int:
        return int(round((need.mem_base + need.mem_per_mb * _size_mb(input)) * attempt))

    return mem


def job_runtime(stage: str) -> Callable:
    """The rule's ``runtime`` in minutes."""
    need = NEEDS[stage]

    def minutes(wildcards, input, attempt) -> int:
        return int(round((need.minutes_base + need.minutes_per_mb * _size_mb(input)) * attempt))

    return minutes
