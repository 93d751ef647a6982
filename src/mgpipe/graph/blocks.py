"""Running a kernel over row blocks: worker threads, shards of the work, progress bars.

Both distance stages cut their work into a fixed list of spans (the same in a shard as in a
single run, so a shard computes exactly the single run's entries) and run them here.
"""

from __future__ import annotations

import os
import re
import sys
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from typing import TypeVar

from ..core.blas import blas_one_thread
from ..core.errors import InputError

T = TypeVar("T")


def default_threads() -> int:
    """Row threads when none are asked for: the CPUs this process may use, at most 4."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return min(cores or 1, 4)


def progress_bar(total: int, desc: str, progress: bool | None, n: int):
    """A tqdm bar on stderr, or None. ``progress=None``: only on a terminal and for N ≥ 3000
    (log files of workflow jobs stay free of bar redraws)."""
    if progress is None:
        progress = sys.stderr.isatty() and n >= 3000
    if not progress:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="row", desc=desc, file=sys.stderr)


def shard_label(shard: tuple[int, int] | None, rows: tuple[int, int] | None = None) -> str:
    """``""`` for a single run, ``", shard K/S (rows A:B)"`` for a shard (bars and messages)."""
    if shard is None or shard == (1, 1):
        return ""
    span = f" (rows {rows[0]}:{rows[1]})" if rows is not None else ""
    return f", shard {shard[0]}/{shard[1]}{span}"


def ordered_blocks(
    fn: Callable[[int, int], T],
    spans: list[tuple[int, int]],
    bar=None,
    threads: int | None = None,
) -> Iterator[tuple[int, int, T]]:
    """``fn(a, b)`` over row spans on a few threads, yielded in order with at most 2·workers
    results in flight (bounded memory). numpy releases the GIL in matmul and ufuncs, so two
    threads use both cores of a laptop."""
    workers = max(1, min(threads or default_threads(), len(spans)))
    with blas_one_thread(), ThreadPoolExecutor(max_workers=workers) as ex:
        queue: list = []
        for s in spans + [None] * (2 * workers):
            if s is not None:
                queue.append((s, ex.submit(fn, *s)))
            if queue and (len(queue) >= 2 * workers or s is None):
                (a, b), fut = queue.pop(0)
                out = fut.result()
                if bar is not None:
                    bar.update(b - a)
                yield a, b, out
    if bar is not None:
        bar.close()


def shard_slice(count: int, shard: tuple[int, int] | None) -> slice:
    """Shard ``(k, S)`` (k = 1…S) of ``count`` work units: the k-th of S nearly equal runs."""
    if shard is None:
        return slice(0, count)
    k, s = shard
    return slice((k - 1) * count // s, k * count // s)


#: Most shards a run may be cut into (``--shard K/S``, the workflow's ``distance.shards``): each
#: is a job, and a shard beyond the row blocks is an empty file; more is a mistake, not a plan.
MAX_SHARDS = 1000
_SHARD = re.compile(r"([0-9]{1,18})/([0-9]{1,18})")


def parse_shard(shard: str | None) -> tuple[int, int] | None:
    """``"K/S"`` (ASCII digits, 1 ≤ K ≤ S ≤ MAX_SHARDS) → (K, S); ``None`` → None (one run)."""
    if shard is None:
        return None
    m = _SHARD.fullmatch(shard.strip())
    kk, ss = (int(m.group(1)), int(m.group(2))) if m else (0, 0)
    if not (1 <= kk <= ss <= MAX_SHARDS):
        raise InputError.of_param(
            "shard", f"expected --shard K/S with 1 ≤ K ≤ S ≤ {MAX_SHARDS}", f"found {shard!r}"
        )
    return kk, ss
