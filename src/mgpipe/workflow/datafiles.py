"""Dataset files from the config's paths and globs: extension case ignored, clip names checked
(the helpers every kind of dataset in ``datasets`` uses)."""

from __future__ import annotations

import functools
import glob
import re
from pathlib import Path

from ..core.errors import InputError
from ..io.textinput import file_sha256

#: Characters a clip name (the AMC's stem) may not hold: Snakemake reads braces as wildcards.
UNSAFE_CLIP = re.compile(r"[{}]")


def fail(name: str, msg: str) -> InputError:
    return InputError(f"dataset '{name}'", None, msg)


def _case_free_ext(pattern: str, ext: str) -> str:
    """``pattern`` with its extension matched in any case (real files: walker.ASF, *.AMC)."""
    p = Path(pattern)
    if p.suffix.lower() != f".{ext}":
        return pattern
    suffix = "." + "".join(f"[{c.lower()}{c.upper()}]" for c in ext)
    stem = p.stem if glob.has_magic(p.name) else glob.escape(p.stem)
    return str(p.with_name(stem + suffix))


def expand(pattern: str, ext: str) -> list[str]:
    """Files matching ``pattern`` whose extension is ``ext`` in any case, sorted."""
    return sorted(
        p
        for p in glob.glob(_case_free_ext(pattern, ext))
        if Path(p).suffix.lower() == f".{ext}" and Path(p).is_file()
    )


@functools.cache
def skeletons_in(folder: str) -> dict[str, str]:
    """sha256 of each .asf in ``folder`` (asked once per folder, not once per clip)."""
    return {p: file_sha256(p) for p in expand(str(Path(folder) / "*.asf"), "asf")}


def clip_names(name: str, amcs: list[str]) -> dict[str, str]:
    """Clip name → AMC, refusing names Snakemake cannot carry and two clips of one name."""
    clips: dict[str, str] = {}
    for amc in amcs:
        stem = Path(amc).stem
        if UNSAFE_CLIP.search(stem):
            raise fail(
                name,
                f"clip file {amc}: a clip name (the file's stem) may not contain '{{' or '}}' "
                "(Snakemake reads them as wildcards); rename the file",
            )
        if stem in clips:
            raise fail(
                name,
                f"two clips named '{stem}': {clips[stem]} and {amc} (clip names are AMC stems)",
            )
        clips[stem] = amc
    return clips
