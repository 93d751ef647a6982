"""Subcommands of ``mgpipe``; every module here defines ``register(subparsers)``.

``MODULES`` names the module that registers each subcommand, in the pipeline's order (the order
``mgpipe --help`` lists them in), so that ``mgpipe <command>`` imports that module alone (a stage
starts without the libraries of the others: networkx, ssl, matplotlib); ``mgpipe --help`` imports
them all. ``tests/test_cli_startup.py`` checks the table against what the modules register and
``tests/test_cli_help.py`` its order.
"""

#: subcommand → the module of this package that registers it, in pipeline order
MODULES = {
    "fetch": "fetch",
    "convert": "clip",
    "export": "clip",
    "segment": "segment",
    "distances": "motiongraph",
    "merge-distances": "motiongraph",
    "graph": "motiongraph",
    "synthesize": "synthesize",
    "metrics": "synthesize",
    "render": "render",
    "viewer": "viewer",
    "overview": "viewer",
    "serve": "serve",
    "info": "info",
}
