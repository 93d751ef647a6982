"""The files each target rule asks for: path names only, nothing is read (so a broken dataset
costs nothing until a target needs it)."""

from __future__ import annotations

from collections.abc import Container, Iterable

from ..viz.registry import REGISTRY

#: The render stage's figures (results/{ds}/plots/{name}.png), from the figure registry.
PLOTS = [f.name for f in REGISTRY]
#: Figure → its report caption, a file in workflow/report/.
CAPTIONS = {f.name: f.caption for f in REGISTRY}


def render_targets(ds: str) -> list[str]:
    return [f"results/{ds}/{ds}.gif"] + [f"results/{ds}/plots/{p}.png" for p in PLOTS]


def dataset_targets(names: Iterable[str], bvh: Container[str] = ()) -> list[str]:
    """What a dataset's target rule (and `all`) builds for each dataset; a BVH dataset's motion
    also as BVH on its own hierarchy (``results/{ds}.bvh``)."""
    out = []
    for ds in names:
        out += [f"results/{ds}.amc"] + ([f"results/{ds}.bvh"] if ds in bvh else [])
        out += [f"results/{ds}/{f}" for f in ("path.tsv", "graph.graphml", "graph.json")]
        out += [f"results/{ds}/metrics.json", f"results/{ds}/viewer.html"]
        out += [f"results/{ds}/overview.html"]
        out += render_targets(ds)
    return out


def batch_targets(
    names: Iterable[str], broken: Iterable[str], bvh: Container[str] = ()
) -> list[str]:
    """`all`: every dataset's targets, and a broken dataset's error job in place of its targets,
    so `all` fails naming it while the others build (all of them with --keep-going)."""
    bad = set(broken)
    ok = [ds for ds in names if ds not in bad]
    return dataset_targets(ok, bvh) + [f"results/{ds}/dataset-error" for ds in sorted(bad)]


def path_targets(ds: str, name: str) -> list[str]:
    """What following path ``name`` on dataset ``ds`` writes."""
    out = f"results/{ds}/paths/{name}"
    files = [f"{out}.amc", f"{out}/path.tsv", f"{out}/metrics.json", f"{out}/{name}.gif"]
    return files + [f"{out}/viewer.html"] + [f"{out}/plots/{p}.png" for p in PLOTS]
