"""Run by Blender's Python (``bpy``): import a GLB with Blender's glTF importer and print the
world positions of its armature's bone heads at given times, as one JSON line.

``python tests/blender_pose.py CLIP.glb '[{"i": 0, "t": 0.0}, ...]'`` prints
``RESULT{"frame index": {"bone": [x, y, z], ...}, ...}`` in Blender's Z-up world."""

import json
import math
import sys

import bpy

path, samples = sys.argv[1], json.loads(sys.argv[2])
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=path)
armature = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
scene = bpy.context.scene
out = {}
for s in samples:
    at = s["t"] * scene.render.fps  # the importer keys time t at frame t * fps
    scene.frame_set(int(math.floor(at)), subframe=at - math.floor(at))
    out[str(s["i"])] = {b.name: list(armature.matrix_world @ b.head) for b in armature.pose.bones}
print("RESULT" + json.dumps(out))
