"""Shared test helpers: where the mocap data lives (the embedded walk, the shared sets), and a tiny
hand-written skeleton."""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

REPO = Path(__file__).resolve().parents[1]
DATA = REPO.parent / "shared" / "data"
#: The embedded default dataset (CMU subject 16, 16 walks): always present, shipped with the repo.
WALK = REPO / "data" / "walk"
FIXTURES = Path(__file__).resolve().parent / "fixtures"


def data_path(*parts: str) -> Path:
    """A path under ../shared/data, or skip the test (with the reason) when it is absent."""
    p = DATA.joinpath(*parts)
    if not p.exists():
        pytest.skip(
            f"shared mocap data not present: {p} (this case needs that shared set; "
            "the cases on the embedded data/walk run without it)"
        )
    return p


def dataset_files(name: str) -> tuple[Path, list[Path]]:
    """(the .asf, the sorted .amc files) of a real dataset: ``walk`` is the embedded data/walk,
    any other name a folder under ../shared/data (the test skips, with the reason, without it)."""
    folder = WALK if name == "walk" else data_path(*name.split("/"))
    files = sorted(folder.iterdir())
    (asf,) = [p for p in files if p.suffix.lower() == ".asf"]
    return asf, [p for p in files if p.suffix.lower() == ".amc"]


def dataset_file(name: str, file: str) -> Path:
    """One file of a real dataset (as ``dataset_files``): dataset_file('walk', '16_17.amc')."""
    folder = WALK if name == "walk" else data_path(*name.split("/"))
    return folder / file


@pytest.fixture
def tiny_asf() -> Path:
    return FIXTURES / "tiny.asf"


@pytest.fixture
def tiny_amc() -> Path:
    return FIXTURES / "tiny.amc"


@pytest.fixture(scope="session")
def converted(tmp_path_factory) -> Callable[[str], list[Path]]:
    """name → that dataset's clips converted to HDF5 (``{amc stem}.h5``, in file order), each
    dataset once per test session."""
    from mgpipe.io.store import convert

    made: dict[str, list[Path]] = {}

    def get(name: str) -> list[Path]:
        if name not in made:
            asf, amcs = dataset_files(name)
            tmp = tmp_path_factory.mktemp(f"{name.replace('/', '_')}_clips")
            for amc in amcs:
                convert(asf, amc, tmp / f"{amc.stem}.h5")
            made[name] = [tmp / f"{amc.stem}.h5" for amc in amcs]
        return made[name]

    return get


@pytest.fixture(scope="session")
def walk_clips(converted) -> list[Path]:
    """The embedded walk's 16 clips converted to HDF5, once per test session."""
    return converted("walk")


@pytest.fixture(scope="session")
def walker_fwd3_clips(converted) -> list[Path]:
    """The three walker_fwd3 clips converted to HDF5, once per test session (skips without it)."""
    return converted("walker_fwd3")


@pytest.fixture(scope="session")
def built(tmp_path_factory) -> Path:
    """The tiny pipeline's files, written once by the ``mgpipe`` command (``hostile``); tests
    that change files work on a copy (``work``)."""
    from hostile import build_tiny_pipeline

    return build_tiny_pipeline(tmp_path_factory.mktemp("pipeline") / "p")


@pytest.fixture
def work(built: Path, tmp_path: Path, monkeypatch) -> Path:
    """A fresh copy of ``built`` as the working directory."""
    d = tmp_path / "w"
    shutil.copytree(built, d)
    monkeypatch.chdir(d)
    return d


def real_sets() -> list[str]:
    """The embedded walk and every shared set (``cmu16_walk`` is the walk's own files; the CMU
    subjects one set each: one skeleton per folder, listed when ../shared is there; the walker
    sets are always listed and skip with the reason without it)."""
    sets = ["walk", "walker_fwd3", "walker_back_side"]
    cmu = DATA / "cmu_multi_subject"
    if cmu.exists():
        sets += [f"cmu_multi_subject/{p.name}" for p in sorted(cmu.iterdir()) if p.is_dir()]
    return sets


@pytest.fixture(scope="session")
def real_segments(tmp_path_factory, converted) -> Callable[[str], Any]:
    """name → that set's segments (L 30, Nb 10) written once per test session."""
    made = {}

    def get(name: str):
        if name not in made:
            tmp = tmp_path_factory.mktemp(name.replace("/", "_"))
            from mgpipe.graph.segments import write_segments

            made[name] = write_segments(tmp / "segments.h5", converted(name), 30, 10)
        return made[name]

    return get
