"""The workflow's config: give ``--config`` strings the schema's types, then validate it with one
line that names the bad key.

Snakemake reads nested ``--config`` values with YAML's base loader, so every scalar in
``--config segment='{length: 60}'`` arrives as a string. Re-reading those strings as YAML is not
enough: it leaves ``1e-3`` a string (YAML 1.1 floats need a dot), turns ``1_000`` into 1000 and a
folder named ``2024`` into a number. So the schema decides: each value the schema rejects *only
for its type* is re-read as the type the schema asks for (a number, a boolean, null, or a string
where Snakemake's own parser made a number). A config file's unquoted ``off`` arrives as false
(YAML 1.1); where the schema wants a word of an enum, it becomes that word again (``off``, not
``all``: ``true`` fits no word and is refused). jsonschema finds those values (``$ref``, ``oneOf``
included); nothing here walks the schema by hand.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import jsonschema
import yaml

from ..core.errors import InputError

WHERE = "config (config.yaml, --configfile or --config)"
_INT = re.compile(r"[+-]?\d+")
_FLOAT = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")
_BOOL = {"true": True, "yes": True, "on": True, "false": False, "no": False, "off": False}
_NULL = {"", "null", "~", "none"}


def load_schema(path: str | Path) -> dict[str, Any]:
    """The config schema (YAML)."""
    return yaml.safe_load(Path(path).read_text(encoding="utf-8"))


def check_yaml_file(path: str | Path) -> None:
    """Raise naming the file and line when ``path`` exists but is not YAML (Snakemake's own
    message names neither)."""
    p = Path(path)
    if not p.is_file():
        return
    try:
        yaml.safe_load(p.read_text(encoding="utf-8"))
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        line = mark.line + 1 if mark is not None else None
        raise InputError(p, line, "expected valid YAML", f"found {err.problem or err}") from None
    except (yaml.YAMLError, UnicodeDecodeError) as err:
        raise InputError(p, None, "expected valid YAML", f"found {err}") from None


#: How the schema's name pattern ends: the end of the string (``$`` also matches before a
#: final newline, so ``"walk\n"`` would pass).
END_OF_STRING = r"(?![\s\S])"


def name_pattern(schema: dict[str, Any]) -> re.Pattern[str]:
    """The schema's dataset/study name pattern (``$defs/name``), compiled."""
    return re.compile(schema["$defs"]["name"]["pattern"])


def name_wildcard(schema: dict[str, Any]) -> str:
    """The name pattern as a wildcard constraint (Snakemake anchors those itself)."""
    pattern = schema["$defs"]["name"]["pattern"]
    if not (pattern.startswith("^") and pattern.endswith(END_OF_STRING)):
        raise AssertionError(f"the schema's name pattern lost its anchors: {pattern}")
    return pattern[1 : -len(END_OF_STRING)]


def _types(value: str | list[str]) -> list[str]:
    return [value] if isinstance(value, str) else list(value)


def _spelled(text: str, kind: str) -> tuple[bool, Any]:
    """(True, value) when ``text`` spells a JSON value of ``kind``; numbers must be finite."""
    s = text.strip()
    if kind in ("integer", "number") and _INT.fullmatch(s):
        return True, int(s)
    if kind == "number" and _FLOAT.fullmatch(s) and math.isfinite(float(s)):
        return True, float(s)
    if kind == "boolean" and s.lower() in _BOOL:
        return True, _BOOL[s.lower()]
    if kind == "null" and s.lower() in _NULL:
        return True, None
    return False, None


def _repairs(err: jsonschema.ValidationError) -> Iterator[tuple[list[Any], Any]]:
    """(path, value) for each value rejected only for its type that can be re-read as it."""
    for sub in err.context or []:
        yield from _repairs(sub)
    value = err.instance
    if err.validator == "enum" and isinstance(value, bool):
        # YAML 1.1 (Snakemake's config files) reads an unquoted `off` as false: the enum's word
        words = [
            w for w in err.validator_value if isinstance(w, str) and _BOOL.get(w.lower()) is value
        ]
        if len(words) == 1:
            yield list(err.absolute_path), words[0]
        return
    if err.validator != "type":
        return
    wanted = _types(err.validator_value)
    if isinstance(value, str):
        for kind in wanted:
            ok, typed = _spelled(value, kind)
            if ok:
                yield list(err.absolute_path), typed
                return
    elif isinstance(value, (int, float)) and not isinstance(value, bool) and "string" in wanted:
        yield list(err.absolute_path), str(value)  # --config datasets_dir=2024 arrives as 2024


def coerce(config: dict[str, Any], schema: dict[str, Any]) -> None:
    """Re-type, in place, the values the schema rejects only for their type (see module doc)."""
    validator = jsonschema.Draft202012Validator(schema)
    for _ in range(64):  # each pass fixes every repairable value it sees; nesting needs a few
        repairs = [r for err in validator.iter_errors(config) for r in _repairs(err)]
        if not repairs:
            return
        for path, value in repairs:
            node = config
            for key in path[:-1]:
                node = node[key]
            node[path[-1]] = value


def _describe(schema: dict[str, Any]) -> str:
    """A schema branch in words, for "X is none of: …"."""
    if "const" in schema:
        return repr(schema["const"])
    if "enum" in schema:
        return "one of " + ", ".join(map(repr, schema["enum"]))
    words = " or ".join(_types(schema.get("type", "any value")))
    for key, sign in (
        ("minimum", ">="),
        ("exclusiveMinimum", ">"),
        ("maximum", "<="),
        ("exclusiveMaximum", "<"),
    ):
        if key in schema:
            words += f" {sign} {schema[key]}"
    return words


def _unknown_keys(err: jsonschema.ValidationError) -> str:
    """ "unknown key 'segmnt'; did you mean 'segment'?" with the keys the schema knows there."""
    known = list(err.schema.get("properties", {}))
    unknown = [k for k in err.instance if k not in known]
    if not unknown or not known:
        return err.message
    key = str(unknown[0])
    close = difflib.get_close_matches(key, known, n=1, cutoff=0.75)
    hint = f"; did you mean '{close[0]}'?" if close else ""
    return f"unknown key {key!r}{hint} (known here: {', '.join(known)})"


def check_config(config: dict[str, Any], schema: dict[str, Any]) -> None:
    """Coerce ``config`` in place, then raise one InputError naming the first bad key.

    Snakemake's ``validate`` (run next, for the defaults) would report the same problem as a page
    of schema; this says which key, what value and what was expected.
    """
    coerce(config, schema)
    errors = list(jsonschema.Draft202012Validator(schema).iter_errors(config))
    if not errors:
        return
    err = jsonschema.exceptions.best_match(errors)
    if err.validator == "oneOf" and not isinstance(err.instance, (dict, list)):
        msg = f"{err.instance!r} is none of: " + "; ".join(map(_describe, err.validator_value))
    else:
        while err.context:  # a dict that fits no branch: the branch that got furthest
            err = jsonschema.exceptions.best_match(err.context)
        msg = err.message
        if err.validator == "additionalProperties" and isinstance(err.instance, dict):
            msg = _unknown_keys(err)
        elif err.validator == "pattern" and err.validator_value == schema["$defs"]["name"].get(
            "pattern"
        ):
            msg = (
                f"{err.instance!r} is not a usable name: expected letters, digits and _ . + - "
                "(the first a letter or digit) and nothing else (no space or line break)"
            )
        if (
            err.validator == "type"
            and isinstance(err.instance, str)
            and {"object", "array"} & set(_types(err.validator_value))
        ):
            msg += " (a --config value must be YAML, quoted for the shell: segment='{length: 60}')"
    key = ".".join(str(p) for p in err.absolute_path) or "(top level)"
    raise InputError(WHERE, None, f"{key}: {msg}")
