# Renders a produced model (and optionally the textured patch around it) with Blender Cycles, headless:
#   blender -b --factory-startup --python scripts/render_model.py -- <model.obj> <ground.obj or -> <out.png>
# Used for the pictures in docs/ (docs/images).
import os, sys
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mathutils
import blender_scene as scene

model, ground, out = scene.script_args()[:3]
scene.empty_scene()
m = scene.import_obj(model)[0]
if ground != "-": scene.import_obj(ground)
# frame the building
mn, mx = scene.bounding_box([m])
c = (mn + mx) / 2; r = (mx - mn).length
scene.camera_looking_at("cam", c, mathutils.Vector((-0.9 * r, -1.1 * r, 0.8 * r)))
scene.light_and_render_settings()
scene.render_to(out)
