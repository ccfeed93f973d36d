# Blender (headless): does an animated character .glb (mien animate --face RIG.glb) stand where the
# user's own file has the head? Imports the source file (FBX or glTF, with its jawOpen shape key) and
# the animation into one scene and compares the world bounding boxes of their evaluated meshes: at
# rest (the animation's first frame, the source's keys at 0) and at jawOpen = 1 (the animation's
# last frame, the source's jawOpen key at 1), in metres.
# Usage: blender -b --factory-startup --python check_placed.py -- SOURCE.(fbx|glb) ANIM.glb FPS
# Prints "PLACED rest D jaw D drop S" (D: the largest difference of a box corner coordinate, S: how
# far jawOpen lowers the source's box) or "PLACED_ERROR …".
import sys
import bpy
import numpy
if not hasattr(numpy, "bool"):  # Debian 12: Blender 3.4's glTF importer still uses numpy.bool (gone in numpy 1.24)
    numpy.bool = bool

src, anim, fps = sys.argv[sys.argv.index("--") + 1:]
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
scene.render.fps = int(fps)


def imported(path):
    before = set(bpy.data.objects)
    if path.lower().endswith(".fbx"):
        bpy.ops.import_scene.fbx(filepath=path)
    else:
        bpy.ops.import_scene.gltf(filepath=path)
    return [o for o in bpy.data.objects if o not in before and o.type == "MESH"]


def box(objs):
    dg = bpy.context.evaluated_depsgraph_get()
    lo, hi = [float("inf")] * 3, [-float("inf")] * 3
    for o in objs:
        e = o.evaluated_get(dg)
        me = e.to_mesh()
        for v in me.vertices:
            p = e.matrix_world @ v.co
            for i in range(3):
                lo[i], hi[i] = min(lo[i], p[i]), max(hi[i], p[i])
        e.to_mesh_clear()
    return lo + hi


def jaw(objs, value):
    for o in objs:
        keys = o.data.shape_keys
        if keys:
            for k in keys.key_blocks:
                if k.name.lower() == "jawopen":
                    k.value = value


try:
    s = imported(src)
    a = imported(anim)
    assert s and a, "nothing imported"
    action = a[0].data.shape_keys.animation_data.action
    first, last = action.frame_range
    scene.frame_set(int(first))
    jaw(s, 0.0)
    bpy.context.view_layer.update()
    s0, a0 = box(s), box(a)
    jaw(s, 1.0)
    scene.frame_set(int(last))
    bpy.context.view_layer.update()
    s1, a1 = box(s), box(a)
    rest = max(abs(x - y) for x, y in zip(s0, a0))
    moved = max(abs(x - y) for x, y in zip(s1, a1))
    drop = max(abs(x - y) for x, y in zip(s0, s1))
    print("PLACED rest %.6f jaw %.6f drop %.6f source box %s anim box %s" %
          (rest, moved, drop, " ".join("%.4f" % x for x in s0), " ".join("%.4f" % x for x in a0)))
except Exception as e:  # Blender exits 0 whatever the script does: say it
    print("PLACED_ERROR", e)
