"""The ``mgpipe`` command: argument parsing and one module per group of subcommands. Imports the
library; nothing imports it."""
