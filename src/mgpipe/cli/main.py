"""The ``mgpipe`` command. Each module in ``mgpipe.cli.commands`` registers its own subcommands,
in the pipeline order of ``commands.MODULES``.

Every failure is one line on stderr in the error format of ``mgpipe.core.errors`` (README):
bad input and bad option values exit 2; an interrupted command exits 130 and a closed output pipe
141, both leaving no partial output; anything unexpected (a bug) prints
``ERROR mgpipe <command>: …`` and exits 1 — set ``MGPIPE_DEBUG=1`` to see its traceback instead.
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import sys
import textwrap

from .. import __version__
from ..core.errors import InputError
from ..io.atomic import check_outputs
from . import commands

DEBUG_ENV = "MGPIPE_DEBUG"


class UsageError(Exception):
    """A command line argparse rejected, already in the one-line error format."""


class Parser(argparse.ArgumentParser):
    """argparse, but a bad command line is one ``ERROR <option>: …`` line (exit 2), no usage."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(usage_message(self.prog, message))


def _option_label(names: str) -> str:
    """``-n/--frames`` → ``--frames``: the long spelling, as the documentation uses it."""
    parts = names.split("/")
    return next((p for p in parts if p.startswith("--")), parts[0])


def usage_message(prog: str, message: str) -> str:
    """argparse's message as ``<option>: <message> (see '<prog> --help')``."""
    hint = f" (see '{prog} --help')"
    m = re.match(r"argument (\S+): (.*)", message, re.S)
    if m:
        return f"{_option_label(m.group(1))}: {m.group(2)}{hint}"
    m = re.match(r"the following arguments are required: (.*)", message)
    if m:
        names = m.group(1).split(", ")
        return f"{_option_label(names[0])}: expected {m.group(1)}, found none{hint}"
    m = re.match(r"unrecognized arguments: (\S+)", message)
    if m:
        return f"{m.group(1)}: expected an option or argument of {prog}, found this one{hint}"
    m = re.match(r"ambiguous option: (\S+)", message)
    if m:
        return f"{m.group(1)}: {message}{hint}"
    return f"{prog}: {message}{hint}"


_DESCRIPTION = """\
Motion graphs from ASF/AMC motion capture: clips in, a graph of their segments, endless new \
motion out. The commands, in pipeline order (each has --help): fetch and convert bring clips in; \
segment, distances and graph build the motion graph; synthesize walks it (or follows a path); \
metrics, render, viewer and overview show what came out; info summarises any file mgpipe reads \
or writes.

Bad input prints one line, ERROR <file>:<line>: <expected>, <found> (or ERROR <option>: …), \
exits 2 and leaves no partial output; Ctrl-C exits 130, also leaving nothing half-written. \
Anything else is a bug: ERROR mgpipe <command>: unexpected …, exit 1 (MGPIPE_DEBUG=1 shows the \
traceback)."""
#: The command's help: what it does and its commands in pipeline order, for a user (paragraphs
#: wrapped here: argparse would run them together).
DESCRIPTION = "\n\n".join(textwrap.fill(par, 78) for par in _DESCRIPTION.split("\n\n"))


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of every subcommand, or with ``command`` only of the module registering it:
    a stage imports the library it runs and no other (``commands.MODULES``)."""
    parser = Parser(
        prog="mgpipe", description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--version", action="version", version=f"mgpipe {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    if command in commands.MODULES:
        mods = [commands.MODULES[command]]
    else:  # every module, in the order of their first command (pipeline order)
        mods = list(dict.fromkeys(commands.MODULES.values()))
    for mod in mods:
        importlib.import_module(f"{commands.__name__}.{mod}").register(sub)
    parser.commands = sub.choices  # type: ignore[attr-defined]  (name → subcommand parser)
    return parser


def _one_line(text: str, limit: int = 400) -> str:
    """One printable line: whitespace runs (a file name's tab or newline) become one space and
    undecodable bytes of a file name (surrogates) their escapes, so no stream refuses it."""
    text = " ".join(text.split()).encode("utf-8", "backslashreplace").decode("utf-8")
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _quiet_stdout() -> None:
    """After a closed pipe: point stdout at /dev/null so the final flush cannot fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):
        pass


def option_flags(command: argparse.ArgumentParser) -> dict[str, str]:
    """Parameter name → the flag that sets it (``auto_degree`` → ``--auto-degree``): a library
    error naming a parameter is shown naming the flag the user typed."""
    flags = {}
    for action in command._actions:  # argparse lists a parser's options only here
        if action.option_strings:
            flags[action.dest] = _option_label("/".join(action.option_strings))
    return flags


def options_after_files(parser: argparse.ArgumentParser, argv: list[str]) -> list[str]:
    """``mgpipe convert -- A.asf -dash.amc -o out.h5``: after ``--`` everything is a file name
    for argparse, so the options that follow the files would be taken as files too. Here a
    token after ``--`` that is exactly one of the command's options (``-o``, ``--fps``, …) starts
    the options again; a file named like an option is still given as ``./-o``."""
    if "--" not in argv or not argv or argv[0].startswith("-"):
        return argv
    command = getattr(parser, "commands", {}).get(argv[0])
    if command is None:
        return argv
    # argparse lists a parser's options only in its (underscored) _actions
    known = {o for a in command._actions for o in a.option_strings}
    cut = argv.index("--")
    tail = argv[cut + 1 :]
    k = next((i for i, t in enumerate(tail) if t.split("=", 1)[0] in known), len(tail))
    return argv[:cut] + tail[k:] + ["--"] + tail[:k]


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(argv[0] if argv else None)
    try:
        args = parser.parse_args(options_after_files(parser, argv))
    except UsageError as err:
        print(f"ERROR {_one_line(str(err))}", file=sys.stderr)
        return 2
    command = f"mgpipe {args.command}"
    try:
        io = getattr(args, "io", None)
        if io is not None:
            inputs, outputs, folders = io(args)
            check_outputs(inputs, outputs, folders)
        import numpy as np

        # floating-point warnings would be extra stderr lines; values are checked at the edges
        with np.errstate(all="ignore"):
            status = int(args.func(args) or 0)
        sys.stdout.flush()  # a closed pipe shows here, where it is handled, not at exit
        return status
    except InputError as err:
        err = err.as_option(option_flags(parser.commands[args.command]))
        print(f"ERROR {_one_line(str(err))}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        _quiet_stdout()
        return 141  # as if killed by SIGPIPE, the shell's convention; nothing to say
    except KeyboardInterrupt:
        print(f"ERROR {command}: interrupted; no partial output is left", file=sys.stderr)
        return 130
    except MemoryError:
        print(
            f"ERROR {command}: ran out of memory (the input is too large for this machine's "
            "memory or limit)",
            file=sys.stderr,
        )
        return 1
    except Exception as err:
        if os.environ.get(DEBUG_ENV) == "1":
            raise
        print(
            f"ERROR {command}: unexpected {type(err).__name__}: {_one_line(str(err), 200)} "
            f"(a bug in mgpipe; {DEBUG_ENV}=1 shows the traceback)",
            file=sys.stderr,
        )
        return 1


if __name__ == "__main__":
    sys.exit(main())
