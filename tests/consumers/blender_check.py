# Run by blender.sh inside Blender (blender -b --python blender_check.py -- GLB FPS OUT.json):
# imports a glb mien wrote and reports what a Blender user gets: the mesh, its shape keys,
# the action's curves, the value of every shape key at every frame, and the materials.
import json
import sys

import numpy
# Debian's Blender 3.4 glTF importer still uses numpy.bool, removed in numpy 1.24 (Debian 12).
if not hasattr(numpy, "bool"):
    numpy.bool = bool

import bpy

glb, fps, out = sys.argv[sys.argv.index("--") + 1:]
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
scene.render.fps = int(fps)  # the importer turns seconds into frames at the scene's rate
bpy.ops.import_scene.gltf(filepath=glb)
meshes = [o for o in bpy.data.objects if o.type == "MESH"]
report = {"meshes": [o.name for o in meshes]}
o = meshes[0]
keys = o.data.shape_keys
report["vertices"] = len(o.data.vertices)
# The materials as Blender's Solid view shows them (the importer sets the viewport colour from
# baseColorFactor) and how many polygons each has.
polys = {}
for p in o.data.polygons:
    polys[p.material_index] = polys.get(p.material_index, 0) + 1
report["materials"] = {m.name: {"viewport": list(m.diffuse_color), "polygons": polys.get(i, 0)}
                       for i, m in enumerate(o.data.materials) if m}
report["shape_keys"] = [k.name for k in keys.key_blocks] if keys else []
ad = keys.animation_data if keys else None
action = ad.action if ad else None
report["action"] = action.name if action else None
report["curves"] = sorted(f.data_path for f in action.fcurves) if action else []
if action:
    first, last = action.frame_range
    report["frame_range"] = [first, last]
    values = {}
    for f in range(int(first), int(last) + 1):
        scene.frame_set(f)  # what the viewport and a render use at that frame
        values[f] = {k.name: k.value for k in keys.key_blocks if k.name != "Basis"}
    report["values"] = values
else:
    report["values"] = {0: {k.name: k.value for k in keys.key_blocks if k.name != "Basis"}} if keys else {}
json.dump(report, open(out, "w"))
