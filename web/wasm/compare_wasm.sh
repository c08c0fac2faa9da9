#!/usr/bin/env bash
# Builds a small ETOPO hierarchy natively, refines it natively and in WebAssembly (node), compares.
set -euo pipefail
LODGLOBE="$1" PROBE="$2" MJS="$3" WASM="$4"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
"$LODGLOBE" build --grid /usr/share/ferret-vis/data/etopo60.cdf:ROSE --icosphere 5 --keep-isovalue 0 \
  --locks tiered --base-vertices 500 --out "$WORK/s.lod" --quiet >/dev/null
"$LODGLOBE" build --grid /usr/share/ferret-vis/data/etopo60.cdf:ROSE --planar-random 3000 --keep-isovalue 0 \
  --out "$WORK/p.lod" --quiet >/dev/null
for f in s p; do
  n=$("$LODGLOBE" info --json "$WORK/$f.lod" | sed -n 's/^  "n": \([0-9]*\),*/\1/p')
  m=$("$LODGLOBE" info --json "$WORK/$f.lod" | sed -n 's/^  "m": \([0-9]*\),*/\1/p')
  counts="$m $(( (m + n) / 4 )) $(( (m + n) / 2 )) $n"
  # shellcheck disable=SC2086
  "$PROBE" "$WORK/$f.lod" "$WORK/$f.base" "$WORK/$f.bin" $counts
  # shellcheck disable=SC2086
  node "$(dirname "$0")/compare_wasm.mjs" "$MJS" "$WASM" "$WORK/$f.lod" "$WORK/$f.base" "$WORK/$f.bin" $counts
done
