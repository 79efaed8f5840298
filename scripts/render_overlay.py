# Renders building models over their source surface with Blender Cycles, headless, from above
# (orthographic) and obliquely; models half-transparent red so the source shows through:
#   blender -b --factory-startup --python scripts/render_overlay.py -- <source.obj> <out_prefix> <model.obj>...
# Writes <out_prefix>_top.png and <out_prefix>_oblique.png. Used for the pictures in docs/.
import bpy, sys, mathutils
argv = sys.argv[sys.argv.index("--") + 1:]
source, prefix, models = argv[0], argv[1], argv[2:]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.wm.obj_import(filepath=source, forward_axis="Y", up_axis="Z")
mat = bpy.data.materials.new("model")
mat.use_nodes = True
bsdf = mat.node_tree.nodes["Principled BSDF"]
bsdf.inputs["Base Color"].default_value = (0.9, 0.1, 0.05, 1)
bsdf.inputs["Alpha"].default_value = 0.55
mat.blend_method = "BLEND"
mn = mathutils.Vector((1e9,) * 3); mx = mathutils.Vector((-1e9,) * 3)
for path in models:
    bpy.ops.wm.obj_import(filepath=path, forward_axis="Y", up_axis="Z")
    for o in bpy.context.selected_objects:
        o.data.materials.clear(); o.data.materials.append(mat)
        for v in o.data.vertices:
            w = o.matrix_world @ v.co
            mn = mathutils.Vector(map(min, mn, w)); mx = mathutils.Vector(map(max, mx, w))
c = (mn + mx) / 2; r = (mx - mn).length
sun = bpy.data.objects.new("sun", bpy.data.lights.new("sun", "SUN"))
sun.data.energy = 3; sun.rotation_euler = (0.6, 0.2, 0.8)
bpy.context.scene.collection.objects.link(sun)
world = bpy.data.worlds.new("w"); bpy.context.scene.world = world
world.use_nodes = True; world.node_tree.nodes["Background"].inputs[1].default_value = 1.0
sc = bpy.context.scene
sc.render.engine = "CYCLES"; sc.cycles.device = "CPU"; sc.cycles.samples = 16; sc.cycles.use_denoising = False
sc.render.resolution_x = 960; sc.render.resolution_y = 640
for name, offset, ortho in (("top", mathutils.Vector((0, 0, 2.0 * r)), True),
                            ("oblique", mathutils.Vector((-0.6 * r, -0.9 * r, 0.7 * r)), False)):
    cam = bpy.data.objects.new("cam_" + name, bpy.data.cameras.new("cam_" + name))
    sc.collection.objects.link(cam)
    cam.location = c + offset
    cam.rotation_euler = (c - cam.location).to_track_quat('-Z', 'Y').to_euler()
    if ortho:
        cam.data.type = "ORTHO"; cam.data.ortho_scale = 1.15 * max(mx.x - mn.x, (mx.y - mn.y) * 1.5)
    sc.camera = cam
    sc.render.filepath = prefix + "_" + name + ".png"
    bpy.ops.render.render(write_still=True)
