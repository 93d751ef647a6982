"""``python -m mgpipe.workflow check FILE …``: check config files as the workflow would, naming
the file and line of a YAML error and the key of a schema error.

Snakemake reads ``--configfile`` files itself, while it parses its command line and before the
workflow's code runs (``ConfigSettings`` in ``snakemake.settings.types``); a file that is not
YAML stops it there with "Config file is not valid JSON or YAML", naming neither file nor line,
and no hook of the workflow (Snakefile, ``onstart``, profile) runs earlier. This command is the
check the workflow cannot make first.
"""

from __future__ import annotations

import sys
from pathlib import Path

import yaml

from ..core.errors import InputError
from .config import check_config, check_yaml_file, load_schema

SCHEMA = Path(__file__).resolve().parents[3] / "workflow" / "schemas" / "config.schema.yaml"
USAGE = "usage: python -m mgpipe.workflow check CONFIG.yaml [CONFIG.yaml …]"


def check(path: str, schema: dict) -> None:
    """One config file: YAML (file:line), a mapping, then the schema (the key)."""
    check_yaml_file(path)
    if not Path(path).is_file():
        raise InputError(path, None, "expected a config file", "found none")
    data = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    if not isinstance(data, dict):
        raise InputError(
            path, None, "expected keys at the top level", f"found {type(data).__name__}"
        )
    try:
        check_config(data, schema)
    except InputError as err:
        raise InputError(path, None, err.expected) from None  # "key: what is wrong"


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) < 2 or args[0] != "check":
        print(USAGE, file=sys.stderr)
        return 2
    if not SCHEMA.is_file():
        print(f"ERROR {SCHEMA}: expected the workflow's config schema, found none", file=sys.stderr)
        return 2
    schema = load_schema(SCHEMA)
    status = 0
    for path in args[1:]:
        try:
            check(path, schema)
            print(f"{path}: a valid config")
        except InputError as err:
            print(f"ERROR {err}", file=sys.stderr)
            status = 2
    return status


if __name__ == "__main__":
    sys.exit(main())
