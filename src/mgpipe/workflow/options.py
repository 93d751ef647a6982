"""Where a config key becomes a stage's command-line options: one table, asked by every rule.

A stage's options are the same whichever rule runs it — a dataset's rule, a study's, a path's, a
path study's — except that a grid point overrides the keys its study varies. So each rule's
``params.args`` is ``stage_options(stage, config, wildcards)``: a grid point's values arrive as
its wildcards (the study's columns, ``segment_blend`` for ``segment.blend``), and a rule without
such wildcards gets the config's values. A rule run by ``use rule … with:`` keeps the params of
the rule it uses, so a stage's options are written once, in ``STAGES`` below.

The result is one string, ``--name=value`` for each option: Snakemake's params trigger compares
the values of a job's parameters without their names, so the names must travel with the values
(docs/workflow.md, "Why parameters travel as one string").
"""

from __future__ import annotations

import math
import operator
import re
import shlex
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from .paths import PATH_STUDY_PARAMS, path_spec
from .studies import STUDY_PARAMS


def opts(**kw: Any) -> str:
    """``--name=value`` options (``_`` → ``-``); None and False leave one out, True is a flag."""
    out = []
    for k, v in kw.items():
        flag = f"--{k.replace('_', '-')}"
        if v is None or v is False:
            continue
        if v is True:
            out.append(flag)
        else:
            out.append(shlex.quote(f"{flag}={_text(v)}"))
    return " ".join(out)


def _text(v: Any) -> str:
    """A value as the command line gets it: a float short (``0.01``, ``7``) unless that loses
    digits (``%g`` keeps six), then in full."""
    if isinstance(v, float):
        short = f"{v:g}"
        return short if not math.isfinite(v) or float(short) == v else repr(v)
    return str(v)


def _weights(weights: Mapping[str, float]) -> str | None:
    return ",".join(f"{b}={w:g}" for b, w in sorted(weights.items())) or None


def _same(value: Any) -> Any:
    return value


def _float_or_none(value: Any) -> float | None:
    return None if value is None else float(value)


@dataclass(frozen=True)
class Option:
    """One command-line option of a stage and the config key it comes from."""

    name: str  # the option: --name, with _ → -
    key: str  # the config key (section.key); path.frames: the followed path's own frames
    value: Callable[[Any], Any] = _same  # config value → option value (None, False: left out)


#: Stage → its options from the config, in command-line order.
STAGES: dict[str, tuple[Option, ...]] = {
    "segment": (
        Option("length", "segment.length"),
        Option("blend", "segment.blend"),
        Option("mirror", "segment.mirror"),
    ),
    "distances": (
        Option("metric", "distance.metric"),
        Option("weights", "distance.weights", _weights),
        Option("root_motion", "distance.root_motion", _weights),
        Option("method", "distance.method"),
        Option("keep_quantile", "distance.keep_quantile", _float_or_none),
        Option("keep_radius", "distance.keep_radius", _float_or_none),
        # the sparse radius covers what the graph's auto threshold can choose with these
        Option("auto_degree", "graph.auto_degree"),
        Option("auto_ceiling", "graph.auto_ceiling"),
    ),
    "graph": (
        Option("threshold", "graph.threshold"),
        Option("successor_factor", "graph.successor_factor"),
        Option("auto_degree", "graph.auto_degree"),
        Option("auto_ceiling", "graph.auto_ceiling"),
        Option("no_prune", "graph.prune", operator.not_),
        Option("contact_aware", "graph.contact_aware"),
    ),
    "synthesize": (
        Option("frames", "synthesis.frames"),
        Option("seed", "synthesis.seed"),
        Option("foot_cleanup", "synthesis.foot_cleanup"),
        Option("transition", "synthesis.transition"),
    ),
    # mgpipe synthesize --follow: the walk along a path (docs/follow.md)
    "follow": (
        Option("frames", "path.frames"),
        Option("horizon", "follow.horizon"),
        Option("commit", "follow.commit"),
        Option("transition_cost", "follow.transition_cost"),
        Option("tolerance", "follow.tolerance"),
        Option("foot_cleanup", "synthesis.foot_cleanup"),
        Option("transition", "synthesis.transition"),
    ),
}

#: A grid point's column (a wildcard of the study rules) → the config key it overrides.
POINT_KEYS = {col: key for key, col in {**STUDY_PARAMS, **PATH_STUDY_PARAMS}.items()}

_INT = re.compile(r"[+-]?\d+")
_FLOAT = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")


def point_value(text: Any) -> Any:
    """A grid point's value from its wildcard text (``"True"``, ``"10"``, ``"0.5"``, ``"auto"``):
    the value the config would hold, so a point and the config give the same option text."""
    if not isinstance(text, str):
        return text
    if text in ("True", "False"):
        return text == "True"
    if _INT.fullmatch(text):
        return int(text)
    if _FLOAT.fullmatch(text):
        return float(text)
    return text


def _point(point: Any) -> dict[str, Any]:
    """Column → value of a grid point (Snakemake's wildcards, a dict, or None), other wildcards
    (``ds``, ``study``, …) dropped."""
    if point is None:
        return {}
    items = point.items() if hasattr(point, "items") else point
    return {
        col: v if col == "path" else point_value(v)  # a path's name stays a name ("8")
        for col, v in items
        if col in POINT_KEYS
    }


def config_value(config: Mapping[str, Any], key: str, point: Mapping[str, Any]) -> Any:
    """The value of config ``key`` at the grid point (its own value where the point varies it)."""
    for col, k in POINT_KEYS.items():
        if k == key and col in point:
            return point[col]
    if key == "path.frames":  # the cap of the path followed (paths.{name}.frames)
        return path_spec(config["paths"], point["path"])[1]
    section, name = key.split(".")
    return config[section][name]


def stage_options(stage: str, config: Mapping[str, Any], point: Any = None) -> str:
    """The options of ``mgpipe <stage>`` (``follow``: ``synthesize --follow``) as the rules'
    ``params.args``: the config's values, with a grid point's where it gives them."""
    at = _point(point)
    return opts(**{o.name: o.value(config_value(config, o.key, at)) for o in STAGES[stage]})


def follow_spec(config: Mapping[str, Any], point: Any) -> str:
    """The ``--follow`` JSON of the path a rule follows (its wildcard ``path``), with a path
    study point's ``path_size``."""
    at = dict(point.items()) if hasattr(point, "items") else dict(point)
    return path_spec(config["paths"], at["path"], at.get("path_size"))[0]
