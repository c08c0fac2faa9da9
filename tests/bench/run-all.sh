#!/usr/bin/env bash
# Runs both benchmarks at full size (the paper's sizes) and leaves the tables, CSV files and plots in
# BUILD_DIR/bench/. `make bench` calls this after building.
#   tests/bench/run-all.sh [BUILD_DIR]        (default: build)
#   BENCH_QUICK=1 tests/bench/run-all.sh ...  small sizes, a few minutes: for checking the pipeline
# Full size takes about an hour and a half on one core, most of it the K = 3 builds with the detail
# and l2 costs in bench_rd's parameter table (every cost refresh solves a local problem there).
set -euo pipefail

BUILD_DIR=${1:-build}
BIN="$BUILD_DIR/tests/bench"
OUT="$BUILD_DIR/bench"
GRID=${ETOPO:-/usr/share/ferret-vis/data/etopo5.cdf}:ROSE

for exe in bench_rd bench_build bench_size bench_mesh_steps bench_decode bench_serve; do
  if [[ ! -x "$BIN/$exe" ]]; then
    echo "run-all.sh: $BIN/$exe not found; build first (make build, or cmake --build $BUILD_DIR)" >&2
    exit 2
  fi
done
if [[ ! -r "${GRID%:ROSE}" ]]; then
  echo "run-all.sh: ${GRID%:ROSE} not readable; install ferret-datasets (make deps)" >&2
  exit 2
fi
mkdir -p "$OUT"

if [[ -n "${BENCH_QUICK:-}" ]]; then
  RD_FLAGS=(--level 6 --planar-n 5000 --param-level 5 --param-planar-n 2000)
  BUILD_FLAGS=(--levels 5,6,7)
else
  RD_FLAGS=()
  BUILD_FLAGS=()
fi

echo "== bench_rd (tables also in $OUT/bench_rd.txt)"
"$BIN/bench_rd" "$OUT" --grid "$GRID" "${RD_FLAGS[@]}" | tee "$OUT/bench_rd.txt"
echo
echo "== bench_build (tables also in $OUT/bench_build.txt)"
"$BIN/bench_build" "$OUT" --grid "$GRID" "${BUILD_FLAGS[@]}" | tee "$OUT/bench_build.txt"
echo
echo "== bench_size (tables also in $OUT/bench_size.txt)"
if [[ -n "${BENCH_QUICK:-}" ]]; then SIZE_FLAGS=(--level 6 --planar-n 5000); else SIZE_FLAGS=(); fi
"$BIN/bench_size" "$OUT" --grid "$GRID" "${SIZE_FLAGS[@]}" | tee "$OUT/bench_size.txt"
echo
echo "== bench_mesh_steps (also in $OUT/bench_mesh_steps.txt)"
# The level-8 sphere bench_size just wrote (level 6 with BENCH_QUICK): a cold /mesh at 100,000
# vertices (at most the file's n - 1), step by step.
STEPS_LOD=$(ls "$OUT"/bench_size_sphere-l*.lod 2>/dev/null | grep -v -e exact -e 16bit -e seeded | head -1)
if [[ -n "$STEPS_LOD" ]]; then
  "$BIN/bench_mesh_steps" "$OUT" --lod "$STEPS_LOD" --vertices 100000 --repeat 5 | tee "$OUT/bench_mesh_steps.txt"
else
  echo "run-all.sh: no bench_size sphere .lod in $OUT; bench_mesh_steps skipped"
fi
echo
echo "== bench_decode (also in $OUT/bench_decode.txt)"
# bench_size's streams (the default, the l2 cost at K = 1 as the demo's, the planar set): one
# thread against two, alternating.
DECODE_LODS=()
for f in "$OUT"/bench_size_sphere-l*.lod "$OUT"/bench_size_planar-*.lod; do
  case "$f" in *exact*|*16bit*|*planar-*-l2*) continue ;; esac
  [[ -f "$f" ]] && DECODE_LODS+=("$f")
done
if [[ ${#DECODE_LODS[@]} -gt 0 ]]; then
  "$BIN/bench_decode" "$OUT" "${DECODE_LODS[@]}" --repeat 3 | tee "$OUT/bench_decode.txt"
else
  echo "run-all.sh: no bench_size .lod in $OUT; bench_decode skipped"
fi
echo
echo "== bench_wasm (also in $OUT/bench_wasm.txt)"
bash "$(dirname "$0")/bench_wasm.sh" "$BUILD_DIR" 2>/dev/null | tee "$OUT/bench_wasm.txt"
echo
echo "== bench_serve (tables also in $OUT/bench_serve.txt)"
# ETOPO5 on the level-7 icosphere (163,842 vertices, ~1.3 MB): built once, kept in $OUT.
SERVE_LOD="$OUT/bench_serve-etopo5-l7.lod"
if [[ ! -s "$SERVE_LOD" ]]; then
  "$BUILD_DIR/server/lodglobe" build --grid "$GRID" --icosphere 7 --keep-isovalue 0 --locks tiered \
    --base-vertices 2000 --quiet --out "$SERVE_LOD"
fi
"$BIN/bench_serve" "$OUT" --lodglobe "$BUILD_DIR/server/lodglobe" --lod "$SERVE_LOD" | tee "$OUT/bench_serve.txt"
echo
echo "== bench_web (tables also in $OUT/bench_web.txt)"
# The browser client in headless Chromium: ETOPO5 level 8 (level 6 when quick), built once, kept in $OUT.
if [[ -d "$BUILD_DIR/web/dist" && -x /usr/bin/chromium ]]; then
  node "$(dirname "$0")/bench_web.mjs" --lodglobe "$BUILD_DIR/server/lodglobe" --web "$BUILD_DIR/web/dist" \
    --chromium /usr/bin/chromium --out "$OUT" --level "${BENCH_QUICK:+6}${BENCH_QUICK:-8}" | tee "$OUT/bench_web.txt"
else
  echo "run-all.sh: bench_web skipped ($BUILD_DIR/web/dist or /usr/bin/chromium missing: make deps, make build)"
fi
echo
echo "run-all.sh: results in $OUT"
