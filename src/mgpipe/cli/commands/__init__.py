"""Subcommands of ``mgpipe``; every module here defines ``register(subparsers)``."""
