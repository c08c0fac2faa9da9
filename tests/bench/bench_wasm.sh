#!/usr/bin/env bash
# bench_wasm: the stream decoder's speed in WebAssembly under node against the same code native,
# side by side on one .lod (default: ETOPO5 on the level-7 icosphere, final values within 0.5 m).
#   tests/bench/bench_wasm.sh [BUILD_DIR] [FILE.lod]
# Prints records/s for both and writes BUILD_DIR/bench/bench_wasm.csv.
set -euo pipefail
BUILD=${1:-build}
OUT="$BUILD/bench"
mkdir -p "$OUT"
LOD=${2:-$OUT/bench_wasm_etopo5_l7.lod}
# (Re)built when missing or unreadable, e.g. a file of an older format version.
if [[ -z "${2:-}" ]] && ! "$BUILD/server/lodglobe" info "$LOD" >/dev/null 2>&1; then
  "$BUILD/server/lodglobe" build --grid /usr/share/ferret-vis/data/etopo5.cdf:ROSE --icosphere 7 --keep-isovalue 0 \
    --locks tiered --base-vertices 4000 --max-error 0.5 --curve-points 0 --out "$LOD" --quiet
fi
n=$("$BUILD/server/lodglobe" info --json "$LOD" | sed -n 's/^  "n": \([0-9]*\),*/\1/p')
m=$("$BUILD/server/lodglobe" info --json "$LOD" | sed -n 's/^  "m": \([0-9]*\),*/\1/p')
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
t0=$(date +%s.%N)
"$BUILD/web/refine_probe" "$LOD" "$WORK/base.bin" "$WORK/values.bin" "$n"
t1=$(date +%s.%N)
native=$(echo "($n - $m) / ($t1 - $t0)" | bc -l)
wasm_line=$(node "$(dirname "$0")/../../web/wasm/compare_wasm.mjs" "$BUILD/web/refiner.mjs" "$BUILD/web/refiner.wasm" \
  "$LOD" "$WORK/base.bin" "$WORK/values.bin" "$n" | tee /dev/stderr | grep "records/s")
wasm=$(echo "$wasm_line" | sed -n 's/.*: \([0-9]*\) records\/s.*/\1/p')
printf "\nbench_wasm — %s: %d records\n  native (refine_probe, incl. opening and Draco): %.0f records/s\n  wasm under node:                                  %s records/s\n  (target: >= 1 M records/s in wasm, >= 3 M native)\n" \
  "$(basename "$LOD")" "$((n - m))" "$native" "$wasm"
echo "file,records,native_records_per_s,wasm_records_per_s" >"$OUT/bench_wasm.csv"
echo "$(basename "$LOD"),$((n - m)),$native,$wasm" >>"$OUT/bench_wasm.csv"
