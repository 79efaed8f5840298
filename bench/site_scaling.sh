#!/usr/bin/env bash
# Time and memory of a whole site against its area (issue 12): for each site size, a synthetic
# site (`synth --preset site`), a plan, every tile run one after the other with the given run
# flags (peak RSS per tile process from /usr/bin/time), and the merge. Prints one line per size
# and the exponent of time against area between the smallest and the largest size.
#
# usage: bench/site_scaling.sh [work_dir] [sizes] [tile] [halo] -- [run flags]
#   e.g. bench/site_scaling.sh /tmp/site_scaling "100 200 400" 50 20 -- --voxel 0.2 --texel 0.1
set -euo pipefail
OWT=${OWT:-build/apps/owtbuild/owtbuild}
work=${1:-/tmp/site_scaling}
sizes=${2:-"100 200 400"}
tile=${3:-50}
halo=${4:-20}
shift $(( $# < 4 ? $# : 4 ))
[ "${1:-}" = "--" ] && shift
flags=("$@")
mkdir -p "$work"
printf '%-6s %-8s %-6s %-10s %-10s %-12s %-10s\n' size area_m2 tiles wall_s tile_max_s peak_tile_MB buildings
first_size="" first_wall="" last_size="" last_wall=""
for s in $sizes; do
  d="$work/site$s"
  [ -d "$d/production" ] || "$OWT" synth --preset site --size "$s" --seed 7 -o "$d" >/dev/null
  rm -rf "$d/out"
  "$OWT" plan "$d/production" -o "$d/out" --tile "$tile" --halo "$halo" >/dev/null
  n=$(/usr/bin/python3 -c "import json,sys; print(len(json.load(open(sys.argv[1]))['tiles']))" "$d/out/plan.json")
  t0=$(date +%s.%N)
  peak=0 tmax=0
  for ((k = 0; k < n; k++)); do
    a=$(date +%s.%N)
    /usr/bin/time -f '%M' -o "$d/time_$k.txt" "$OWT" run "$d/production" --plan "$d/out/plan.json" --tile "$k" \
      --quiet "${flags[@]}" >/dev/null
    b=$(date +%s.%N)
    kb=$(tail -1 "$d/time_$k.txt")
    (( kb > peak )) && peak=$kb
    tmax=$(/usr/bin/python3 -c "print(max($tmax, $b - $a))")
  done
  "$OWT" merge "$d/out" >"$d/merge.txt"
  t1=$(date +%s.%N)
  wall=$(/usr/bin/python3 -c "print(round($t1 - $t0, 1))")
  nb=$(/usr/bin/python3 -c "import json,sys; print(sum(o['type'] == 'Building' for o in json.load(open(sys.argv[1]))['CityObjects'].values()))" \
    "$d/out/buildings.city.json")
  printf '%-6s %-8s %-6s %-10s %-10.1f %-12s %-10s\n' "$s" $((s * s)) "$n" "$wall" "$tmax" $((peak / 1024)) "$nb"
  [ -z "$first_size" ] && first_size=$s first_wall=$wall
  last_size=$s last_wall=$wall
done
if [ "$first_size" != "$last_size" ]; then
  /usr/bin/python3 -c "import math; print('exponent of wall time against area: %.2f' % (math.log($last_wall / $first_wall) / math.log(($last_size / $first_size) ** 2)))"
fi
