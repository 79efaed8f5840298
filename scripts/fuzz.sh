#!/usr/bin/env bash
# Builds the libFuzzer targets with clang (ASan+UBSan) and runs each for N seconds (default 20)
# from its seed corpus in fuzz/corpus/<name>. Fails when a fuzzer finds a crash.
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_EACH=${1:-20}
BUILD_DIR=${OWT_FUZZ_BUILD_DIR:-build-fuzz}
CC=clang CXX=clang++ cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release -DOWT_BUILD_FUZZERS=ON >/dev/null
cmake --build "$BUILD_DIR" -j"$(nproc)"
mkdir -p fuzz/corpus-run
status=0
for name in obj mtl ply metadata gltf 3mxb b3dm image flags; do
  work="fuzz/corpus-run/$name"
  mkdir -p "$work" "fuzz/corpus/$name"
  log="$BUILD_DIR/fuzz_$name.log"
  supp="fuzz/$name.lsan.supp"  # leaks inside system libraries the target calls
  if [ -f "$supp" ]; then export LSAN_OPTIONS="suppressions=$PWD/$supp"; else unset LSAN_OPTIONS; fi
  if "$BUILD_DIR/fuzz/fuzz_$name" -max_total_time="$SECONDS_EACH" -max_len=65536 -rss_limit_mb=2048 \
       -timeout=10 -artifact_prefix="$BUILD_DIR/crash_${name}_" "$work" "fuzz/corpus/$name" >"$log" 2>&1; then
    echo "fuzz_$name: $(grep -Eo '#[0-9]+' "$log" | tail -1 | tr -d '#') runs, no crash"
  else
    echo "fuzz_$name: FAILED (see $log)"; tail -30 "$log"; status=1
  fi
done
exit $status
