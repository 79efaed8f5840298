# Renders a produced model (and optionally the textured patch around it) with Blender Cycles, headless:
#   blender -b --factory-startup --python scripts/render_model.py -- <model.obj> <ground.obj or -> <out.png>
# Used for the pictures in docs/ (docs/images).
import bpy, sys, math, mathutils
argv = sys.argv[sys.argv.index("--") + 1:]
model, ground, out = argv[0], argv[1], argv[2]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.wm.obj_import(filepath=model, forward_axis="Y", up_axis="Z")
m = bpy.context.selected_objects[0]
if ground != "-": bpy.ops.wm.obj_import(filepath=ground, forward_axis="Y", up_axis="Z")
objs = [o for o in bpy.context.scene.objects if o.type == "MESH"]
# frame the building
mn = mathutils.Vector((1e9,)*3); mx = mathutils.Vector((-1e9,)*3)
for v in m.data.vertices:
    w = m.matrix_world @ v.co
    mn = mathutils.Vector(map(min, mn, w)); mx = mathutils.Vector(map(max, mx, w))
c = (mn + mx) / 2; r = (mx - mn).length
cam = bpy.data.objects.new("cam", bpy.data.cameras.new("cam"))
bpy.context.scene.collection.objects.link(cam)
cam.location = c + mathutils.Vector((-0.9 * r, -1.1 * r, 0.8 * r))
cam.rotation_euler = (c - cam.location).to_track_quat('-Z', 'Y').to_euler()
bpy.context.scene.camera = cam
sun = bpy.data.objects.new("sun", bpy.data.lights.new("sun", "SUN"))
sun.data.energy = 3; sun.rotation_euler = (0.6, 0.2, 0.8)
bpy.context.scene.collection.objects.link(sun)
world = bpy.data.worlds.new("w"); bpy.context.scene.world = world
world.use_nodes = True; world.node_tree.nodes["Background"].inputs[1].default_value = 1.0
sc = bpy.context.scene
sc.render.engine = "CYCLES"; sc.cycles.device = "CPU"; sc.cycles.samples = 16; sc.cycles.use_denoising = False
sc.render.resolution_x = 960; sc.render.resolution_y = 640
sc.render.filepath = out
bpy.ops.render.render(write_still=True)
