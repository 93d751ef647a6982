"""Subcommands of ``mgpipe``; every module here defines ``register(subparsers)``.

``MODULES`` names the module that registers each subcommand, so that ``mgpipe <command>`` imports
that module alone (a stage starts without the libraries of the others: networkx, ssl,
matplotlib); ``mgpipe --help`` imports them all. ``tests/test_cli_startup.py`` checks the table
against what the modules register.
"""

#: subcommand → the module of this package that registers it
MODULES = {
    "convert": "clip",
    "export": "clip",
    "info": "clip",
    "fetch": "fetch",
    "distances": "motiongraph",
    "merge-distances": "motiongraph",
    "graph": "motiongraph",
    "render": "render",
    "segment": "segment",
    "synthesize": "synthesize",
    "metrics": "synthesize",
    "viewer": "viewer",
}
