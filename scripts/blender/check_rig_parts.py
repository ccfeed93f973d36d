# Blender (headless): load rig .glb files and print, per material, how far jawOpen and eyeBlinkLeft move
# its vertices (the face should move, eyes and teeth not). Usage: blender -b --python check_rig_parts.py -- R.glb...
import sys, bpy, numpy
if not hasattr(numpy, "bool"): numpy.bool = bool
for path in sys.argv[sys.argv.index("--")+1:]:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=path)
    ms = [o for o in bpy.context.scene.objects if o.type == "MESH"]
    o = ms[0]; me = o.data; kb = me.shape_keys.key_blocks
    basis = numpy.array([v.co[:] for v in kb[0].data])
    vm = {}
    for p in me.polygons:
        nm = me.materials[p.material_index].name if me.materials else "-"
        for v in p.vertices: vm[v] = nm
    out = []
    for key in ("jawOpen", "eyeBlinkLeft"):
        d = numpy.linalg.norm(numpy.array([v.co[:] for v in kb[key].data]) - basis, axis=1)
        per = {}
        for v, nm in vm.items(): per[nm] = max(per.get(nm, 0), d[v])
        out.append(key + " " + ", ".join("%s %.4f" % (k, per[k]) for k in sorted(per)))
    print("CHK", path.split("/")[-1], "meshes", len(ms), "keys", len(kb) - 1, "uv", len(me.uv_layers), "|", " | ".join(out))
