# Renders building models over their source surface with Blender Cycles, headless, from above
# (orthographic) and obliquely; models half-transparent red so the source shows through:
#   blender -b --factory-startup --python scripts/render_overlay.py -- <source.obj> <out_prefix> <model.obj>...
# Writes <out_prefix>_top.png and <out_prefix>_oblique.png. Used for the pictures in docs/.
import os, sys
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bpy, mathutils
import blender_scene as scene

argv = scene.script_args()
source, prefix, models = argv[0], argv[1], argv[2:]
scene.empty_scene()
scene.import_obj(source)
mat = bpy.data.materials.new("model")
mat.use_nodes = True
bsdf = mat.node_tree.nodes["Principled BSDF"]
bsdf.inputs["Base Color"].default_value = (0.9, 0.1, 0.05, 1)
bsdf.inputs["Alpha"].default_value = 0.55
mat.blend_method = "BLEND"
model_objects = []
for path in models:
    for o in scene.import_obj(path):
        o.data.materials.clear(); o.data.materials.append(mat)
        model_objects.append(o)
mn, mx = scene.bounding_box(model_objects)
c = (mn + mx) / 2; r = (mx - mn).length
scene.light_and_render_settings()
for name, offset, ortho in (("top", mathutils.Vector((0, 0, 2.0 * r)), True),
                            ("oblique", mathutils.Vector((-0.6 * r, -0.9 * r, 0.7 * r)), False)):
    cam = scene.camera_looking_at("cam_" + name, c, offset)
    if ortho:
        cam.data.type = "ORTHO"; cam.data.ortho_scale = 1.15 * max(mx.x - mn.x, (mx.y - mn.y) * 1.5)
    scene.render_to(prefix + "_" + name + ".png")
