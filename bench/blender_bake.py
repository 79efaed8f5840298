# Blender side of bench/texture_vs_blender.sh: bakes the diffuse colour of a high-poly textured
# source (every tile OBJ of a production, or one mesh file) onto a low mesh that already carries
# the UVs owtbuild made (textured.obj + its atlas PNGs), with Cycles "selected to active",
# pass DIFFUSE / colour only (no direct or indirect light), 1 sample, into blank images of the same
# sizes as owtbuild's atlas pages. Prints one JSON line with the bake wall time.
#   blender -b --factory-startup --python bench/blender_bake.py -- <source> <low.obj> <ray_distance> <margin> <threads> [out_dir]
import glob
import json
import os
import resource
import sys
import time

import bpy

argv = sys.argv[sys.argv.index("--") + 1:]
source, low_path, ray_distance, margin, threads = argv[0], argv[1], float(argv[2]), int(argv[3]), int(argv[4])
out_dir = argv[5] if len(argv) > 5 else ""

bpy.ops.wm.read_factory_settings(use_empty=True)


def import_obj(path):
    before = set(bpy.context.scene.objects)
    bpy.ops.wm.obj_import(filepath=path, forward_axis="Y", up_axis="Z")
    return [o for o in bpy.context.scene.objects if o not in before and o.type == "MESH"]


def join(objs):
    bpy.ops.object.select_all(action="DESELECT")
    for o in objs:
        o.select_set(True)
    bpy.context.view_layer.objects.active = objs[0]
    if len(objs) > 1:
        bpy.ops.object.join()
    return bpy.context.view_layer.objects.active


t0 = time.perf_counter()
if os.path.isdir(source):
    tiles = sorted(glob.glob(os.path.join(source, "Data", "Tile_*", "*.obj")))
else:
    tiles = [source]
high_objs = []
for path in tiles:
    high_objs += import_obj(path)
high = join(high_objs)
low = join(import_obj(low_path))
t_import = time.perf_counter() - t0

# Blank target images, one per low material (= owtbuild atlas page), same size as the page.
targets = []
for slot in low.material_slots:
    mat = slot.material
    if mat is None or not mat.use_nodes:
        continue
    tex_nodes = [n for n in mat.node_tree.nodes if n.type == "TEX_IMAGE" and n.image is not None]
    if not tex_nodes:
        continue
    node = tex_nodes[0]
    w, h = node.image.size[0], node.image.size[1]
    img = bpy.data.images.new("bake_" + mat.name, width=w, height=h, alpha=False)
    target = mat.node_tree.nodes.new("ShaderNodeTexImage")
    target.image = img
    mat.node_tree.nodes.active = target
    targets.append((mat.name, img, node.image))
texels = sum(img.size[0] * img.size[1] for _, img, _ in targets)

scene = bpy.context.scene
scene.render.engine = "CYCLES"
scene.cycles.device = "CPU"
scene.cycles.samples = 1
scene.cycles.use_denoising = False
scene.render.threads_mode = "FIXED"
scene.render.threads = threads
bake = scene.render.bake
bake.use_selected_to_active = True
bake.use_pass_direct = False
bake.use_pass_indirect = False
bake.use_pass_color = True
bake.margin = margin
bake.max_ray_distance = 2 * ray_distance  # from the cage (low + d) inwards to low - d
bake.cage_extrusion = ray_distance

bpy.ops.object.select_all(action="DESELECT")
high.select_set(True)
low.select_set(True)
bpy.context.view_layer.objects.active = low
t1 = time.perf_counter()
bpy.ops.object.bake(type="DIFFUSE", pass_filter={"COLOR"}, use_selected_to_active=True,
                    cage_extrusion=ray_distance, max_ray_distance=2 * ray_distance, margin=margin)
t_bake = time.perf_counter() - t1
# Agreement with owtbuild's atlas: mean absolute difference (0..255) over texels that both
# bakes covered (owtbuild's background and Blender's unbaked texels are black).
diff_sum, diff_n = 0.0, 0
try:
    import numpy as np
    for _, img, ref in targets:
        a = np.empty(img.size[0] * img.size[1] * 4, dtype=np.float32)
        b = np.empty(ref.size[0] * ref.size[1] * ref.channels, dtype=np.float32)
        img.pixels.foreach_get(a)
        ref.pixels.foreach_get(b)
        a = a.reshape(-1, 4)[:, :3]
        b = b.reshape(-1, ref.channels)[:, :3]
        both = (a.sum(axis=1) > 0) & (b.sum(axis=1) > 0)
        diff_sum += float(np.abs(a[both] - b[both]).sum()) * 255.0 / 3.0
        diff_n += int(both.sum())
except ImportError:
    pass
if out_dir:
    for name, img, _ in targets:
        img.filepath_raw = os.path.join(out_dir, "blender_" + name + ".png")
        img.file_format = "PNG"
        img.save()
print("BLENDER_RESULT " + json.dumps({
    "tiles": len(tiles), "faces_high": len(high.data.polygons), "faces_low": len(low.data.polygons),
    "pages": len(targets), "page_texels": texels, "samples": scene.cycles.samples, "threads": threads,
    "import_seconds": t_import, "bake_seconds": t_bake,
    "compared_texels": diff_n, "mae_vs_owtbuild": diff_sum / diff_n if diff_n else None,
    "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}))
