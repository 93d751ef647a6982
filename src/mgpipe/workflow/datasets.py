"""The workflow's datasets: every name is known from the config at once, but a dataset's files are
looked up and checked only when a requested target needs them, so one broken dataset blocks only
its own targets. Relative paths resolve against the working directory, as Snakemake's do.
"""

from __future__ import annotations

import functools
import glob
import re
from collections.abc import Container, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..core.errors import InputError
from ..io.amc import amc_first_frame_bones
from ..io.asf import parse_asf
from ..io.fetch import amc_name, asf_name, subject_id
from ..io.textinput import file_sha256

CMU_DIR = "resources/cmu"
#: Characters a clip name (the AMC's stem) may not hold: Snakemake reads braces as wildcards.
UNSAFE_CLIP = re.compile(r"[{}]")


@dataclass(frozen=True)
class Dataset:
    """A resolved dataset: its skeleton and clips, in dataset order."""

    name: str
    asf: str  # the skeleton's path (for CMU datasets: where the fetch puts it)
    clips: dict[str, str]  # clip name (AMC stem) → AMC path
    fps: float
    # Pooled datasets (docs/formats.md, "Retargeted clips"): clip → the ASF it was recorded on,
    # for clips played on ``asf`` by retargeting; clip → subject where the dataset names it;
    # the datasets_dir pool: subfolder → why it was left out.
    recorded_on: dict[str, str] = field(default_factory=dict)
    subjects: dict[str, str] = field(default_factory=dict)
    excluded: dict[str, str] = field(default_factory=dict)

    def convert_inputs(self, clip: str) -> dict[str, str]:
        """The clip's AMC and the ASF it was recorded on; for a retargeted clip also the
        dataset's skeleton it plays on."""
        out = {"asf": self.recorded_on.get(clip, self.asf), "amc": self.clips[clip]}
        if clip in self.recorded_on:
            out["skeleton"] = self.asf
        return out

    def convert_options(self, clip: str) -> dict[str, object]:
        """``mgpipe convert``'s options for the clip (None: left out)."""
        return {
            "fps": self.fps,
            "name": clip,
            "retarget": self.asf if clip in self.recorded_on else None,
            "subject": self.subjects.get(clip),
        }

    @property
    def pool_note(self) -> str:
        """What the datasets_dir pool left out, for the segment log ("" for other datasets)."""
        return "; ".join(f"pool left out {k}: {v}" for k, v in self.excluded.items())


def _fail(name: str, msg: str) -> InputError:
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
def _skeletons_in(folder: str) -> dict[str, str]:
    """sha256 of each .asf in ``folder`` (asked once per folder, not once per clip)."""
    return {p: file_sha256(p) for p in expand(str(Path(folder) / "*.asf"), "asf")}


def _clip_names(name: str, amcs: list[str]) -> dict[str, str]:
    """Clip name → AMC, refusing names Snakemake cannot carry and two clips of one name."""
    clips: dict[str, str] = {}
    for amc in amcs:
        stem = Path(amc).stem
        if UNSAFE_CLIP.search(stem):
            raise _fail(
                name,
                f"clip file {amc}: a clip name (the file's stem) may not contain '{{' or '}}' "
                "(Snakemake reads them as wildcards); rename the file",
            )
        if stem in clips:
            raise _fail(
                name,
                f"two clips named '{stem}': {clips[stem]} and {amc} (clip names are AMC stems)",
            )
        clips[stem] = amc
    return clips


def _check_clips(name: str, asf: str, amcs: list[str]) -> dict[str, str]:
    """Clip name → AMC, refusing names Snakemake cannot carry and clips of another skeleton."""
    try:
        skel = parse_asf(asf)
    except InputError as err:
        raise _fail(name, f"the skeleton does not parse: {err}") from None
    clips = _clip_names(name, amcs)
    asf_sha = file_sha256(asf)
    known = set(skel.bones) | {"root"}
    for amc in amcs:
        beside = _skeletons_in(str(Path(amc).parent))
        if beside and asf_sha not in beside.values():
            raise _fail(
                name,
                f"mixed skeletons: {amc} sits beside {', '.join(beside)}, not the dataset's "
                f"skeleton {asf}; make one dataset per skeleton",
            )
        try:
            unknown = [b for b in amc_first_frame_bones(amc) if b not in known]
        except (InputError, OSError) as err:
            raise _fail(name, f"unreadable clip {amc}: {err}") from None
        if unknown:
            raise _fail(
                name,
                f"mixed skeletons: {amc} moves bones that {asf} does not define "
                f"({', '.join(unknown[:5])}); make one dataset per skeleton",
            )
    return clips


def _one_asf(name: str, pattern: str, key: str = "asf") -> str:
    asfs = expand(pattern, "asf")
    if not asfs:
        raise _fail(name, f"missing .asf: {pattern} matches no file (relative to {Path.cwd()})")
    if len(asfs) > 1:
        raise _fail(
            name,
            f"mixed skeletons: {key} {pattern} matches {len(asfs)} files ({', '.join(asfs)}); "
            "a dataset has one skeleton",
        )
    return asfs[0]


def _amc_files(name: str, spec: Mapping[str, Any]) -> list[str]:
    patterns = spec["amc"] if isinstance(spec["amc"], list) else [spec["amc"]]
    amcs: list[str] = []
    for pattern in patterns:
        found = expand(pattern, "amc")
        if not found:
            raise _fail(
                name,
                f"no files: amc {pattern} matches no file (relative to {Path.cwd()}; "
                "extension case is ignored)",
            )
        amcs += [p for p in found if p not in amcs]
    return amcs


def _local(name: str, spec: Mapping[str, Any], fps: float) -> Dataset:
    asf = _one_asf(name, spec["asf"])
    amcs = _amc_files(name, spec)
    return Dataset(name, asf, _check_clips(name, asf, amcs), float(spec.get("fps", fps)))


def _target(name: str, path: str) -> tuple[str, Any]:
    """The pool's skeleton: (path, parsed)."""
    asf = _one_asf(name, path, "skeleton")
    try:
        return asf, parse_asf(asf)
    except InputError as err:
        raise _fail(name, f"the skeleton does not parse: {err}") from None


def _misfit(asf: str, target: Any) -> str | None:
    """Why clips recorded on ``asf`` cannot play on ``target`` (None: they fit, or ``asf`` is not
    there yet — a CMU skeleton still to fetch; its convert job then refuses it)."""
    if not Path(asf).is_file():
        return None
    from ..motion.retarget import (
        plan_retarget,  # scipy: only for pools (0.2 s of every plan otherwise)
    )

    try:
        plan_retarget(parse_asf(asf), target)
    except InputError as err:
        return str(err)
    return None


def _onto(name: str, spec: Mapping[str, Any], fps: float) -> Dataset:
    """``{skeleton, amc}``: clips recorded on the one .asf beside each, played on ``skeleton``."""
    asf, target = _target(name, spec["skeleton"])
    clips = _clip_names(name, _amc_files(name, spec))
    recorded: dict[str, str] = {}
    for clip, amc in clips.items():
        beside = expand(str(Path(amc).parent / "*.asf"), "asf")
        if len(beside) != 1:
            raise _fail(
                name,
                f"clip {amc}: expected the one .asf it was recorded on beside it, found "
                f"{len(beside)}{' (' + ', '.join(beside) + ')' if beside else ''}",
            )
        _check_clips(name, beside[0], [amc])
        if beside[0] != asf:
            recorded[clip] = beside[0]
    for own in dict.fromkeys(recorded.values()):
        why = _misfit(own, target)
        if why:
            raise _fail(name, f"clips on {own} do not fit {asf}: {why}")
    return Dataset(name, asf, clips, float(spec.get("fps", fps)), recorded_on=recorded)


def _cmu(name: str, spec: Mapping[str, Any], fps: float) -> Dataset:
    subject = subject_id(spec["cmu"]["subject"])
    trials = [int(t) for t in spec["cmu"]["trials"]]
    clips = {Path(amc_name(subject, t)).stem: f"{CMU_DIR}/{amc_name(subject, t)}" for t in trials}
    if len(clips) != len(trials):
        raise _fail(name, f"a trial is listed twice in {trials}")
    return Dataset(name, f"{CMU_DIR}/{asf_name(subject)}", clips, float(spec.get("fps", fps)))


def _folder(name: str, folder: Path, fps: float) -> Dataset:
    asfs = expand(str(folder / "*.asf"), "asf")
    amcs = expand(str(folder / "*.amc"), "amc")
    if not asfs:
        raise _fail(name, f"missing .asf: {folder} holds {len(amcs)} .amc files but no skeleton")
    if len(asfs) > 1:
        raise _fail(
            name,
            f"mixed skeletons: {folder} holds {len(asfs)} .asf files ({', '.join(asfs)}); "
            "a dataset has one skeleton",
        )
    if not amcs:
        raise _fail(name, f"no files: {folder} holds a skeleton but no .amc clips")
    return Dataset(name, asfs[0], _check_clips(name, asfs[0], amcs), fps)


def folder_datasets(folder: str, name_re: re.Pattern[str]) -> dict[str, Path]:
    """Subfolder name → path for each subfolder of ``folder`` holding an .asf or .amc file."""
    root = Path(folder)
    if not root.is_dir():
        raise InputError(
            "datasets_dir", None, f"{folder} is not a folder (relative to {Path.cwd()})"
        )
    out = {}
    for sub in sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith(".")):
        if not (expand(str(sub / "*.asf"), "asf") or expand(str(sub / "*.amc"), "amc")):
            continue
        if not name_re.fullmatch(sub.name):
            raise InputError(
                "datasets_dir",
                None,
                f"subfolder '{sub.name}' is not a usable dataset name "
                f"(the pattern {name_re.pattern})",
            )
        out[sub.name] = sub
    if not out:
        raise InputError("datasets_dir", None, f"{folder} has no subfolder holding .asf/.amc files")
    return out


def rule_free_names(
    names: Iterable[str], rule_names: Container[str], kind: str = "dataset"
) -> list[str]:
    """Dataset (or path) names, each also a target rule's: refuse those the workflow's rules
    already use (another rule, a dataset's target)."""
    names = list(names)
    for name in names:
        if name in rule_names:
            raise InputError(f"{kind} '{name}'", None, "the name is a rule's name; rename it")
    return names


class Datasets:
    """Every configured dataset by name; each is resolved (files found and checked) on first use.

    ``batch`` is what the target ``all`` builds: the ``datasets_dir`` subfolders when one is
    given, else every dataset of ``datasets:``.
    """

    def __init__(self, config: Mapping[str, Any], name_re: re.Pattern[str]) -> None:
        self._fps = float(config["fps"])
        self._specs: dict[str, Any] = dict(config["datasets"])
        self.batch = list(self._specs)
        if config.get("datasets_dir"):
            found = folder_datasets(config["datasets_dir"], name_re)
            clash = sorted(set(found) & set(self._specs))
            if clash:
                raise InputError(
                    "datasets_dir",
                    None,
                    f"subfolders {clash} have the names of datasets in datasets:, rename one",
                )
            self._specs.update(found)
            self.batch = list(found)
            pool = config.get("pool") or {}
            if pool.get("enabled"):
                pname = pool.get("name", "pooled")
                if pname in self._specs:
                    raise InputError(
                        "pool", None, f"pool.name '{pname}' is already a dataset's name, rename it"
                    )
                self._specs[pname] = {
                    "skeleton": pool.get("skeleton"),
                    "datasets": list(found),
                    "batch_pool": True,
                }
                self.batch.append(pname)
        if not self.batch:
            raise InputError(
                "datasets", None, "no datasets: give datasets: or --config datasets_dir=FOLDER"
            )
        self._resolved: dict[str, Dataset | InputError] = {}

    @property
    def names(self) -> list[str]:
        return list(self._specs)

    def __contains__(self, name: object) -> bool:
        return name in self._specs

    def _resolve(self, name: str) -> Dataset | InputError:
        if name not in self._resolved:
            spec = self._specs[name]
            try:
                if isinstance(spec, Path):
                    self._resolved[name] = _folder(name, spec, self._fps)
                elif "datasets" in spec:
                    self._resolved[name] = self._pool(name, spec)
                elif "skeleton" in spec:
                    self._resolved[name] = _onto(name, spec, self._fps)
                elif "cmu" in spec:
                    self._resolved[name] = _cmu(name, spec, self._fps)
                else:
                    self._resolved[name] = _local(name, spec, self._fps)
            except InputError as err:
                self._resolved[name] = err
        return self._resolved[name]

    def _pool(self, name: str, spec: Mapping[str, Any]) -> Dataset:
        """``{skeleton, datasets}``: the clips of other datasets played on ``skeleton``. The
        datasets_dir pool (``batch_pool``) leaves out, with the reason, each subfolder that cannot
        be read or does not fit, and defaults to the first readable subfolder's .asf."""
        lenient = bool(spec.get("batch_pool"))
        members: dict[str, Dataset] = {}
        excluded: dict[str, str] = {}
        for member in spec["datasets"]:
            other = self._specs.get(member)
            if other is None or member == name:
                raise _fail(name, f"pools dataset '{member}', which is not defined")
            if not isinstance(other, Path) and "datasets" in other:
                raise _fail(name, f"pools dataset '{member}', itself a pool: name its datasets")
            found = self._resolve(member)
            if isinstance(found, InputError):
                if not lenient:
                    raise _fail(name, f"pools dataset '{member}', which is broken: {found}")
                excluded[member] = str(found)
                continue
            members[member] = found
        if not members:
            raise _fail(name, "pools no usable dataset")
        skeleton = spec.get("skeleton") or next(iter(members.values())).asf
        asf, target = _target(name, skeleton)
        clips: dict[str, str] = {}
        recorded: dict[str, str] = {}
        subjects: dict[str, str] = {}
        fps: set[float] = set()
        for member, d in members.items():
            own = {c: d.recorded_on.get(c, d.asf) for c in d.clips}
            why = next(
                filter(None, (_misfit(a, target) for a in dict.fromkeys(own.values()))), None
            )
            if why:
                if not lenient:
                    raise _fail(name, f"dataset '{member}' does not fit {asf}: {why}")
                excluded[member] = why
                continue
            for clip, amc in d.clips.items():
                if clip in clips:
                    raise _fail(
                        name,
                        f"two clips named '{clip}': {clips[clip]} and {amc} (clip names are AMC "
                        "stems)",
                    )
                clips[clip] = amc
                if own[clip] != asf:
                    recorded[clip] = own[clip]
                subjects[clip] = d.subjects.get(clip, member)
            fps.add(d.fps)
        if not clips:
            raise _fail(name, f"no dataset fits {asf}")
        if "fps" in spec:
            rate = float(spec["fps"])
        elif len(fps) == 1:
            rate = fps.pop()
        else:
            raise _fail(name, f"pools datasets of different frame rates {sorted(fps)}: give fps")
        return Dataset(name, asf, clips, rate, recorded, subjects, excluded)

    def __getitem__(self, name: str) -> Dataset:
        """The resolved dataset, or its InputError (a name not configured is one too)."""
        if name not in self._specs:
            raise InputError(
                f"dataset '{name}'", None, f"not defined (datasets: {', '.join(self.names)})"
            )
        found = self._resolve(name)
        if isinstance(found, InputError):
            raise found
        return found

    def broken(self, names: Iterable[str]) -> dict[str, InputError]:
        """Name → error of each of ``names`` that cannot be resolved."""
        out = {}
        for name in names:
            found = self._resolve(name)
            if isinstance(found, InputError):
                out[name] = found
        return out
