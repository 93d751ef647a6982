"""The workflow's datasets: every name is known from the config at once, but a dataset's files are
looked up and checked only when a requested target needs them, so one broken dataset blocks only
its own targets. Relative paths resolve against the working directory, as Snakemake's do.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Container, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..core.errors import InputError
from ..io.amc import amc_first_frame_bones
from ..io.asf import parse_asf
from ..io.fetch import amc_name, asf_name, subject_id
from ..io.textinput import file_sha256
from .datafiles import clip_names, expand, fail, skeletons_in

CMU_DIR = "resources/cmu"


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
    # BVH datasets (``{bvh: …}``): clips are BVH files on one hierarchy; ``asf`` is then the
    # first clip's HDF5, which holds the rig (what ``mgpipe metrics --asf`` reads).
    kind: str = "amc"
    feet: tuple[str, str] | None = None
    meters_per_unit: float | None = None
    fps_given: bool = True

    def convert_inputs(self, clip: str) -> dict[str, object]:
        """``files``: the clip's ASF and AMC (the ASF it was recorded on), or its BVH; for a
        retargeted clip also the dataset's skeleton it plays on."""
        if self.kind == "bvh":
            return {"files": [self.clips[clip]]}
        out: dict[str, object] = {"files": [self.recorded_on.get(clip, self.asf), self.clips[clip]]}
        if clip in self.recorded_on:
            out["skeleton"] = self.asf
        return out

    def convert_options(self, clip: str) -> dict[str, object]:
        """``mgpipe convert``'s options for the clip (None: left out)."""
        if self.kind == "bvh":
            return {
                "fps": self.fps if self.fps_given else None,
                "name": clip,
                "feet": ",".join(self.feet) if self.feet else None,
                "meters_per_unit": self.meters_per_unit,
            }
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


def _check_clips(name: str, asf: str, amcs: list[str]) -> dict[str, str]:
    """Clip name → AMC, refusing names Snakemake cannot carry and clips of another skeleton."""
    try:
        skel = parse_asf(asf)
    except InputError as err:
        raise fail(name, f"the skeleton does not parse: {err}") from None
    clips = clip_names(name, amcs)
    asf_sha = file_sha256(asf)
    known = set(skel.bones) | {"root"}
    for amc in amcs:
        beside = skeletons_in(str(Path(amc).parent))
        if beside and asf_sha not in beside.values():
            raise fail(
                name,
                f"mixed skeletons: {amc} sits beside {', '.join(beside)}, not the dataset's "
                f"skeleton {asf}; make one dataset per skeleton",
            )
        try:
            unknown = [b for b in amc_first_frame_bones(amc) if b not in known]
        except (InputError, OSError) as err:
            raise fail(name, f"unreadable clip {amc}: {err}") from None
        if unknown:
            raise fail(
                name,
                f"mixed skeletons: {amc} moves bones that {asf} does not define "
                f"({', '.join(unknown[:5])}); make one dataset per skeleton",
            )
    return clips


def _one_asf(name: str, pattern: str, key: str = "asf") -> str:
    asfs = expand(pattern, "asf")
    if not asfs:
        raise fail(name, f"missing .asf: {pattern} matches no file (relative to {Path.cwd()})")
    if len(asfs) > 1:
        raise fail(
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
            raise fail(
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


def _bvh(name: str, spec: Mapping[str, Any]) -> Dataset:
    """``{bvh: [PATH or GLOB, …]}``: BVH clips on one hierarchy, at their own Frame Time (or the
    dataset's ``fps``); the feet and unit are the spec's, or guessed from the first file (said on
    stderr: the guess is a decision the user should see)."""
    from ..io.bvh import read_bvh_header
    from ..io.bvhrig import bvh_fps, hierarchy_lines, rig_skeleton

    patterns = spec["bvh"] if isinstance(spec["bvh"], list) else [spec["bvh"]]
    files: list[str] = []
    for pattern in patterns:
        found = expand(pattern, "bvh")
        if not found:
            raise fail(
                name,
                f"no files: bvh {pattern} matches no file (relative to {Path.cwd()}; "
                "extension case is ignored)",
            )
        files += [p for p in found if p not in files]
    clips = clip_names(name, files)
    first = None
    rates: dict[float, str] = {}
    for path in files:
        try:
            head = read_bvh_header(path)
        except InputError as err:
            raise fail(name, f"unreadable clip {path}: {err}") from None
        if first is None:
            first, lines = head, hierarchy_lines(head)
        elif hierarchy_lines(head) != lines:
            raise fail(
                name,
                f"mixed skeletons: the HIERARCHY of {path} differs from that of {first.path}; "
                "make one dataset per hierarchy",
            )
        rates.setdefault(bvh_fps(head.frame_time, head.frame_time_text), path)
    assert first is not None
    feet = tuple(spec["feet"]) if spec.get("feet") else None
    try:
        _, _, choice = rig_skeleton(first, spec.get("meters_per_unit"), feet)  # type: ignore[arg-type]
    except InputError as err:
        raise fail(name, f"{err}") from None
    if choice.feet_guessed or choice.unit_guessed:
        said = []
        if choice.feet_guessed:
            found = ", ".join(choice.feet) if choice.feet else "none found (no foot contacts)"
            said.append(f"feet {found} (guessed from the joint names; set feet: [LEFT, RIGHT])")
        if choice.unit_guessed:
            said.append(
                f"unit {0.0254 / float(choice.unit):g} m ({choice.unit_name}, guessed from the "
                "rest pose's height; set meters_per_unit)"
            )
        print(f"dataset '{name}': " + "; ".join(said), file=sys.stderr)
    if "fps" in spec:
        fps, given = float(spec["fps"]), True
    elif len(rates) == 1:
        fps, given = next(iter(rates)), False
    else:
        shown = ", ".join(f"{r:g} ({Path(p).name})" for r, p in rates.items())
        raise fail(name, f"clips of different frame rates {shown}: give fps (or split it)")
    return Dataset(
        name,
        f"results/{name}/clips/{next(iter(clips))}.h5",
        clips,
        fps,
        kind="bvh",
        feet=choice.feet,
        meters_per_unit=spec.get("meters_per_unit"),
        fps_given=given,
    )


def _target(name: str, path: str) -> tuple[str, Any]:
    """The pool's skeleton: (path, parsed)."""
    asf = _one_asf(name, path, "skeleton")
    try:
        return asf, parse_asf(asf)
    except InputError as err:
        raise fail(name, f"the skeleton does not parse: {err}") from None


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
    clips = clip_names(name, _amc_files(name, spec))
    recorded: dict[str, str] = {}
    for clip, amc in clips.items():
        beside = expand(str(Path(amc).parent / "*.asf"), "asf")
        if len(beside) != 1:
            raise fail(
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
            raise fail(name, f"clips on {own} do not fit {asf}: {why}")
    return Dataset(name, asf, clips, float(spec.get("fps", fps)), recorded_on=recorded)


def _cmu(name: str, spec: Mapping[str, Any], fps: float) -> Dataset:
    subject = subject_id(spec["cmu"]["subject"])
    trials = [int(t) for t in spec["cmu"]["trials"]]
    clips = {Path(amc_name(subject, t)).stem: f"{CMU_DIR}/{amc_name(subject, t)}" for t in trials}
    if len(clips) != len(trials):
        raise fail(name, f"a trial is listed twice in {trials}")
    return Dataset(name, f"{CMU_DIR}/{asf_name(subject)}", clips, float(spec.get("fps", fps)))


def _folder(name: str, folder: Path, fps: float) -> Dataset:
    asfs = expand(str(folder / "*.asf"), "asf")
    amcs = expand(str(folder / "*.amc"), "amc")
    if not asfs:
        raise fail(name, f"missing .asf: {folder} holds {len(amcs)} .amc files but no skeleton")
    if len(asfs) > 1:
        raise fail(
            name,
            f"mixed skeletons: {folder} holds {len(asfs)} .asf files ({', '.join(asfs)}); "
            "a dataset has one skeleton",
        )
    if not amcs:
        raise fail(name, f"no files: {folder} holds a skeleton but no .amc clips")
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

    @property
    def bvh_names(self) -> set[str]:
        """The BVH datasets (known from the config alone: nothing is read)."""
        return {n for n, s in self._specs.items() if not isinstance(s, Path) and "bvh" in s}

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
                elif "bvh" in spec:
                    self._resolved[name] = _bvh(name, spec)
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
                raise fail(name, f"pools dataset '{member}', which is not defined")
            if not isinstance(other, Path) and "datasets" in other:
                raise fail(name, f"pools dataset '{member}', itself a pool: name its datasets")
            if not isinstance(other, Path) and "bvh" in other:
                raise fail(name, f"pools dataset '{member}', a BVH dataset (pools retarget ASFs)")
            found = self._resolve(member)
            if isinstance(found, InputError):
                if not lenient:
                    raise fail(name, f"pools dataset '{member}', which is broken: {found}")
                excluded[member] = str(found)
                continue
            members[member] = found
        if not members:
            raise fail(name, "pools no usable dataset")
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
                    raise fail(name, f"dataset '{member}' does not fit {asf}: {why}")
                excluded[member] = why
                continue
            for clip, amc in d.clips.items():
                if clip in clips:
                    raise fail(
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
            raise fail(name, f"no dataset fits {asf}")
        if "fps" in spec:
            rate = float(spec["fps"])
        elif len(fps) == 1:
            rate = fps.pop()
        else:
            raise fail(name, f"pools datasets of different frame rates {sorted(fps)}: give fps")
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
