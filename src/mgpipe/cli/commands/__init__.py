"""Subcommands of ``mgpipe``; every module here defines ``register(subparsers)``.

``MODULES`` is the order ``mgpipe --help`` lists them in: the pipeline's (tests/test_cli_help.py
checks that it names every module).
"""

MODULES = ("fetch", "clip", "segment", "motiongraph", "synthesize", "render", "viewer", "info")
