#!/usr/bin/env bash
# Issue-5 peer benchmark: owtbuild's bake vs Blender's Cycles bake (headless) of the same low/high
# pair at the same resolution. low = the production remeshed by owtbuild at `voxel`, with the UVs
# `owtbuild texture` made for it; high = the textured source production. Blender bakes
# "selected to active", DIFFUSE pass with colour only (no direct / indirect light), 1 sample
# (Cycles' sample count is kept at 1 so it does the least work a bake can do), into blank images
# of the size of owtbuild's atlas pages, with the same ray distance and margin. Prints wall times,
# texels/s and the ratio.
#   bench/texture_vs_blender.sh [inset-dir-or-production] [voxel=0.3] [texel=0.05] [threads=nproc]
# Default inset: the `bench` synth preset (seed 7, ~1.25M faces) generated into /tmp (shared
# with bench/remesh_vs_blender.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
B=${OWT_BUILD_DIR:-build}/apps/owtbuild/owtbuild
INSET=${1:-/tmp/owt-bench-inset-7}
VOXEL=${2:-0.3}
TEXEL=${3:-0.05}
THREADS=${4:-$(nproc)}
command -v blender >/dev/null || { echo "blender is not installed (apt-get install blender)" >&2; exit 1; }
[ -x "$B" ] || scripts/build.sh
if [ -f "$INSET/metadata.xml" ]; then PROD=$INSET; else
  PROD=$INSET/production
  if [ ! -f "$PROD/metadata.xml" ]; then "$B" synth --seed 7 --preset bench -o "$INSET" --quiet; fi
fi
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT

"$B" remesh "$PROD" -o "$OUT/low.ply" --voxel "$VOXEL" --threads "$THREADS" --quiet
/usr/bin/time -f "%e %U %S" -o "$OUT/owt.time" "$B" texture "$OUT/low.ply" --source "$PROD" -o "$OUT/owt" \
  --texel "$TEXEL" --threads "$THREADS" --verbose > "$OUT/owt.log" 2>&1 || { tail -20 "$OUT/owt.log"; exit 1; }
# "texture: bake N texels in S s (...)" and "texture: atlas ... , S s (...)" from --verbose.
OWT_BAKE=$(grep '^texture: bake ' "$OUT/owt.log" | sed -E 's/^texture: bake ([0-9]+) texels in ([0-9.]+) s.*/\1 \2/')
OWT_ATLAS=$(grep '^texture: atlas ' "$OUT/owt.log" | sed -E 's/.*, ([0-9.]+) s \(charts.*/\1/')
# Same ray reach as owtbuild's default (4 texels + 0.25 m both ways) and margin (gutter 4 + 2).
DIST=$(python3 -c "print(4 * $TEXEL + 0.25)")

blender -b --factory-startup --python bench/blender_bake.py -- "$PROD" "$OUT/owt/textured.obj" "$DIST" 6 "$THREADS" \
  > "$OUT/blender.log" 2>&1 || { tail -20 "$OUT/blender.log"; exit 1; }
BL=$(grep '^BLENDER_RESULT ' "$OUT/blender.log" | sed 's/^BLENDER_RESULT //')

python3 - "$OWT_BAKE" "$OWT_ATLAS" "$(cat "$OUT/owt.time")" "$BL" "$VOXEL" "$TEXEL" "$THREADS" <<'PY'
import json, sys
texels, bake_s = sys.argv[1].split()
texels, bake_s, atlas_s = int(texels), float(bake_s), float(sys.argv[2])
wall, user, system = map(float, sys.argv[3].split())
bl = json.loads(sys.argv[4])
voxel, texel, threads = sys.argv[5], sys.argv[6], sys.argv[7]
print(f"low: remesh at {voxel} m, {bl['faces_low']} faces; high: {bl['faces_high']} faces ({bl['tiles']} tiles); "
      f"texel {texel} m, {bl['pages']} page(s), {bl['page_texels']} page texels, {texels} texels in triangles; threads {threads}")
print(f"owtbuild bake (BVH + rays + dilation):  {bake_s:8.2f} s  {texels / bake_s / 1e6:7.2f} M texels/s"
      f"   (atlas {atlas_s:.2f} s; whole command {wall:.1f} s wall, {user + system:.1f} s CPU)")
bs = bl["bake_seconds"]
print(f"blender Cycles bake (1 sample, colour): {bs:8.2f} s  {texels / bs / 1e6:7.2f} M texels/s"
      f"   (import {bl['import_seconds']:.1f} s, peak {bl['peak_rss_mb']:.0f} MB)")
print(f"ratio blender / owtbuild bake time: {bs / bake_s:.1f}x")
if bl.get("mae_vs_owtbuild") is not None:
    print(f"agreement: mean abs difference {bl['mae_vs_owtbuild']:.2f} (0..255) over {bl['compared_texels']} texels both covered")
PY
