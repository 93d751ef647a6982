"""Lazy start-up: ``mgpipe <command>`` imports only the module registering it (commands.MODULES)."""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import subprocess
import sys

import pytest

from mgpipe.cli import commands
from mgpipe.cli.main import build_parser


def _registered(module: str) -> set[str]:
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers()
    importlib.import_module(f"{commands.__name__}.{module}").register(sub)
    return set(sub.choices)


def test_the_table_names_every_command_of_every_module_and_nothing_else() -> None:
    modules = sorted(info.name for info in pkgutil.iter_modules(commands.__path__))
    assert sorted(set(commands.MODULES.values())) == modules  # no module left out of the table
    for mod in modules:
        assert _registered(mod) == {c for c, m in commands.MODULES.items() if m == mod}, mod


def test_a_command_builds_only_its_modules_parser_and_no_command_builds_all() -> None:
    assert set(build_parser("segment").commands) == {"segment"}
    assert set(build_parser("convert").commands) == {"convert", "export"}
    assert set(build_parser("info").commands) == {"info"}
    assert set(build_parser(None).commands) == set(commands.MODULES)
    assert set(build_parser("--help").commands) == set(commands.MODULES)


# The libraries a stage must start without (what made every stage's start-up 0.6 s): the
# graph readers and the downloader's, matplotlib and plotly (imported where a figure is drawn).
HEAVY = ["matplotlib", "networkx", "plotly", "ssl", "urllib.request"]


@pytest.mark.slow  # a fresh interpreter per stage
@pytest.mark.parametrize(
    "command", ["convert", "segment", "distances", "graph", "synthesize", "metrics", "render"]
)
def test_a_stage_starts_without_the_other_stages_libraries(command: str) -> None:
    code = (
        "import sys\nfrom mgpipe.cli.main import main\n"
        f"try:\n    main([{command!r}, '--help'])\nexcept SystemExit:\n    pass\n"
        f"print([m for m in {HEAVY!r} if m in sys.modules])"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    assert out.strip().splitlines()[-1] == "[]", command
