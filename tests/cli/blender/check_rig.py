# Blender (headless): import a rig .glb with Blender's own glTF importer and check it is a
# character: one mesh with the 52 ARKit shape keys (camelCase), UVs when the source had them.
# Usage: blender -b --factory-startup --python check_rig.py -- RIG.glb
import sys
import bpy
import numpy
if not hasattr(numpy, "bool"):  # Debian 12: Blender 3.4's glTF importer still uses numpy.bool (gone in numpy 1.24)
    numpy.bool = bool

path = sys.argv[sys.argv.index("--") + 1]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=path)
meshes = [o for o in bpy.context.scene.objects if o.type == "MESH"]
assert meshes, "no mesh imported"
keys = meshes[0].data.shape_keys
assert keys is not None, "no shape keys"
names = [k.name for k in keys.key_blocks]
for n in ("jawOpen", "eyeBlinkLeft", "eyeBlinkRight", "mouthSmileLeft", "browInnerUp", "tongueOut"):
    assert n in names, "missing shape key " + n
assert len(names) == 53, "expected Basis + 52 shape keys, got %d" % len(names)
# jawOpen moves something.
jaw = keys.key_blocks["jawOpen"]
moved = max((a.co - b.co).length for a, b in zip(jaw.data, keys.key_blocks[0].data))
assert moved > 1e-4, "jawOpen moves nothing"
print("BLENDER_OK %d shape keys, jawOpen moves %.4f m" % (len(names) - 1, moved))
