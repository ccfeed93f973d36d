# Blender (headless): the ICT neutral head as an animator brings it (docs/CHARACTERS.md, "Files from
# other tools"): the OBJ imported (cm read as metres; no `s` lines, so flat-shaded: the exporters
# split every corner), then the object scaled to metres, turned 20° more about x and 30° about z (on
# top of the 90° about x the OBJ importer leaves on it) and moved, none of it applied, and exported
# as glTF binary and FBX; and the same head with its rotation set to (20°, 0, 30°), replacing the
# importer's 90° (it lies face up in the file, tilted): for tests/cli/blender_files.sh.
# Usage: blender -b --factory-startup --python make_turned_ict.py -- DIR   (DIR/ict.obj + its .mtl)
import math, sys
import bpy

out = sys.argv[sys.argv.index("--") + 1]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.wm.obj_import(filepath=f"{out}/ict.obj")
o = [p for p in bpy.context.scene.objects if p.type == 'MESH'][0]
o.scale = (0.01,) * 3
o.rotation_euler[0] += math.radians(20)  # R X 20, R Z 30 in the viewport
o.rotation_euler[2] += math.radians(30)
o.location = (3, 2, 1)
bpy.ops.export_scene.gltf(filepath=f"{out}/ict_turned.glb", export_format='GLB')
print("made ict_turned.glb")
bpy.ops.export_scene.fbx(filepath=f"{out}/ict_turned.fbx")
print("made ict_turned.fbx")
o.rotation_euler = (math.radians(20), 0, math.radians(30))  # typed in, replacing the importer's 90° about x
bpy.ops.export_scene.gltf(filepath=f"{out}/ict_lying.glb", export_format='GLB')
print("made ict_lying.glb")
bpy.ops.export_scene.fbx(filepath=f"{out}/ict_lying.fbx")
print("made ict_lying.fbx")
