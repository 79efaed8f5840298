# Orthographic top view of a textured mesh (e.g. a run's textured.obj, in the local frame) with a
# labelled metre grid, for drawing the hand-made building references of data/real/ by eye:
#   blender -b --factory-startup --python scripts/render_top.py -- <mesh.obj> <out.png> [step_m] [x0 y0 x1 y1] [px]
# Without the window, the mesh's bounding box is shown. Grid lines every step_m (default 10 m),
# labelled with their coordinate at the left and bottom edges.
import bpy, sys, math, mathutils

argv = sys.argv[sys.argv.index("--") + 1:]
mesh, out = argv[0], argv[1]
step = float(argv[2]) if len(argv) > 2 else 10.0
window = [float(v) for v in argv[3:7]] if len(argv) >= 7 else None
px = int(argv[7]) if len(argv) >= 8 else 2000

bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.wm.obj_import(filepath=mesh, forward_axis="Y", up_axis="Z")
objs = [o for o in bpy.context.scene.objects if o.type == "MESH"]
mn = mathutils.Vector((1e18,) * 3)
mx = mathutils.Vector((-1e18,) * 3)
for o in objs:
    for v in o.data.vertices:
        w = o.matrix_world @ v.co
        mn = mathutils.Vector(map(min, mn, w))
        mx = mathutils.Vector(map(max, mx, w))
x0, y0, x1, y1 = window if window else (mn.x, mn.y, mx.x, mx.y)
size = max(x1 - x0, y1 - y0)
cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
top = mx.z + 5

scene = bpy.context.scene
cam = bpy.data.objects.new("cam", bpy.data.cameras.new("cam"))
scene.collection.objects.link(cam)
cam.data.type = "ORTHO"
cam.data.ortho_scale = size
cam.data.clip_end = 10 * (mx.z - mn.z) + 1000
cam.location = (cx, cy, top + 10)
cam.rotation_euler = (0, 0, 0)
scene.camera = cam
scene.render.resolution_x = px
scene.render.resolution_y = px
scene.render.engine = "BLENDER_WORKBENCH"
scene.display.shading.light = "FLAT"
scene.display.shading.color_type = "TEXTURE"
scene.render.image_settings.file_format = "PNG"

grid_mat = bpy.data.materials.new("grid")
grid_mat.diffuse_color = (1, 0.1, 0.1, 1)
def add_box(name, x, y, sx, sy):
    bpy.ops.mesh.primitive_cube_add(size=1, location=(x, y, top))
    o = bpy.context.object
    o.name = name
    o.scale = (sx, sy, 0.01)
    o.data.materials.append(grid_mat)
    o.color = (1, 0.1, 0.1, 1)

w = size / px * 1.5  # line width: 1.5 pixels
def label(text, x, y):
    cu = bpy.data.curves.new(type="FONT", name=text)
    cu.body = text
    cu.size = size / 60
    o = bpy.data.objects.new(text, cu)
    o.location = (x, y, top + 0.1)
    o.data.materials.append(grid_mat)
    o.color = (1, 0.1, 0.1, 1)
    scene.collection.objects.link(o)

gx = math.ceil(x0 / step) * step
while gx <= x1:
    add_box("gx%g" % gx, gx, cy, w, size)
    label("%g" % gx, gx + size / 300, cy - size / 2 + size / 200)
    gx += step
gy = math.ceil(y0 / step) * step
while gy <= y1:
    add_box("gy%g" % gy, cx, gy, size, w)
    label("%g" % gy, cx - size / 2 + size / 200, gy + size / 300)
    gy += step
scene.display.shading.color_type = "TEXTURE"
scene.render.filepath = out
bpy.ops.render.render(write_still=True)
print("TOP_VIEW %s window %.3f %.3f %.3f %.3f px %d" % (out, cx - size / 2, cy - size / 2, cx + size / 2, cy + size / 2, px))
