"""The package map of docs/code.md holds: subpackages by role, imports only downward, no cycle,
no module over 500 lines."""

from __future__ import annotations

import ast
from pathlib import Path

import networkx as nx
import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "mgpipe"

# docs/code.md, "The dependency rule": a package imports only packages on lower floors.
FLOORS = {
    "core": 0,
    "motion": 1,
    "io": 2,
    "graph": 3,
    "synth": 4,
    "evaluate": 5,
    "viz": 6,
    "cli": 7,
    "workflow": 7,
}
TOP = {"__init__", "__main__"}  # the package's own entry points
MAX_LINES = 500


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """mgpipe modules ``name`` imports (anywhere in the file, functions included)."""
    is_pkg = path.name == "__init__.py"
    here = name.split(".") if name else []
    package = here if is_pkg else here[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                target = base + (node.module.split(".") if node.module else [])
            elif node.module and node.module.split(".")[0] == "mgpipe":
                target = node.module.split(".")[1:]
            else:
                continue
            for alias in node.names:
                full = ".".join(target + [alias.name])
                found.add(full if full in modules else ".".join(target))
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "mgpipe":
                    found.add(".".join(alias.name.split(".")[1:]))
    return {m for m in found if m in modules and m != name}


def _graph() -> nx.DiGraph:
    modules = _modules()
    g = nx.DiGraph()
    for name, path in modules.items():
        g.add_node(name)
        for dep in _imports(name, path, modules):
            g.add_edge(name, dep)
    return g


def _package(module: str) -> str:
    return module.split(".")[0] if module else ""


def test_every_module_sits_in_a_role_package() -> None:
    loose = [m for m in _modules() if "." not in m and m not in TOP and m not in FLOORS and m]
    assert not loose, f"modules outside the role packages of docs/code.md: {loose}"


def test_imports_go_only_downward() -> None:
    bad = []
    for a, b in _graph().edges:
        pa, pb = _package(a), _package(b)
        if pa in TOP or pb in ("", *TOP) or pa == pb:
            continue
        if FLOORS[pb] >= FLOORS[pa]:
            bad.append(f"{a} → {b}")
    assert not bad, "imports against the dependency rule (docs/code.md):\n" + "\n".join(bad)


def test_no_import_cycle() -> None:
    cycles = list(nx.simple_cycles(_graph()))
    assert not cycles, f"import cycles: {cycles[:5]}"


@pytest.mark.parametrize("name", sorted(_modules()))
def test_module_size(name: str) -> None:
    n = len(_modules()[name].read_text(encoding="utf-8").splitlines())
    assert n <= MAX_LINES, f"{name}: {n} lines (docs/code.md: at most {MAX_LINES}; split it)"


def test_code_map_names_every_package() -> None:
    text = (PACKAGE.parents[1] / "docs" / "code.md").read_text(encoding="utf-8")
    missing = [p for p in FLOORS if f"`mgpipe.{p}`" not in text]
    assert not missing, f"docs/code.md does not describe: {missing}"
