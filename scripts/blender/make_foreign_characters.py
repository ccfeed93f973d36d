# Blender (headless): the ICT neutral head and the MakeHuman body as other tools bring them (docs/CHARACTERS.md,
# "Files from other tools"). Usage: blender -b --factory-startup --python make_foreign_characters.py -- DIR
# with DIR/ict.obj (+ ICTFaceModelMaterial.mtl) and DIR/mh.obj unpacked from data/ beforehand.
import bpy, sys, numpy, bmesh, math
if not hasattr(numpy, "bool"): numpy.bool = bool
out = sys.argv[sys.argv.index("--")+1]
def reset():
    bpy.ops.wm.read_factory_settings(use_empty=True)
def imp(path):
    bpy.ops.wm.obj_import(filepath=path)
    return [o for o in bpy.context.scene.objects if o.type == 'MESH']
def fbx(name, **kw):
    bpy.ops.export_scene.fbx(filepath=f"{out}/{name}.fbx", **kw); print("made", name+".fbx")
def glb(name, **kw):
    bpy.ops.export_scene.gltf(filepath=f"{out}/{name}.glb", export_format='GLB', **kw); print("made", name+".glb")
def apply_all(o, loc=False, rot=True, scale=True):
    bpy.ops.object.select_all(action='DESELECT'); o.select_set(True); bpy.context.view_layer.objects.active = o
    bpy.ops.object.transform_apply(location=loc, rotation=rot, scale=scale)
def ict(scale=None, split=False, extras=False):
    reset(); o = imp(f"{out}/ict.obj")[0]
    if scale is not None:
        o.scale = (scale,)*3; apply_all(o)
    if split:
        bpy.ops.object.select_all(action='DESELECT'); o.select_set(True); bpy.context.view_layer.objects.active = o
        bpy.ops.object.mode_set(mode='EDIT'); bpy.ops.mesh.separate(type='MATERIAL'); bpy.ops.object.mode_set(mode='OBJECT')
        for p in bpy.context.scene.objects:
            if p.type == 'MESH' and p.active_material: p.name = p.active_material.name.replace("M_", "")
    if extras:
        bpy.ops.object.camera_add(location=(0, -1, 0.1)); bpy.ops.object.light_add(type='SUN', location=(1, -1, 1))
    return [p for p in bpy.context.scene.objects if p.type == 'MESH']
# ICT as an animator gets it: OBJ in cm read as m (a 34 m head), separate parts, camera, light
ict(split=True, extras=True); fbx("ict_asis"); glb("ict_asis_yup"); glb("ict_asis_zup", export_yup=False)
# the same, scaled to a real head first (m)
ict(scale=0.01, split=True, extras=True); fbx("ict_parts"); glb("ict_parts_yup"); glb("ict_parts_zup", export_yup=False)
# transforms left unapplied: rotated 20 deg about x and 30 about z, scale 0.01, moved
ms = ict()
o = ms[0]; o.scale = (0.01,)*3; o.rotation_euler = (math.radians(20), 0, math.radians(30)); o.location = (3, 2, 1)
fbx("ict_unapplied"); glb("ict_unapplied")
# mm: a metre head x1000
ms = ict(scale=10.0); fbx("ict_mm"); glb("ict_mm")
# mirrored: x scale -1, applied and left unapplied
ms = ict(scale=0.01); o = ms[0]; o.scale = (-1, 1, 1); fbx("ict_mirror_unapplied"); glb("ict_mirror_unapplied")
apply_all(o); fbx("ict_mirror_applied"); glb("ict_mirror_applied")
# no UVs
ms = ict(scale=0.01); o = ms[0]
while o.data.uv_layers: o.data.uv_layers.remove(o.data.uv_layers[0])
fbx("ict_nouv"); glb("ict_nouv")
# n-gons: dissolve every other edge of the head's quads into n-gons (glTF triangulates; FBX keeps them)
ms = ict(scale=0.01); o = ms[0]
bm = bmesh.new(); bm.from_mesh(o.data)
edges = [e for i, e in enumerate(bm.edges) if i % 7 == 0 and len(e.link_faces) == 2]
bmesh.ops.dissolve_edges(bm, edges=edges); bm.to_mesh(o.data)
print("ngons", sum(1 for p in o.data.polygons if len(p.vertices) > 4), "quads", sum(1 for p in o.data.polygons if len(p.vertices) == 4))
fbx("ict_ngons")
bpy.ops.wm.obj_export(filepath=f"{out}/ict_ngons.obj"); print("made ict_ngons.obj")
# MakeHuman body (dm read as m: 17 m), as is and scaled to m
reset(); o = imp(f"{out}/mh.obj")[0]; fbx("mh_asis"); glb("mh_asis_yup"); glb("mh_asis_zup", export_yup=False)
o.scale = (0.1,)*3; apply_all(o); fbx("mh"); glb("mh_yup"); glb("mh_zup", export_yup=False)
