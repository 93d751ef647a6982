"""What a job asks a cluster for (mgpipe.workflow.resources): scaled by its input, ×2 a retry."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from mgpipe.workflow.resources import NEEDS, job_mem_mb, job_runtime


def test_memory_and_time_grow_with_the_input_and_double_on_each_retry() -> None:
    need = NEEDS["distances"]
    small, big = SimpleNamespace(size_mb=1.0), SimpleNamespace(size_mb=1500.0)  # 1M frames
    mem, minutes = job_mem_mb("distances"), job_runtime("distances")
    assert mem(None, small, 1) == round(need.mem_base + need.mem_per_mb)
    assert mem(None, big, 1) > 4000  # the 1M-frame database's 3.2 GB, with its margin
    assert mem(None, big, 2) == 2 * mem(None, big, 1)
    assert minutes(None, big, 1) > minutes(None, small, 1) >= need.minutes_base


def test_an_input_not_there_yet_asks_for_the_base() -> None:
    class Missing:
        @property
        def size_mb(self) -> float:
            raise FileNotFoundError("segments.h5")

    assert job_mem_mb("graph")(None, Missing(), 1) == NEEDS["graph"].mem_base


def test_every_stage_with_figures_is_a_workflow_stage() -> None:
    with pytest.raises(KeyError):
        job_mem_mb("no-such-stage")
    assert set(NEEDS) >= {"convert", "segment", "distances", "graph", "synthesize", "render"}
