#!/usr/bin/env bash
# Validates a run's outputs: every .glb with Khronos' gltf-validator (npm, installed once into
# scripts/gltf-validator/node_modules) and buildings.city.json with scripts/check_cityjson.py.
#   scripts/validate-outputs.sh <run output folder>
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:?usage: validate-outputs.sh <run output folder>}
if [ ! -d scripts/gltf-validator/node_modules/gltf-validator ]; then
  (cd scripts/gltf-validator && npm install --no-audit --no-fund --silent)
fi
mapfile -t glbs < <(find "$OUT" -name '*.glb' | sort)
[ ${#glbs[@]} -gt 0 ] || { echo "validate-outputs: no .glb under $OUT" >&2; exit 1; }
node scripts/gltf-validator/validate.js "${glbs[@]}"
/usr/bin/python3 scripts/check_cityjson.py "$OUT/buildings.city.json"
