"""Run inside Blender (``blender -b --python tests/blender/glb_joints.py -- IN.glb OUT.json F…``):
import a .glb with Blender's own glTF importer and write every bone's head in world space
(Blender's Z-up metres) at the given animation frames (0-based, at the file's frame rate)."""

import json
import sys

import bpy
import numpy

# Debian's Blender 3.4 glTF importer uses np.bool, which Debian's NumPy 1.24 removed (README,
# "In Blender"): the alias, in this Blender process only.
if not hasattr(numpy, "bool"):
    numpy.bool = bool

args = sys.argv[sys.argv.index("--") + 1 :]
glb, out, frames = args[0], args[1], [int(f) for f in args[2:]]
bpy.ops.wm.read_factory_settings(use_empty=True)
fps = 120
bpy.context.scene.render.fps = fps  # keys at whole frames: one per source frame
bpy.ops.import_scene.gltf(filepath=glb)
arm = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
action = arm.animation_data.action
start = action.frame_range[0]
result = {
    "frame_range": list(action.frame_range),
    "fps": bpy.context.scene.render.fps,
    "frames": {},
}
for f in frames:
    bpy.context.scene.frame_set(int(start) + f)
    result["frames"][str(f)] = {pb.name: list(arm.matrix_world @ pb.head) for pb in arm.pose.bones}
with open(out, "w") as fh:
    json.dump(result, fh)
