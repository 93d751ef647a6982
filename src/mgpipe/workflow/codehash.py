"""A hash of the code behind each ``mgpipe`` subcommand, for the rules' ``params``.

Snakemake reruns a job whose parameters changed, so with this hash among them an upgraded mgpipe
reruns exactly the stages whose code changed (``snakemake -n`` lists them), and no other. The
code of a stage is the module in ``mgpipe.cli.commands`` that registers the subcommand plus every
mgpipe module it imports, transitively (imports inside functions included), with the data files
beside those modules (the viewer's page, style and script) and the modules a string names as
``"mgpipe.<module>:<name>"`` (the figure registry, ``mgpipe.viz.registry``): a static, slightly
generous closure, so a change never goes unnoticed. The package version counts only for stages
that import it (they write it into their outputs).
"""

from __future__ import annotations

import functools
import hashlib
import re
from pathlib import Path

PACKAGE_ROOT = Path(__file__).resolve().parents[1]  # src/mgpipe


def _module_file(root: Path, dotted: str) -> Path | None:
    """File of module ``dotted`` (relative to the package root, '' = the package itself)."""
    base = root.joinpath(*dotted.split(".")) if dotted else root
    for cand in (base.with_suffix(".py"), base / "__init__.py"):
        if cand.is_file():
            return cand
    return None


_FROM = re.compile(r"^[ \t]*from[ \t]+(\.*)([\w.]*)[ \t]+import[ \t]+(\([^)]*\)|[^\n#]*)", re.M)
_IMPORT = re.compile(r"^[ \t]*import[ \t]+([^\n#]+)", re.M)
_PARSER = re.compile(r"\.add_parser\(\s*[\"']([^\"']+)[\"']")
_NAMED = re.compile(r"[\"']mgpipe((?:\.\w+)+)(?::\w+)?[\"']")  # "mgpipe.a.b:function"


def _names(text: str) -> list[str]:
    """The names of an import list: ``a, b as c``, or parenthesised over lines with comments."""
    text = re.sub(r"#[^\n]*", "", text).replace("\\\n", " ").strip("() \t\n")
    return [n.split()[0] for n in text.split(",") if n.strip()]


@functools.cache
def _scan(root: Path, path: Path) -> tuple[frozenset[str], frozenset[str]]:
    """(dotted names, relative to the package, of the package modules ``path`` imports; the
    subcommands it registers with ``….add_parser("<command>", …)``).

    Read with line patterns, not ``ast`` (10× faster: this runs on every plan, and parsing was
    0.3 s of a 2 s re-plan). An import written in a string or comment only adds a module: the
    closure stays on the generous side, as it must."""
    package = path.relative_to(root).parts[:-1]  # the package holding ``path``
    text = path.read_text(encoding="utf-8")
    found: set[str] = set()
    for dots, module, names in _FROM.findall(text):
        if dots:
            level = len(dots)
            base = package[: len(package) - (level - 1)] if level > 1 else package
            parts = list(base) + (module.split(".") if module else [])
        elif module.split(".")[0] == root.name:
            parts = module.split(".")[1:]
        else:
            continue
        found.add(".".join(parts))
        found.update(".".join(parts + [name]) for name in _names(names))
    for names in _IMPORT.findall(text):
        for name in _names(names):
            if name.split(".")[0] == root.name:
                found.add(".".join(name.split(".")[1:]))
    found.update(dotted[1:] for dotted in _NAMED.findall(text))
    return frozenset(found), frozenset(_PARSER.findall(text))


def _command_module(root: Path, command: str) -> Path:
    for path in sorted((root / "cli" / "commands").glob("*.py")):
        if command in _scan(root, path)[1]:
            return path
    raise KeyError(f"no mgpipe subcommand {command!r} in {root / 'cli' / 'commands'}")


def stage_files(command: str, root: Path = PACKAGE_ROOT) -> list[Path]:
    """The files whose content is the code ``mgpipe <command>`` runs, sorted: its modules and
    the data files beside them."""
    todo = [_command_module(root, command)]
    seen: dict[Path, None] = {}
    while todo:
        path = todo.pop()
        if path in seen:
            continue
        seen[path] = None
        for dotted in _scan(root, path)[0]:
            mod = _module_file(root, dotted)
            if mod is not None and mod not in seen:
                todo.append(mod)
    data = {
        f
        for d in {p.parent for p in seen}
        for f in d.iterdir()
        if f.is_file() and f.suffix not in (".py", ".pyc")
    }
    return sorted(seen.keys() | data)


@functools.cache
def stage_hash(command: str, root: Path = PACKAGE_ROOT) -> str:
    """12 hex digits identifying the code ``mgpipe <command>`` runs."""
    h = hashlib.sha256()
    for path in stage_files(command, root):
        h.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()[:12]
