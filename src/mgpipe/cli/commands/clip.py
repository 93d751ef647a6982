"""convert, export, info: between ASF/AMC or BVH files and the HDF5 clip store (and glTF out)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ...io.amc import write_amc
from ...io.store import convert, read_clip
from ..options import positive


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "convert",
        help="one ASF/AMC or BVH clip → HDF5",
        description="Read a clip (its skeleton and motion, or one BVH file), compute its joint "
        "positions once and store everything the later stages need in one HDF5 file. A motion "
        "that does not fit the skeleton (another skeleton's AMC: dof counts, value ranges, feet "
        "under or over the ground) is refused, naming the measure.",
    )
    parser.add_argument("asf", metavar="ASF|BVH", help="skeleton (.asf), or a BVH file alone")
    parser.add_argument("amc", nargs="?", default=None, help="motion (.amc) on the ASF")
    parser.add_argument("-o", "--output", required=True, help="clip HDF5 to write")
    parser.add_argument(
        "--fps",
        type=positive,
        default=None,
        help="frame rate, finite and > 0 (default: a BVH's Frame Time; AMC files do not say, "
        "120 as CMU's)",
    )
    parser.add_argument(
        "--name",
        help="clip name (default: the AMC file's stem); write --name=-x for a name starting "
        "with '-', and put '--' before file names that do",
    )
    parser.add_argument(
        "--retarget",
        metavar="TARGET.asf",
        help="play the clip on this skeleton instead (same bones and dofs; root translation "
        "scaled by the leg-length ratio)",
    )
    parser.add_argument(
        "--subject", help="who was recorded (default: the ASF stem's leading digits, or the stem)"
    )
    group = parser.add_argument_group("BVH (docs/formats.md, 'BVH rigs')")
    group.add_argument(
        "--feet",
        type=_feet,
        default=None,
        metavar="LEFT,RIGHT",
        help="the joints at the ankles (default: guessed from the names, and printed)",
    )
    group.add_argument(
        "--meters-per-unit",
        type=positive,
        default=None,
        help="metres per BVH length unit (default: guessed from the rest pose's height, printed)",
    )
    parser.set_defaults(
        func=_convert,
        io=lambda a: (
            [a.asf, *([a.amc] if a.amc else []), *([a.retarget] if a.retarget else [])],
            {"-o": a.output},
            (),
        ),
    )

    parser = sub.add_parser(
        "export",
        help="clip HDF5 (or an AMC motion) → AMC (value-exact round trip), BVH or glTF",
        description="Write a clip back as AMC (the source AMC's values, each number the same "
        "float, though not always spelt the same: 1e-014 becomes 1e-14), as BVH (a BVH rig's on "
        "its own hierarchy) or as binary glTF (.glb); or an AMC motion (a synthesis) on its "
        "skeleton as BVH or glTF.",
    )
    parser.add_argument("clip", help="clip HDF5 (from 'mgpipe convert'), or an AMC motion")
    parser.add_argument(
        "-o", "--output", required=True, help="the file to write (.amc, .bvh or .glb)"
    )
    parser.add_argument(
        "--format",
        choices=["amc", "bvh", "glb"],
        help="default: from the output's extension (.bvh → bvh, .glb → glTF, else amc)",
    )
    parser.add_argument(
        "--skeleton",
        default=None,
        help="for an AMC motion: its skeleton, an .asf or a clip/segments HDF5 (a BVH rig's BVH "
        "is written on its own hierarchy)",
    )
    parser.add_argument(
        "--fps",
        type=positive,
        default=None,
        help="for an AMC motion: its frame rate (default: its '# fps:' comment, else 120)",
    )
    parser.set_defaults(
        func=_export,
        io=lambda a: ([a.clip, *([a.skeleton] if a.skeleton else [])], {"-o": a.output}, ()),
    )


def _feet(text: str) -> tuple[str, str]:
    parts = text.split(",")
    if len(parts) != 2 or not all(parts):
        raise argparse.ArgumentTypeError(f"expected LEFT,RIGHT (two joint names), found {text!r}")
    return parts[0], parts[1]


def _convert(args: argparse.Namespace) -> int:
    from ...core.errors import InputError

    if args.amc is None:
        if Path(args.asf).suffix.lower() != ".bvh":
            raise InputError.of_option(
                "amc", "expected ASF AMC, or one .bvh file", f"found only {args.asf}"
            )
        return _convert_bvh(args)
    if args.feet or args.meters_per_unit:
        flag = "--feet" if args.feet else "--meters-per-unit"
        raise InputError.of_option(flag, "expected it only with a BVH file", "found ASF and AMC")
    convert(
        args.asf,
        args.amc,
        args.output,
        fps=args.fps if args.fps is not None else 120.0,
        name=args.name,
        retarget=args.retarget,
        subject=args.subject,
    )
    import h5py

    with h5py.File(args.output, "r") as h5:  # what was written, said once (convert is quiet)
        n, fps = int(h5.attrs["n_frames"]), float(h5.attrs["fps"])
        joints = int(h5["joint_names"].shape[0])
    print(f"wrote {args.output}: {n} frames ({n / fps:.1f} s at {fps:g} fps), {joints} joints")
    return 0


def _convert_bvh(args: argparse.Namespace) -> int:
    from ...core.errors import InputError
    from ...io.store import convert_bvh

    if args.retarget:
        raise InputError.of_option("--retarget", "expected an ASF/AMC clip", "found a BVH file")
    choice, fps = convert_bvh(
        args.asf,
        args.output,
        fps=args.fps,
        name=args.name,
        subject=args.subject,
        meters_per_unit=args.meters_per_unit,
        feet=args.feet,
    )
    how = "guessed from the names; --feet to choose" if choice.feet_guessed else "given"
    feet = ", ".join(choice.feet) if choice.feet else "none found (no contacts, no cleanup)"
    unit = f"{0.0254 / float(choice.unit):g} m"
    print(f"{args.output}: {fps:g} fps{'' if args.fps else ' (Frame Time)'}")
    print(f"feet: {feet} ({how})")
    print(
        f"unit: {unit}"
        + (
            f" ({choice.unit_name}, guessed from the rest pose's height)"
            if choice.unit_guessed
            else ""
        )
    )
    return 0


def output_format(path: str) -> str:
    """amc, bvh or glb, by the output's extension (.bvh, .glb; anything else: amc)."""
    return {".bvh": "bvh", ".glb": "glb"}.get(Path(path).suffix.lower(), "amc")


def _export(args: argparse.Namespace) -> int:
    from ...core.errors import InputError

    fmt = args.format or output_format(args.output)
    if Path(args.clip).suffix.lower() == ".amc":
        if args.skeleton is None:
            raise InputError.of_option(
                "--skeleton", "expected the skeleton of an AMC motion", "found none"
            )
        return _export_motion(args, fmt)
    if args.skeleton or args.fps:
        flag = "--skeleton" if args.skeleton else "--fps"
        raise InputError.of_option(flag, "expected it only with an AMC motion", "found a clip")
    clip = read_clip(args.clip)
    if fmt == "amc":
        write_amc(args.output, clip.motion)
    else:
        _write_pose(
            args.output, fmt, clip.skeleton, clip.root_translation, clip.local_rotations, clip.fps
        )
    return 0


def _write_pose(out: str, fmt: str, skeleton, root_t, local, fps: float) -> None:
    if fmt == "glb":
        from ...io.gltf import write_glb

        write_glb(out, skeleton, root_t, local, fps)
    else:
        from ...io.bvhrig import write_rig_bvh  # a BVH rig: on its own hierarchy

        write_rig_bvh(out, skeleton, root_t, local, fps)


def _export_motion(args: argparse.Namespace, fmt: str) -> int:
    """An AMC motion (a synthesis) on its skeleton → BVH, glTF, or AMC again."""
    from ...evaluate.skeletons import load_skeleton
    from ...io.amc import amc_fps, parse_amc
    from ...motion.kinematics import motion_to_pose

    skel = load_skeleton(args.skeleton)
    motion = parse_amc(args.clip, skel)
    fps = args.fps or amc_fps(motion.header) or 120.0
    if fmt == "amc":
        write_amc(args.output, motion)
        return 0
    root_t, local = motion_to_pose(skel, motion)
    _write_pose(args.output, fmt, skel, root_t, local, fps)
    return 0
