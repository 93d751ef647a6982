"""The distance metrics on blend windows, one module each, by name.

Adding a metric: a module here with a ``Metric`` subclass (``base.py`` says what it provides),
and its line in ``METRICS``. The CLI's ``--metric`` and the config schema's ``distance.metric``
enum follow this registry (``tests/test_distance.py`` checks the schema).
"""

from __future__ import annotations

from ...core.errors import InputError
from .base import Metric
from .joint_angle import JointAngle
from .pointcloud import PointCloud

METRICS: dict[str, type[Metric]] = {
    JointAngle.name: JointAngle,
    PointCloud.name: PointCloud,
}
DEFAULT_METRIC = JointAngle.name


def metric_class(name: str) -> type[Metric]:
    """The registered metric ``name`` (an error naming the parameter ``metric`` otherwise)."""
    if not isinstance(name, str) or name not in METRICS:
        raise InputError.of_param(
            "metric", f"expected --metric one of {', '.join(METRICS)}", f"found {name!r}"
        )
    return METRICS[name]


def describe() -> str:
    """``name (summary)`` of every metric, for ``--help``: ``a (…), b (…) or c (…)``."""
    items = [f"{name} ({m.summary})" for name, m in METRICS.items()]
    return " or ".join([", ".join(items[:-1]), items[-1]]) if len(items) > 1 else items[0]


__all__ = ["DEFAULT_METRIC", "METRICS", "Metric", "describe", "metric_class"]
