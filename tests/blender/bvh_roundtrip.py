"""Blender (headless): import a BVH and export it again with Blender's own BVH writer.

blender -b --factory-startup --python bvh_roundtrip.py -- IN.bvh OUT.bvh [IN.bvh OUT.bvh …]
"""

import builtins
import sys

import bpy
from io_anim_bvh import import_bvh


def _open(file, mode="r", *args, **kwargs):
    """Debian's Blender 3.4 importer opens with mode 'rU', which its Python (3.11) no longer has."""
    return builtins.open(file, mode.replace("U", ""), *args, **kwargs)


import_bvh.open = _open

args = sys.argv[sys.argv.index("--") + 1 :]
for src, out in zip(args[::2], args[1::2]):
    bpy.ops.object.select_all(action="SELECT")
    bpy.ops.object.delete()
    bpy.ops.import_anim.bvh(
        filepath=src,
        update_scene_fps=True,
        update_scene_duration=True,
        axis_forward="Y",  # no axis conversion: the scene keeps the file's Y up, as the export
        axis_up="Z",
    )
    arm = bpy.context.selected_objects[0]
    bpy.context.view_layer.objects.active = arm
    start, end = (int(f) for f in arm.animation_data.action.frame_range)
    bpy.ops.export_anim.bvh(filepath=out, frame_start=start, frame_end=end)
