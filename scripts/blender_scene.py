# Shared scene set-up of the Blender render scripts (render_model.py, render_overlay.py): the
# arguments after "--", OBJ import in owtbuild's axes (Z up), the box of a set of objects, a sun
# and a white world, Cycles at 960 x 640, and cameras that look at a point.
import bpy, sys, mathutils


def script_args():
    """The command-line arguments after Blender's own (after "--")."""
    return sys.argv[sys.argv.index("--") + 1:]


def empty_scene():
    bpy.ops.wm.read_factory_settings(use_empty=True)


def import_obj(path):
    """Imports an OBJ (Y forward, Z up); returns the imported objects."""
    bpy.ops.wm.obj_import(filepath=path, forward_axis="Y", up_axis="Z")
    return list(bpy.context.selected_objects)


def bounding_box(objects):
    """Minimum and maximum corner (world coordinates) of the vertices of `objects`."""
    mn = mathutils.Vector((1e9,) * 3); mx = mathutils.Vector((-1e9,) * 3)
    for o in objects:
        for v in o.data.vertices:
            w = o.matrix_world @ v.co
            mn = mathutils.Vector(map(min, mn, w)); mx = mathutils.Vector(map(max, mx, w))
    return mn, mx


def light_and_render_settings():
    """A sun, a uniformly white world, and Cycles on the CPU (16 samples) at 960 x 640."""
    sun = bpy.data.objects.new("sun", bpy.data.lights.new("sun", "SUN"))
    sun.data.energy = 3; sun.rotation_euler = (0.6, 0.2, 0.8)
    bpy.context.scene.collection.objects.link(sun)
    world = bpy.data.worlds.new("w"); bpy.context.scene.world = world
    world.use_nodes = True; world.node_tree.nodes["Background"].inputs[1].default_value = 1.0
    sc = bpy.context.scene
    sc.render.engine = "CYCLES"; sc.cycles.device = "CPU"; sc.cycles.samples = 16; sc.cycles.use_denoising = False
    sc.render.resolution_x = 960; sc.render.resolution_y = 640


def camera_looking_at(name, target, offset):
    """A camera at target + offset looking at target, made the scene's camera."""
    cam = bpy.data.objects.new(name, bpy.data.cameras.new(name))
    bpy.context.scene.collection.objects.link(cam)
    cam.location = target + offset
    cam.rotation_euler = (target - cam.location).to_track_quat('-Z', 'Y').to_euler()
    bpy.context.scene.camera = cam
    return cam


def render_to(path):
    bpy.context.scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
