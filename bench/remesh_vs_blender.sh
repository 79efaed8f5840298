#!/usr/bin/env bash
# Issue-3 peer benchmark: owtbuild's open-surface remesh vs Blender's voxel remesh (Remesh
# modifier, VOXEL mode, headless) on the same production and voxel size. Prints wall times,
# peak memory, face counts and the ratio; with a truth folder, also the quality of both outputs.
#   bench/remesh_vs_blender.sh [inset-dir] [voxel] [threads]
# Blender runs with the same thread count (-t). Default inset: the `bench` synth preset (seed 7, ~1.25M faces) generated into /tmp.
set -euo pipefail
cd "$(dirname "$0")/.."
B=${OWT_BUILD_DIR:-build}/apps/owtbuild/owtbuild
INSET=${1:-/tmp/owt-bench-inset-7}
VOXEL=${2:-0.05}
THREADS=${3:-$(nproc)}
command -v blender >/dev/null || { echo "blender is not installed (apt-get install blender)" >&2; exit 1; }
[ -x "$B" ] || scripts/build.sh
if [ ! -f "$INSET/production/metadata.xml" ]; then "$B" synth --seed 7 --preset bench -o "$INSET" --quiet; fi
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT

/usr/bin/time -f "%e %M" -o "$OUT/owt.time" "$B" remesh "$INSET/production" -o "$OUT/owt.ply" \
  --voxel "$VOXEL" --threads "$THREADS" --quiet
read -r OWT_S OWT_KB < "$OUT/owt.time"
OWT_FACES=$("$B" info "$OUT/owt.ply" --json --no-self-intersections | python3 -c 'import json,sys; print(json.load(sys.stdin)["faces"])')

blender -b -t "$THREADS" --factory-startup --python bench/blender_voxel_remesh.py -- "$INSET/production" "$VOXEL" "$OUT/blender.obj" \
  > "$OUT/blender.log" 2>&1 || { tail -20 "$OUT/blender.log"; exit 1; }
BL=$(grep '^BLENDER_RESULT ' "$OUT/blender.log" | sed 's/^BLENDER_RESULT //')

python3 - "$OWT_S" "$OWT_KB" "$OWT_FACES" "$BL" "$VOXEL" "$THREADS" <<'PY'
import json, sys
owt_s, owt_kb, owt_faces, bl, voxel, threads = float(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3]), json.loads(sys.argv[4]), sys.argv[5], sys.argv[6]
print(f"voxel {voxel} m, owtbuild threads {threads}, input faces {bl['faces_in']}")
print(f"owtbuild remesh (ingest+remesh+write): {owt_s:8.2f} s  peak {owt_kb/1024:8.0f} MB  faces {owt_faces}")
print(f"blender voxel remesh (modifier only):  {bl['remesh_seconds']:8.2f} s  peak {bl['peak_rss_mb']:8.0f} MB  faces {bl['faces_out']}  (import {bl['import_seconds']:.1f} s)")
print(f"ratio owtbuild / blender: {owt_s / bl['remesh_seconds']:.2f}")
PY
if [ -f "$INSET/truth/truth.json" ]; then
  for m in owt.ply blender.obj; do
    echo "quality of $m vs truth:"
    "$B" eval "$OUT/$m" --truth "$INSET" --what remesh --quiet | python3 -c '
import json, sys
j = json.load(sys.stdin)
d = j["distance"]["both"]
print("  area ratio %.3f  rms %.4f m  p95 %.4f m  hausdorff %.3f m" % (j["area"]["ratio"], d["rms"], d["p95"], d["max"]))'
  done
fi
