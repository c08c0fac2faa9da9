#!/usr/bin/env bash
# Builds the libFuzzer targets with clang-14 (ASan + UBSan), makes their context and seed corpus
# from real data, replays tests/fuzz/regressions/, then fuzzes each target for SECONDS.
# Fails if any replay or fuzzing run reports a crash, leak, sanitizer error, timeout or OOM.
#
# Usage: tests/fuzz/run.sh BUILD_DIR LODGLOBE_BIN REFINE_PROBE_BIN SECONDS
# LODGLOBE_FUZZ_SECONDS in the environment overrides SECONDS (ctest passes a fixed 60).
# The main build uses GCC; libFuzzer needs clang, so this script compiles the Draco-free core
# sources itself instead of going through CMake.
set -euo pipefail

if [ $# -ne 4 ]; then
  echo "usage: $0 BUILD_DIR LODGLOBE_BIN REFINE_PROBE_BIN SECONDS" >&2
  exit 2
fi
BUILD_DIR="$1" LODGLOBE="$2" PROBE="$3" SECONDS_PER_TARGET="${LODGLOBE_FUZZ_SECONDS:-$4}"
SRC="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
HERE="$SRC/tests/fuzz"
OUT="$BUILD_DIR/fuzz"
mkdir -p "$OUT/obj"
OUT="$(cd "$OUT" && pwd)"
# Absolute, because the script changes directory.
LODGLOBE="$(realpath "$LODGLOBE")" PROBE="$(realpath "$PROBE")"

CXX="${LODGLOBE_FUZZ_CXX:-clang++-14}"
if ! command -v "$CXX" >/dev/null; then
  echo "fuzz: $CXX not found (deploy/install-deps.sh installs clang-14 and libclang-rt-14-dev)" >&2
  exit 1
fi
LAUNCH=()
command -v ccache >/dev/null && LAUNCH=(ccache)

# EIGEN_DONT_VECTORIZE as lodglobe_core defines it publicly (the same arithmetic as every build).
# -fno-sanitize-recover: a UBSan report must abort, or libFuzzer would count it as a pass.
COMMON=(-std=c++20 -O1 -g -fno-omit-frame-pointer -fno-sanitize-recover=undefined
        -DEIGEN_DONT_VECTORIZE -I"$SRC/codec/include" -I/usr/include/eigen3)
# The core gets coverage instrumentation without libFuzzer's main; the harnesses link it.
CORE_SAN=-fsanitize=fuzzer-no-link,address,undefined
LINK_SAN=-fsanitize=fuzzer,address,undefined

# The lodglobe_core sources (codec/CMakeLists.txt): no Draco, no OpenMesh, no CGAL.
CORE=(local_analysis refiner hierarchy position_grid stream lod_file icosphere sphere_lattice lattice_locator synthesis_pipeline)
# Plus the metadata's no-data mask parser (lodglobe_codec, but only nlohmann-json and headers).
CORE+=(validity_mask)
# Plus the grid layout and the GTX reader (lodglobe_codec, the standard library only) for fuzz_grid_gtx.
CORE+=(grid grid_gtx)

# Newest header the objects depend on: any change there rebuilds everything (simple and safe).
newest_header=$(find "$SRC/codec/include" "$SRC/codec/src" -name '*.hpp' -newer "$OUT/.stamp" 2>/dev/null | head -1 || true)
[ -f "$OUT/.stamp" ] || newest_header=always
needs() {  # needs OUTPUT INPUT...: true when OUTPUT is missing or older than an input or a header
  local out="$1"; shift
  [ -n "$newest_header" ] || [ ! -f "$out" ] && return 0
  for f in "$@"; do [ "$f" -nt "$out" ] && return 0; done
  return 1
}
# Compiles run in parallel (one per core) from a fixed directory: ccache hashes the working
# directory into -g builds, and ctest and a person start the script from different places.
cd "$OUT"
pids=()
compile() {  # compile SOURCE OBJECT SANITIZE_FLAG
  echo "fuzz: compiling ${1#"$SRC"/}"
  rm -f "$2"  # a failed compile must not leave an old object that would link
  "${LAUNCH[@]}" "$CXX" "${COMMON[@]}" "$3" -c "$1" -o "$2" &
  pids+=($!)
  # Explicit exits: set -e does not apply inside a function called from an && list.
  if [ "${#pids[@]}" -ge "$(nproc)" ]; then wait "${pids[0]}" || exit 1; pids=("${pids[@]:1}"); fi
}
objs=()
for s in "${CORE[@]}"; do
  o="$OUT/obj/$s.o"
  san=$CORE_SAN
  # The local least-squares solve (Eigen with its assertions on) takes no input bytes directly:
  # coverage feedback from its loops only slows the stream target ~5x without guiding mutations.
  # It keeps ASan and UBSan.
  [ "$s" = local_analysis ] && san=-fsanitize=address,undefined
  needs "$o" "$SRC/codec/src/$s.cpp" "$HERE/run.sh" && compile "$SRC/codec/src/$s.cpp" "$o" "$san"
  objs+=("$o")
done
TARGETS=(fuzz_lod_container fuzz_stream_decode fuzz_grid_gtx)
for t in "${TARGETS[@]}"; do
  # The harnesses also include tests/support/ headers (fuzz_grid_gtx: gtx_file.hpp).
  needs "$OUT/obj/$t.o" "$HERE/$t.cpp" "$HERE/run.sh" "$SRC"/tests/support/*.hpp && compile "$HERE/$t.cpp" "$OUT/obj/$t.o" "$LINK_SAN"
done
for p in "${pids[@]}"; do wait "$p" || exit 1; done
for t in "${TARGETS[@]}"; do
  if needs "$OUT/$t" "$OUT/obj/$t.o" "${objs[@]}"; then
    "$CXX" $LINK_SAN "$OUT/obj/$t.o" "${objs[@]}" -o "$OUT/$t"
  fi
done
touch "$OUT/.stamp"

# The context: a small real stream and its Draco-decoded base (refine_probe has Draco).
DATA="$OUT/data"
mkdir -p "$DATA"
LOD="$DATA/ctx.lod"
if [ ! -s "$LOD" ] || [ "$LODGLOBE" -nt "$LOD" ]; then
  "$LODGLOBE" build --grid /usr/share/ferret-vis/data/etopo20.cdf:ROSE --icosphere 3 --keep-isovalue 0 \
    --locks tiered --base-vertices 60 --chunk-records 64 --out "$LOD" >"$DATA/build.log" 2>&1 \
    || { cat "$DATA/build.log"; exit 1; }
  rm -f "$DATA/base.bin"
fi
if [ ! -s "$DATA/base.bin" ] || [ "$PROBE" -nt "$DATA/base.bin" ]; then
  # refine_probe needs a vertex count to refine to; the base count (m) is the cheapest.
  m=$("$LODGLOBE" info "$LOD" | sed -n 's/.*m = \([0-9]*\) (base).*/\1/p')
  [ -n "$m" ] || { echo "fuzz: cannot read m from lodglobe info" >&2; exit 1; }
  "$PROBE" "$LOD" "$DATA/base.bin" "$DATA/values.bin" "$m"
fi
export LODGLOBE_FUZZ_LOD="$LOD" LODGLOBE_FUZZ_BASE="$DATA/base.bin"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1${UBSAN_OPTIONS:+:$UBSAN_OPTIONS}"

# Seed corpora, made anew every run from the real file.
SEEDS="$OUT/seeds"
rm -rf "$SEEDS"
mkdir -p "$SEEDS/container" "$SEEDS/stream"
cp "$LOD" "$SEEDS/container/valid.lod"
# A file with a no-data mask in its metadata (sea-surface temperature: no data over land).
MASKED="$DATA/mask.lod"
if [ ! -s "$MASKED" ] || [ "$LODGLOBE" -nt "$MASKED" ]; then
  "$LODGLOBE" build --grid /usr/share/ferret-vis/data/coads_climatology.cdf:SST:6 --icosphere 2 --max-error 0.01 \
    --chunk-records 64 --out "$MASKED" >"$DATA/build-mask.log" 2>&1 || { cat "$DATA/build-mask.log"; exit 1; }
fi
cp "$MASKED" "$SEEDS/container/mask.lod"
size=$(stat -c %s "$LOD")
for keep in 0 8 55 56 200 $((size / 2)) $((size - 1)); do
  head -c "$keep" "$LOD" >"$SEEDS/container/truncated-$keep.lod"
done
# Single-byte flips in the header, the metadata, the index and the chunks.
for at in 8 16 24 28 32 60 $((size / 3)) $((size - 5)); do
  f="$SEEDS/container/flip-$at.lod"
  cp "$LOD" "$f"
  byte=$(od -An -tu1 -j "$at" -N1 "$LOD" | tr -d ' ')
  printf "$(printf '\\%03o' $(( (byte ^ 0x5A) & 255 )))" | dd of="$f" bs=1 seek="$at" conv=notrunc status=none
done
# The stream target writes its own seeds (each real chunk with selector and step bytes) because
# it already parses the file; LODGLOBE_FUZZ_WRITE_SEEDS makes it do that and exit.
LODGLOBE_FUZZ_WRITE_SEEDS="$SEEDS/stream" "$OUT/fuzz_stream_decode" >/dev/null 2>"$OUT/seeds.log" \
  || { cat "$OUT/seeds.log"; exit 1; }
# The GTX target writes small grids of each kind (global, regional, with no-data nodes, truncated).
mkdir -p "$SEEDS/gtx"
LODGLOBE_FUZZ_WRITE_SEEDS="$SEEDS/gtx" "$OUT/fuzz_grid_gtx" >/dev/null 2>"$OUT/seeds-gtx.log" \
  || { cat "$OUT/seeds-gtx.log"; exit 1; }

status=0
# Regressions: every input that once found a bug is replayed (libFuzzer runs file arguments once).
replay() {  # replay TARGET DIR
  local t="$1" dir="$2"
  [ -d "$dir" ] && [ -n "$(ls -A "$dir")" ] || return 0
  if "$OUT/$t" -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=1024 "$dir"/* >"$OUT/replay-$t.log" 2>&1; then
    echo "fuzz: $t replayed $(ls "$dir" | wc -l) regression inputs: ok"
  else
    echo "fuzz: $t FAILED on a regression input:"; tail -40 "$OUT/replay-$t.log"; status=1
  fi
}
replay fuzz_lod_container "$HERE/regressions/container"
replay fuzz_stream_decode "$HERE/regressions/stream"
replay fuzz_grid_gtx "$HERE/regressions/gtx"

run() {  # run TARGET SEEDDIR [SECONDS]
  local t="$1" corpus="$OUT/corpus-${1#fuzz_}" seconds="${3:-$SECONDS_PER_TARGET}"
  rm -rf "$corpus"
  cp -r "$2" "$corpus"
  mkdir -p "$OUT/artifacts"
  echo "fuzz: $t for ${seconds}s on $(ls "$corpus" | wc -l) seeds"
  if "$OUT/$t" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=1024 \
       -print_final_stats=1 -artifact_prefix="$OUT/artifacts/$t-" "$corpus" >"$OUT/$t.log" 2>&1; then
    echo "fuzz: $t: clean, $(grep -o 'stat::number_of_executed_units: *[0-9]*' "$OUT/$t.log" | grep -o '[0-9]*$') runs," \
         "$(grep -o 'cov: [0-9]*' "$OUT/$t.log" | tail -1)"
  else
    echo "fuzz: $t FOUND A PROBLEM (input saved under $OUT/artifacts/):"; tail -60 "$OUT/$t.log"; status=1
  fi
}
run fuzz_lod_container "$SEEDS/container"
run fuzz_stream_decode "$SEEDS/stream"
# A 40-byte header and a loop over the values: a third of the others' time covers it (its coverage
# stops growing within seconds).
run fuzz_grid_gtx "$SEEDS/gtx" $(( SECONDS_PER_TARGET < 20 ? SECONDS_PER_TARGET : SECONDS_PER_TARGET / 3 ))

if [ $status -eq 0 ]; then echo "fuzz: 3 passed, 0 failed"; else echo "fuzz: failures above"; fi
exit $status
