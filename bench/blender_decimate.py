# Blender peer for the simplify stage: Decimate modifier (COLLAPSE) on a PLY to a target face count.
#   blender -b --factory-startup --python bench/blender_decimate.py -- in.ply target_faces out.ply
# Prints one line "BLENDER_RESULT {json}" with the modifier's seconds (import/export excluded).
import json, resource, sys, time
import bpy

args = sys.argv[sys.argv.index("--") + 1:]
src, target, dst = args[0], int(args[1]), args[2]
bpy.ops.wm.read_factory_settings(use_empty=True)
t0 = time.time()
bpy.ops.import_mesh.ply(filepath=src)
t_import = time.time() - t0
obj = bpy.context.selected_objects[0]
bpy.context.view_layer.objects.active = obj
faces_in = len(obj.data.polygons)
mod = obj.modifiers.new("decimate", "DECIMATE")
mod.decimate_type = "COLLAPSE"
mod.ratio = min(1.0, target / max(1, faces_in))
t0 = time.time()
bpy.ops.object.modifier_apply(modifier=mod.name)
t_mod = time.time() - t0
faces_out = len(obj.data.polygons)
bpy.ops.export_mesh.ply(filepath=dst, use_selection=True, use_normals=False, use_uv_coords=False, use_colors=False)
print("BLENDER_RESULT " + json.dumps({"faces_in": faces_in, "faces_out": faces_out, "decimate_seconds": t_mod,
                                      "import_seconds": t_import,
                                      "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
