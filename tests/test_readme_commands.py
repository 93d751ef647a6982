"""Every command the README and the files' headers show works as written (issue 22 #1).

The commands are read from the text itself (code blocks and inline code of README.md and
docs/follow.md, ``#`` comments of the config files, profiles and the Snakefile): each ``mgpipe``
command is parsed by mgpipe's own parser (its flags exist, its required arguments are there),
each ``snakemake`` command is dry-run from the repository as a user would type it. Commands on
placeholders (``DIR``, ``/path/to/…``, ``URL_OR_FOLDER``) and the report (no dry run) are left
out by rule, not by hand.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import DATA, REPO

DOCS = [REPO / "README.md", REPO / "docs" / "follow.md", REPO / "docs" / "workflow.md"]
HEADERS = [
    REPO / "config.yaml",
    REPO / "Snakefile",
    *sorted((REPO / "tests" / "config").glob("*.yaml")),
    *sorted((REPO / "workflow" / "profiles").glob("*/config.yaml")),
]
#: Words that stand for something the reader supplies: such a command is an example, not a run.
PLACEHOLDER = re.compile(r"/path/to|URL|\bDIR\b|\bFILE\b|<|\{[a-z_]+\}|…|PATH\b|\bN\b")


def _commands(text: str, comments: bool) -> list[str]:
    """Command lines of a document: code-block lines, inline code, ``#`` comment lines."""
    found = []
    if comments:
        lines = [m.group(1) for m in re.finditer(r"(?m)^#\s+(.*)$", text)]
        text = "\n".join(lines)
        found += [ln for ln in lines if re.match(r"(snakemake|mgpipe) ", ln)]
    for block in re.findall(r"```(?:bash|sh)?\n(.*?)```", text, re.S):
        block = block.replace("\\\n", " ")
        found += [ln for ln in block.splitlines() if re.match(r"\s*(snakemake|mgpipe|pip) ", ln)]
    found += re.findall(r"`(snakemake [^`]+)`", text)  # inline `mgpipe x` names a command
    out = []
    for cmd in found:
        cmd = re.sub(r"\s+#.*$", "", cmd).strip()
        cmd = cmd.split(" && ")[-1]  # `pip install -e . && snakemake …`: the command after
        out.append(cmd)
    return out


def _all_commands() -> list[str]:
    cmds = []
    for doc in DOCS:
        cmds += _commands(doc.read_text(encoding="utf-8"), comments=False)
    for f in HEADERS:
        cmds += _commands(f.read_text(encoding="utf-8"), comments=True)
    return list(dict.fromkeys(cmds))


def _mgpipe_argv(cmd: str) -> list[str] | None:
    """The argv of an ``mgpipe`` example: optional parts ``[…]`` left out, ``a|b`` as a."""
    from mgpipe.cli.main import build_parser

    if not cmd.startswith("mgpipe ") or "…" in cmd or "<" in cmd:
        return None
    if cmd.split()[1] not in build_parser().commands:  # prose: "mgpipe workflow configuration"
        return None
    cmd = re.sub(r"\[[^\]]*\]", " ", cmd)
    words = shlex.split(cmd)[1:]
    return [w.split("|")[0] if "|" in w and not w.startswith("{") else w for w in words]


def _runnable(cmd: str) -> bool:
    """A snakemake command to dry-run: no placeholder, not the report (it has no dry run), not
    a profile for a cluster, not a rerun of a rule named by a placeholder."""
    return not PLACEHOLDER.search(cmd) and not re.search(r"--report|--profile|--forcerun", cmd)


MGPIPE = [c for c in _all_commands() if _mgpipe_argv(c)]
SNAKEMAKE = [c for c in _all_commands() if c.startswith("snakemake ") and _runnable(c)]


def test_the_extraction_finds_the_readme_commands():
    """A guard on the reader above: the README's main job and a few others are among those run."""
    assert "snakemake -c2 results/walk.amc" in SNAKEMAKE
    assert "snakemake -c2 results/walker_fwd3.amc --configfile tests/config/shared.yaml" in (
        SNAKEMAKE
    )
    assert len(MGPIPE) >= 15 and len(SNAKEMAKE) >= 8, (MGPIPE, SNAKEMAKE)


@pytest.mark.parametrize("cmd", MGPIPE)
def test_mgpipe_command_parses(cmd):
    from mgpipe.cli.main import build_parser

    argv = _mgpipe_argv(cmd)
    try:
        build_parser().parse_args(argv)
    except SystemExit as exit:  # argparse's error: the command as written does not parse
        pytest.fail(f"{cmd!r} does not parse (exit {exit.code})")


@pytest.mark.slow
@pytest.mark.parametrize("cmd", SNAKEMAKE)
def test_snakemake_command_dry_runs(cmd):
    words = shlex.split(cmd)[1:]
    if "shared.yaml" in cmd and not DATA.exists():
        pytest.skip(f"{cmd}: needs ../shared/data")
    env = dict(os.environ, MPLBACKEND="Agg")
    proc = subprocess.run(
        [sys.executable, "-m", "snakemake", *words, "-n", "--quiet", "rules"],
        cwd=REPO,
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert proc.returncode == 0, f"{cmd}:\n{(proc.stdout + proc.stderr)[-3000:]}"
    assert "Traceback" not in proc.stderr and "Error" not in proc.stderr, proc.stderr[-3000:]


def test_the_old_configfile_order_is_the_failure_it_was():
    """``--configfile FILE TARGET`` reads TARGET as a config file (Snakemake 9): the README
    must not show it anywhere."""
    for cmd in _all_commands():
        words = cmd.split()
        if "--configfile" in words:
            after = words[words.index("--configfile") + 1 :]
            rest = [w for w in after[1:] if not w.startswith("-")]
            assert not rest, f"{cmd}: {rest} would be read as config files"


def test_headers_are_read():
    assert Path(REPO / "tests" / "config" / "shared.yaml") in HEADERS
