"""Parameter studies: a grid over pipeline parameters, one cached directory per stage and point."""

from __future__ import annotations

import itertools
from collections.abc import Container, Mapping
from dataclasses import dataclass
from typing import Any

from ..core.errors import InputError

#: Grid parameter → its column (and path part) in the study, in pipeline order: a point's
#: directory nests them, so points that differ only downstream (say, in the seed) share the
#: upstream stages (segments, distances, graph).
STUDY_PARAMS = {
    "segment.length": "segment_length",
    "segment.blend": "segment_blend",
    "graph.threshold": "graph_threshold",
    "graph.contact_aware": "graph_contact_aware",
    "synthesis.foot_cleanup": "synthesis_foot_cleanup",
    "synthesis.transition": "synthesis_transition",
    "synthesis.seed": "synthesis_seed",
}
#: The column names, in order (what summary tables lead with).
COLUMNS = list(STUDY_PARAMS.values())
# Paramspace's own directory pattern (col~{col}/…), cut after each stage's last parameter.
_LEVELS = [f"{col}~{{{col}}}" for col in COLUMNS]
STAGE_DIRS = {
    "segments": "/".join(_LEVELS[:2]),
    "graph": "/".join(_LEVELS[:4]),
    "motion": "/".join(_LEVELS),
}


def graph_dir(point: str) -> str:
    """A study point's graph directory: its path up to the graph stage's last parameter."""
    return "/".join(point.split("/")[: STAGE_DIRS["graph"].count("/") + 1])


@dataclass(frozen=True)
class Study:
    dataset: str
    points: Any  # snakemake.utils.Paramspace over COLUMNS
    varied: list[str]  # the columns the grid varies (the rest come from the config)


def check_segment_params(length: int, blend: int, where: str) -> None:
    if blend > length:
        raise InputError(
            where, None, f"segment.blend (Nb={blend}) must not exceed segment.length (L={length})"
        )


def _config_value(config: Mapping[str, Any], dotted: str) -> Any:
    section, key = dotted.split(".")
    return config[section][key]


def load_studies(config: Mapping[str, Any], datasets: Container[str]) -> dict[str, Study]:
    """Study name → its dataset and the Paramspace of its grid points."""
    import pandas as pd
    from snakemake.utils import Paramspace

    out = {}
    for name, spec in config["studies"].items():
        if spec["dataset"] not in datasets:
            raise InputError(f"study '{name}'", None, f"dataset '{spec['dataset']}' is not defined")
        grid = {p: spec["grid"].get(p, [_config_value(config, p)]) for p in STUDY_PARAMS}
        rows = [dict(zip(COLUMNS, values)) for values in itertools.product(*grid.values())]
        for row in rows:
            check_segment_params(row["segment_length"], row["segment_blend"], f"study '{name}'")
        space = Paramspace(pd.DataFrame(rows, columns=COLUMNS, dtype=object))
        if space.wildcard_pattern != STAGE_DIRS["motion"]:
            raise AssertionError(f"Paramspace layout changed: {space.wildcard_pattern}")
        out[name] = Study(spec["dataset"], space, [STUDY_PARAMS[p] for p in spec["grid"]])
    return out
