# The Blender picture in docs/EXPORT.md (not a test: ctest runs tests/consumers/*.sh only).
# blender -b --factory-startup --python blender_shot.py -- GLB FPS FRAME OUT.png (under xvfb-run for
# Workbench's OpenGL): imports a glb mien wrote, sets the frame and renders the face from the front.
import math
import sys
import numpy
if not hasattr(numpy, "bool"):
    numpy.bool = bool
import bpy
import mathutils
glb, fps, frame, out = sys.argv[sys.argv.index("--") + 1:]
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
scene.render.fps = int(fps)
bpy.ops.import_scene.gltf(filepath=glb)
o = [x for x in bpy.data.objects if x.type == "MESH"][0]
scene.frame_set(int(frame))
# A camera in front of the face (glTF +z is Blender's -y after the importer's axis change).
bb = [o.matrix_world @ mathutils.Vector(c) for c in o.bound_box]
cx = sum(v.x for v in bb) / 8; cy = sum(v.y for v in bb) / 8; cz = sum(v.z for v in bb) / 8
zmax = max(v.z for v in bb); zmin = min(v.z for v in bb)
cam = bpy.data.objects.new("cam", bpy.data.cameras.new("cam"))
scene.collection.objects.link(cam)
cam.location = (cx, cy - 0.6, cz + 0.12 * (zmax - zmin))
cam.rotation_euler = (math.radians(90), 0, 0)
cam.data.lens = 50
scene.camera = cam
scene.render.engine = "BLENDER_WORKBENCH"
world = bpy.data.worlds.new("bg")
world.color = (0.18, 0.19, 0.21)
scene.world = world
scene.display.shading.light = "STUDIO"
scene.display.shading.color_type = "MATERIAL"
scene.render.resolution_x = 480; scene.render.resolution_y = 480
scene.render.filepath = out
bpy.ops.render.render(write_still=True)
print("MIEN_SHOT", out, "shape keys", len(o.data.shape_keys.key_blocks), "jawOpen", o.data.shape_keys.key_blocks["jawOpen"].value)
