"""convert, export, info: between ASF/AMC files and the HDF5 clip store."""

from __future__ import annotations

import argparse
from pathlib import Path

from ...io.amc import write_amc
from ...io.store import convert, read_clip
from ..options import positive


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "convert",
        help="one ASF/AMC clip → HDF5",
        description="Read a clip (its skeleton and motion), compute its joint positions once and "
        "store everything the later stages need in one HDF5 file. A motion that does not fit "
        "the skeleton (another skeleton's AMC: dof counts, value ranges, feet under or over the "
        "ground) is refused, naming the measure.",
    )
    parser.add_argument("asf", help="skeleton (.asf)")
    parser.add_argument("amc", help="motion (.amc)")
    parser.add_argument("-o", "--output", required=True, help="clip HDF5 to write")
    parser.add_argument(
        "--fps",
        type=positive,
        default=120.0,
        help="frame rate, finite and > 0 (AMC files do not say; CMU is 120)",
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
    parser.set_defaults(
        func=_convert,
        io=lambda a: ([a.asf, a.amc] + ([a.retarget] if a.retarget else []), {"-o": a.output}, ()),
    )

    parser = sub.add_parser(
        "export",
        help="clip HDF5 → AMC (value-exact round trip) or BVH",
        description="Write a clip back as AMC (the source AMC's values, each number the same "
        "float, though not always spelt the same: 1e-014 becomes 1e-14) or as BVH.",
    )
    parser.add_argument("clip", help="clip HDF5 (from 'mgpipe convert')")
    parser.add_argument(
        "-o", "--output", required=True, help="the AMC or BVH file to write (.amc or .bvh)"
    )
    parser.add_argument(
        "--format",
        choices=["amc", "bvh"],
        help="default: from the output's extension (.bvh → bvh, else amc)",
    )
    parser.set_defaults(func=_export, io=lambda a: ([a.clip], {"-o": a.output}, ()))


def _convert(args: argparse.Namespace) -> int:
    convert(
        args.asf,
        args.amc,
        args.output,
        fps=args.fps,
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


def _export(args: argparse.Namespace) -> int:
    fmt = args.format or ("bvh" if Path(args.output).suffix.lower() == ".bvh" else "amc")
    clip = read_clip(args.clip)
    if fmt == "amc":
        write_amc(args.output, clip.motion)
    else:
        from ...io.bvh import write_bvh  # the BVH writer lives with the reader

        write_bvh(
            args.output, clip.skeleton, clip.root_translation, clip.local_rotations, fps=clip.fps
        )
    return 0
