"""The help a newcomer reads (issue 22 #7, #10): commands in pipeline order, every option
explained, defaults shown as values, nothing that only a developer can read."""

from __future__ import annotations

import argparse
import pkgutil
import re

import pytest

from mgpipe.cli import commands
from mgpipe.cli.main import build_parser, main

PIPELINE = [
    "fetch",
    "convert",
    "export",
    "segment",
    "distances",
    "merge-distances",
    "graph",
    "synthesize",
    "metrics",
    "render",
    "viewer",
    "overview",
    "serve",
    "info",
]


def _subcommands() -> dict[str, argparse.ArgumentParser]:
    return build_parser().commands


def test_modules_list_names_every_command_module():
    found = {m.name for m in pkgutil.iter_modules(commands.__path__)}
    assert set(commands.MODULES.values()) == found


def test_commands_in_pipeline_order(capsys):
    assert list(_subcommands()) == PIPELINE
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    positions = [re.search(rf"\n    {name}\s", out).start() for name in PIPELINE]
    assert positions == sorted(positions)


def test_top_help_is_for_users(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    assert "registers" not in out and "mgpipe.cli" not in out and "``" not in out
    flat = " ".join(out.split())
    assert "pipeline order" in flat and "exits 2" in flat and "exit 1" in flat


@pytest.mark.parametrize("name", PIPELINE)
def test_every_option_has_help_without_code_names(name):
    parser = _subcommands()[name]
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        assert action.help, f"{name} {action.option_strings or action.dest}: no help"
        text = action.help
        assert "docs/" not in text, f"{name} {action.dest}: cites a doc, not the value: {text}"
        assert "MAX_FRAMES" not in text and "mgpipe." not in text, f"{name}: {text}"


def test_follow_defaults_shown_are_the_search_defaults():
    from mgpipe.cli.commands.synthesize import FOLLOW_DEFAULTS
    from mgpipe.synth.follow import FollowParams

    params = FollowParams()
    assert {k: getattr(params, k) for k in FOLLOW_DEFAULTS} == FOLLOW_DEFAULTS
    helps = {a.dest: a.help for a in _subcommands()["synthesize"]._actions}
    for key, value in FOLLOW_DEFAULTS.items():
        assert f"(default {value:g})" in helps[key] if value is not None else "auto" in helps[key]
    from mgpipe.cli.commands.synthesize import AUTO_HORIZON
    from mgpipe.synth.follow import DENSE_DEGREE, HORIZON_DENSE_S, HORIZON_SPARSE_S

    assert f"{HORIZON_DENSE_S:g} s on a graph with {DENSE_DEGREE:g} or more" in AUTO_HORIZON
    assert AUTO_HORIZON.endswith(f"else {HORIZON_SPARSE_S:g} s")


def test_frames_default_is_the_workflows():
    """``--frames`` is optional and its default is the config's ``synthesis.frames``."""
    from conftest import REPO

    from mgpipe.cli.commands.synthesize import DEFAULT_FRAMES
    from mgpipe.workflow.config import load_schema

    schema = load_schema(REPO / "workflow" / "schemas" / "config.schema.yaml")
    assert schema["properties"]["synthesis"]["properties"]["frames"]["default"] == DEFAULT_FRAMES
    helps = {a.dest: a.help for a in _subcommands()["synthesize"]._actions}
    assert f"default {DEFAULT_FRAMES}" in helps["n_frames"]


def test_frames_omitted_writes_the_default_length(built, tmp_path, capsys):
    out = tmp_path / "o.amc"
    argv = ["synthesize", str(built / "graph.graphml"), str(built / "segments.h5"), "-o", str(out)]
    assert main(argv) == 0
    from mgpipe.cli.commands.synthesize import DEFAULT_FRAMES

    assert f"{DEFAULT_FRAMES} frames" in capsys.readouterr().out


def test_render_help_names_every_figure():
    from mgpipe.viz.registry import REGISTRY

    text = _subcommands()["render"].description
    assert all(f"{f.name}.png" in text for f in REGISTRY)
