#!/usr/bin/env bash
# Issue-11 peer benchmark: owtbuild simplify vs Blender's Decimate (collapse) modifier and MeshLab's
# quadric edge collapse, on the same dense mesh and at the same face count (owtbuild's, reached at
# its bound). Prints wall seconds and both-way sampled distance (max / RMS) of each.
#   bench/simplify_vs_peers.sh [dense.ply] [max_error] [threads]
# Default dense mesh: the sample inset remeshed at the default 0.05 m voxel.
set -euo pipefail
cd "$(dirname "$0")/.."
BD=${OWT_BUILD_DIR:-build}
B=$BD/apps/owtbuild/owtbuild
L=$BD/bench/bench_simplify_libs
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
DENSE=${1:-}
ERR=${2:-0.025}
THREADS=${3:-2}
if [ -z "$DENSE" ]; then
  DENSE=$OUT/dense.ply
  "$B" remesh data/samples/tiny-1/production -o "$DENSE" --threads "$THREADS" --quiet
fi
/usr/bin/time -f "%e %M" -o "$OUT/owt.time" "$B" simplify "$DENSE" -o "$OUT/owt.ply" --max-error "$ERR" --threads "$THREADS" --quiet
read -r OWT_S OWT_KB < "$OUT/owt.time"
FACES=$("$B" info "$OUT/owt.ply" --json --no-self-intersections | python3 -c 'import json,sys; print(json.load(sys.stdin)["faces"])')
echo "owtbuild simplify: $OWT_S s wall (ingest + simplify + distance report + write), peak $((OWT_KB / 1024)) MB, $FACES faces"
"$L" --distance "$DENSE" "$OUT/owt.ply"
if command -v blender >/dev/null; then
  blender -b -t "$THREADS" --factory-startup --python bench/blender_decimate.py -- "$DENSE" "$FACES" "$OUT/blender.ply" \
    > "$OUT/blender.log" 2>&1 || { tail -20 "$OUT/blender.log"; exit 1; }
  echo "blender decimate: $(grep '^BLENDER_RESULT ' "$OUT/blender.log" | sed 's/^BLENDER_RESULT //')"
  "$L" --distance "$DENSE" "$OUT/blender.ply"
fi
if command -v meshlabserver >/dev/null; then
  sed "s/TARGET_FACES/$FACES/" bench/meshlab_qec.mlx > "$OUT/qec.mlx"
  T0=$(date +%s.%N)
  QT_QPA_PLATFORM=offscreen xvfb-run -a meshlabserver -i "$DENSE" -o "$OUT/meshlab.ply" -s "$OUT/qec.mlx" > "$OUT/meshlab.log" 2>&1 \
    || { tail -20 "$OUT/meshlab.log"; exit 1; }
  T1=$(date +%s.%N)
  echo "meshlab quadric edge collapse: $(python3 -c "print(round($T1 - $T0, 2))") s wall (load + filter + save)"
  "$L" --distance "$DENSE" "$OUT/meshlab.ply"
fi
