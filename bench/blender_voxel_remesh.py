# Blender side of bench/remesh_vs_blender.sh: imports every tile OBJ of a production, joins
# them, applies a Remesh modifier in VOXEL mode at the given voxel size and prints one JSON line
# with the remesh wall time, face counts and peak memory.
#   blender -b --factory-startup --python bench/blender_voxel_remesh.py -- <production> <voxel> [out.obj]
import glob
import json
import os
import resource
import sys
import time

import bpy

argv = sys.argv[sys.argv.index("--") + 1:]
production, voxel = argv[0], float(argv[1])
out = argv[2] if len(argv) > 2 else ""

bpy.ops.wm.read_factory_settings(use_empty=True)
tiles = sorted(glob.glob(os.path.join(production, "Data", "Tile_*", "*.obj")))
t0 = time.perf_counter()
for path in tiles:
    bpy.ops.wm.obj_import(filepath=path, forward_axis="Y", up_axis="Z")
objs = [o for o in bpy.context.scene.objects if o.type == "MESH"]
bpy.ops.object.select_all(action="DESELECT")
for o in objs:
    o.select_set(True)
bpy.context.view_layer.objects.active = objs[0]
if len(objs) > 1:
    bpy.ops.object.join()
obj = bpy.context.view_layer.objects.active
faces_in = len(obj.data.polygons)
t_import = time.perf_counter() - t0

mod = obj.modifiers.new("remesh", "REMESH")
mod.mode = "VOXEL"
mod.voxel_size = voxel
mod.use_smooth_shade = False
t1 = time.perf_counter()
bpy.ops.object.modifier_apply(modifier=mod.name)
t_remesh = time.perf_counter() - t1
faces_out = len(obj.data.polygons)
if out:
    bpy.ops.object.select_all(action="DESELECT")
    obj.select_set(True)
    bpy.ops.wm.obj_export(filepath=out, export_selected_objects=True, export_materials=False,
                          export_uv=False, export_normals=False, forward_axis="Y", up_axis="Z")
print("BLENDER_RESULT " + json.dumps({
    "tiles": len(tiles), "faces_in": faces_in, "faces_out": faces_out, "voxel": voxel,
    "import_seconds": t_import, "remesh_seconds": t_remesh,
    "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}))
