# Blender (headless): a head-sized ellipsoid with a nose, 52 ARKit shape keys and an eyeball
# object, exported as FBX and glTF binary: a character "from another tool" for tests/cli/character.sh.
# Usage: blender -b --factory-startup --python make_arkit_head.py -- OUT_DIR
import sys, math
import bpy

out = sys.argv[sys.argv.index("--") + 1]
bpy.ops.wm.read_factory_settings(use_empty=True)
# Metres, Z up, facing −Y (Blender's front): 16 cm wide, 23 tall, 20 deep.
bpy.ops.mesh.primitive_uv_sphere_add(segments=32, ring_count=16, radius=1.0, location=(0, 0, 1.6))
head = bpy.context.active_object
head.name = "Head"
head.scale = (0.08, 0.10, 0.115)
bpy.ops.object.transform_apply(location=False, rotation=False, scale=True)
head.data.materials.append(bpy.data.materials.new("Skin"))
basis = head.shape_key_add(name="Basis")
names = ["eyeBlinkLeft", "eyeLookDownLeft", "eyeLookInLeft", "eyeLookOutLeft", "eyeLookUpLeft", "eyeSquintLeft",
         "eyeWideLeft", "eyeBlinkRight", "eyeLookDownRight", "eyeLookInRight", "eyeLookOutRight", "eyeLookUpRight",
         "eyeSquintRight", "eyeWideRight", "jawForward", "jawLeft", "jawRight", "jawOpen", "mouthClose",
         "mouthFunnel", "mouthPucker", "mouthLeft", "mouthRight", "mouthSmileLeft", "mouthSmileRight",
         "mouthFrownLeft", "mouthFrownRight", "mouthDimpleLeft", "mouthDimpleRight", "mouthStretchLeft",
         "mouthStretchRight", "mouthRollLower", "mouthRollUpper", "mouthShrugLower", "mouthShrugUpper",
         "mouthPressLeft", "mouthPressRight", "mouthLowerDownLeft", "mouthLowerDownRight", "mouthUpperUpLeft",
         "mouthUpperUpRight", "browDownLeft", "browDownRight", "browInnerUp", "browOuterUpLeft",
         "browOuterUpRight", "cheekPuff", "cheekSquintLeft", "cheekSquintRight", "noseSneerLeft",
         "noseSneerRight", "tongueOut"]
for i, n in enumerate(names):
    k = head.shape_key_add(name=n, from_mix=False)
    for v, p in zip(k.data, basis.data):
        c = p.co
        if n == "jawOpen":  # the front lower half drops, the chin by 2 cm (object coordinates)
            if c.z < 0 and c.y < 0:
                v.co = (c.x, c.y, c.z - 0.02 * (-c.z) / 0.115)
        else:  # a small distinct bump per shape on the front
            if c.y < -0.05:
                v.co = (c.x, c.y - 0.002 * math.sin(3 * c.x * 100 + i), c.z)
# An eyeball, a separate object.
bpy.ops.mesh.primitive_uv_sphere_add(segments=12, ring_count=8, radius=0.012, location=(0.03, -0.085, 1.63))
eye = bpy.context.active_object
eye.name = "Eyeball_L"
bpy.ops.object.select_all(action="SELECT")
bpy.ops.export_scene.fbx(filepath=out + "/head.fbx", use_selection=False, object_types={"MESH"})
bpy.ops.export_scene.gltf(filepath=out + "/head.glb", export_format="GLB", export_morph=True)
print("made", out)
