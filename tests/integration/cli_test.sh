#!/usr/bin/env bash
# End-to-end checks of the `lodglobe` command line on the real ETOPO data: build, info, extract,
# determinism, and every documented bad input giving one clear line and exit status 2.
set -uo pipefail
LODGLOBE="$1"
DATA=/usr/share/ferret-vis/data
source "$(dirname "${BASH_SOURCE[0]}")/checks.sh"
expect_exit2() {  # expect_exit2 NAME PATTERN ARGS...: exit 2 and one stderr line matching PATTERN
  local name="$1" pattern="$2"; shift 2
  "$LODGLOBE" "$@" >"$WORK/out" 2>"$WORK/err"
  local rc=$?
  local lines; lines=$(wc -l <"$WORK/err")
  if [ "$rc" -eq 2 ] && [ "$lines" -le 2 ] && grep -qiE "$pattern" "$WORK/err"; then
    pass=$((pass + 1))
  else
    echo "FAIL: $name (exit $rc, stderr: $(cat "$WORK/err"))"; failures=$((failures + 1))
  fi
}

# Build a small sphere from etopo60 and a planar set from etopo20.
"$LODGLOBE" build --grid "$DATA/etopo60.cdf:ROSE" --icosphere 4 --keep-isovalue 0 --locks tiered \
  --base-vertices 300 --out "$WORK/a.lod" >"$WORK/build.out" 2>&1
check "build sphere exits 0" [ $? -eq 0 ]
check "build prints a summary" grep -q "n = 2562, m = 300" "$WORK/build.out"
check "summary has rate and memory" grep -qE "removals/s.*peak memory" "$WORK/build.out"
cp "$WORK/a.lod" "$WORK/first.lod"
"$LODGLOBE" build --grid "$DATA/etopo60.cdf:ROSE" --icosphere 4 --keep-isovalue 0 --locks tiered \
  --base-vertices 300 --out "$WORK/a.lod" >/dev/null 2>&1
check "same input gives the same bytes" cmp -s "$WORK/a.lod" "$WORK/first.lod"
"$LODGLOBE" build --grid "$DATA/etopo20.cdf" --planar-random 2000 --seed 7 --window=-30,30,30,60 \
  --keep-isovalue 0 --out "$WORK/p.lod" >/dev/null 2>&1
check "build planar exits 0" [ $? -eq 0 ]

"$LODGLOBE" build --grid "$DATA/etopo60.cdf:ROSE" --icosphere 3 --cost l2 --cost-refresh lazy \
  --out "$WORK/lazy.lod" >/dev/null 2>&1
check "build --cost l2 --cost-refresh lazy exits 0" [ $? -eq 0 ]
"$LODGLOBE" info --json "$WORK/lazy.lod" >"$WORK/lazy.json"
check "its metadata names the cost and the refresh" grep -q '"cost_refresh": "lazy"' "$WORK/lazy.json"

# Sea-surface temperature: its missing cells (land) are filled for the hierarchy and recorded as a
# no-data mask that info reports; a planar set from the same grid says it carries none.
"$LODGLOBE" build --grid "$DATA/coads_climatology.cdf:SST:6" --icosphere 3 --max-error 0.01 --out "$WORK/sst.lod" >/dev/null 2>"$WORK/sst.err"
check "build SST exits 0" [ $? -eq 0 ]
check "info reports the no-data cells" bash -c "'$LODGLOBE' info '$WORK/sst.lod' | grep -qE 'no data +[0-9]+ of 16200 grid cells \([0-9.]+ %\) were missing.*mask 180 x 90, 2 x 2 deg'"
check "the metadata holds the mask" bash -c "'$LODGLOBE' info --json '$WORK/sst.lod' | python3 -c 'import json,sys; m=json.load(sys.stdin)[\"mask\"]; assert m[\"rows\"]==90 and m[\"cols\"]==180 and sum(m[\"runs\"])==16200 and m[\"missing_cells\"]>5000'"
check "ETOPO has no mask" bash -c "! '$LODGLOBE' info '$WORK/a.lod' | grep -q 'no data'"
"$LODGLOBE" extract "$WORK/sst.lod" --vertices 300 --out "$WORK/sst.json" >/dev/null 2>&1
check "extract json lists the no-data vertices" python3 -c "import json; j=json.load(open('$WORK/sst.json')); assert 0 < len(j['no_data']) < j['vertex_count'], len(j['no_data'])"
"$LODGLOBE" extract "$WORK/sst.lod" --vertices 300 --ascii --out "$WORK/sst.ply" >/dev/null 2>&1
check "extract ply carries a no_data property" grep -q "property uchar no_data" "$WORK/sst.ply"
"$LODGLOBE" extract "$WORK/sst.lod" --vertices 300 --out "$WORK/sst.glb" >/dev/null 2>&1
check "extract glb carries a _NO_DATA attribute" grep -qa '"_NO_DATA"' "$WORK/sst.glb"
check "an ETOPO glb has none" bash -c "'$LODGLOBE' extract '$WORK/a.lod' --vertices 300 --out '$WORK/a.glb' >/dev/null 2>&1 && ! grep -qa _NO_DATA '$WORK/a.glb'"
check "its vertices are removed first by default" bash -c "'$LODGLOBE' info '$WORK/sst.lod' | grep -q 'its vertices removed first'"
"$LODGLOBE" build --grid "$DATA/coads_climatology.cdf:SST:6" --icosphere 3 --max-error 0.01 --no-data-first off --out "$WORK/sst-off.lod" >/dev/null 2>&1
check "--no-data-first off: a mask, an ordinary order" bash -c "'$LODGLOBE' info '$WORK/sst-off.lod' | grep 'no data' | grep -vq 'removed first'"
expect_exit2 "--no-data-first not on/off" "no-data-first must be on or off" build --grid "$DATA/coads_climatology.cdf:SST:6" --icosphere 3 --no-data-first maybe --out "$WORK/x.lod"
"$LODGLOBE" build --grid "$DATA/coads_climatology.cdf:SST:6" --planar-random 500 --window=-60,0,0,50 --max-error 0.01 --out "$WORK/sstp.lod" >/dev/null 2>"$WORK/sstp.err"
check "a planar SST set carries the mask too" bash -c "'$LODGLOBE' info '$WORK/sstp.lod' | grep -q 'no data .*were missing'"
"$LODGLOBE" extract "$WORK/sstp.lod" --vertices 500 --out "$WORK/sstp.json" >/dev/null 2>&1
check "its JSON lists the no-data vertices (the window covers land)" python3 -c "import json; j=json.load(open('$WORK/sstp.json')); assert 0 < len(j['no_data']) < j['vertex_count'], len(j['no_data'])"

# EGM96 geoid heights from proj-data's GTX grid (read by the file's name), opened on the diverging map.
EGM96=/usr/share/proj/egm96_15.gtx
"$LODGLOBE" build --grid "$EGM96" --icosphere 3 --max-error 0.01 --out "$WORK/geoid.lod" >/dev/null 2>&1
check "build from a GTX grid exits 0" [ $? -eq 0 ]
"$LODGLOBE" info "$WORK/geoid.lod" >"$WORK/geoid.info"
check "info: the GTX source, its variable and units" grep -qE "source +$EGM96  variable height  units m" "$WORK/geoid.info"
check "info: the colour map the viewer opens it with" grep -qE "colour map +diverging" "$WORK/geoid.info"
check "a global GTX grid has no no-data mask" bash -c "! grep -q 'no data' '$WORK/geoid.info'"
"$LODGLOBE" extract "$WORK/geoid.lod" --fraction 1 --out "$WORK/geoid.json" >/dev/null 2>&1
check "its values are the geoid's (-107 .. 85 m, sd ~30 m)" python3 -c "
import json, statistics
v = json.load(open('$WORK/geoid.json'))['values']
assert -108 < min(v) < -60 and 40 < max(v) < 86, (min(v), max(v))
assert 20 < statistics.pstdev(v) < 40, statistics.pstdev(v)"
"$LODGLOBE" build --grid "$EGM96" --icosphere 3 --max-error 0.01 --colormap sequential --out "$WORK/geoid-seq.lod" >/dev/null 2>&1
check "--colormap overrides the GTX default" bash -c "'$LODGLOBE' info '$WORK/geoid-seq.lod' | grep -qE 'colour map +sequential'"
check "ETOPO names no colour map (the viewer chooses)" bash -c "! '$LODGLOBE' info '$WORK/a.lod' | grep -q 'colour map'"
expect_exit2 "a GTX grid with a variable" "GTX grid, which holds one field" build --grid "$EGM96:N" --icosphere 3 --out "$WORK/x.lod"
head -c 100000 "$EGM96" >"$WORK/cut.gtx"
expect_exit2 "a truncated GTX grid" "cut.gtx.*truncated" build --grid "$WORK/cut.gtx" --icosphere 3 --out "$WORK/x.lod"
cp "$EGM96" "$WORK/egm96.bin"
expect_exit2 "a GTX grid under another name" "as netCDF.*ends in .gtx" build --grid "$WORK/egm96.bin" --icosphere 3 --out "$WORK/x.lod"
expect_exit2 "--colormap unknown" "colormap must be topography, sequential or diverging" build --grid "$EGM96" --icosphere 3 --colormap jet --out "$WORK/x.lod"

# --unlock-below: the coastline locks hold down to 1,000 vertices, then every vertex competes.
"$LODGLOBE" build --grid "$DATA/etopo60.cdf:ROSE" --icosphere 4 --keep-isovalue 0 --locks tiered --unlock-below 1000 \
  --base-vertices 300 --out "$WORK/u.lod" >/dev/null 2>&1
check "build --unlock-below exits 0" [ $? -eq 0 ]
"$LODGLOBE" info --json "$WORK/u.lod" >"$WORK/u.json"
check "its metadata records unlock_below" grep -q '"unlock_below": 1000' "$WORK/u.json"
check "info says where the locks end" bash -c "'$LODGLOBE' info '$WORK/u.lod' | grep -q 'locks tiered (unlocked below 1000 vertices)'"
check "a different hierarchy from plain tiered" bash -c "! cmp -s '$WORK/u.lod' '$WORK/first.lod'"
"$LODGLOBE" build --grid "$DATA/etopo60.cdf:ROSE" --icosphere 4 --keep-isovalue 0 --locks tiered --unlock-below 2x \
  --base-vertices 300 --out "$WORK/u2.lod" >/dev/null 2>&1
locked=$("$LODGLOBE" info --json "$WORK/u2.lod" | python3 -c 'import json,sys; print(json.load(sys.stdin)["locks"]["locked"])' 2>/dev/null)
check "--unlock-below 2x: twice the locked count ($locked)" bash -c "'$LODGLOBE' info --json '$WORK/u2.lod' | grep -q '\"unlock_below\": $((2 * ${locked:-0}))'"

"$LODGLOBE" info "$WORK/a.lod" >"$WORK/info.out"
check "info names the data" grep -q "ROSE" "$WORK/info.out"
check "info gives n and m" grep -q "n = 2562 (full), m = 300 (base)" "$WORK/info.out"
"$LODGLOBE" info --json "$WORK/p.lod" >"$WORK/info.json"
check "info --json is JSON with the domain" grep -q '"domain": "plane"' "$WORK/info.json"

"$LODGLOBE" extract "$WORK/a.lod" --vertices 1000 --out "$WORK/m.ply" >/dev/null
check "extract writes a PLY" head -c 3 "$WORK/m.ply" | grep -q ply
check "extract PLY has 1000 vertices" grep -aq "element vertex 1000" "$WORK/m.ply"
check "extract PLY has the value property" grep -aq "property float value" "$WORK/m.ply"
"$LODGLOBE" extract "$WORK/a.lod" --vertices 1000 --subsample --ascii --out "$WORK/s.ply" >/dev/null
check "subsample ASCII PLY" grep -q "format ascii" "$WORK/s.ply"
"$LODGLOBE" extract "$WORK/a.lod" --fraction 1 --out "$WORK/full.ply" >/dev/null
check "extract full" grep -aq "element vertex 2562" "$WORK/full.ply"
"$LODGLOBE" extract "$WORK/a.lod" --fraction 1 --threads 1 --out "$WORK/full1.ply" >/dev/null
check "extract on one thread writes the same bytes as on two" cmp -s "$WORK/full.ply" "$WORK/full1.ply"
"$LODGLOBE" extract "$WORK/a.lod" --vertices 1000 --out "$WORK/m.drc" >/dev/null
check "extract .drc is Draco" bash -c "head -c 5 '$WORK/m.drc' | grep -q DRACO"
check "Debian's draco_decoder reads it" bash -c "draco_decoder -i '$WORK/m.drc' -o '$WORK/m-drc.ply' >/dev/null"
check "with 1000 vertices" grep -aq "element vertex 1000" "$WORK/m-drc.ply"
"$LODGLOBE" extract "$WORK/a.lod" --vertices 1000 --out "$WORK/m.glb" >/dev/null
check "extract .glb is glTF binary" bash -c "head -c 4 '$WORK/m.glb' | grep -q glTF"
"$LODGLOBE" extract "$WORK/a.lod" --vertices 1000 --draco-speed 0 --out "$WORK/m0.drc" >/dev/null
check "--draco-speed 0 decodes to the same 1000 vertices" bash -c "draco_decoder -i '$WORK/m0.drc' -o '$WORK/m0.ply' >/dev/null && grep -aq 'element vertex 1000' '$WORK/m0.ply'"
check "--draco-speed 0 is no larger than the default (6)" [ "$(stat -c %s "$WORK/m0.drc")" -le "$(stat -c %s "$WORK/m.drc")" ]
"$LODGLOBE" extract "$WORK/a.lod" --vertices 1000 --format json --out "$WORK/m.txt" >/dev/null
check "extract --format json" grep -q '"vertex_count":1000' "$WORK/m.txt"
"$LODGLOBE" extract "$WORK/a.lod" --error 0.5 --out "$WORK/e.ply" >/dev/null
check "extract --error picks a prefix from the error curve" grep -aq "element vertex" "$WORK/e.ply"
# A PLY written by extract builds again (mesh input path).
"$LODGLOBE" build --mesh "$WORK/full.ply" --out "$WORK/again.lod" --base-vertices 500 >/dev/null 2>&1
check "build from PLY" [ $? -eq 0 ]

expect_exit2 "missing file" "no such file|cannot open" build --grid /nonexistent.cdf --icosphere 3 --out "$WORK/x.lod"
expect_exit2 "not netCDF" "netcdf|not a" build --grid "$WORK/m.ply" --icosphere 3 --out "$WORK/x.lod"
expect_exit2 "unknown variable lists the available" "available: ROSE" build --grid "$DATA/etopo60.cdf:FOO" --icosphere 3 --out "$WORK/x.lod"
expect_exit2 "bad level" "level" build --grid "$DATA/etopo60.cdf" --icosphere 12 --out "$WORK/x.lod"
expect_exit2 "--unlock-below without locks" "there are none.*--keep-isovalue" build --grid "$DATA/etopo60.cdf" --icosphere 3 --unlock-below 100 --out "$WORK/x.lod"
expect_exit2 "negative --unlock-below" "unlock-below must be a vertex count" build --grid "$DATA/etopo60.cdf" --icosphere 3 --keep-isovalue 0 --unlock-below -5 --out "$WORK/x.lod"
expect_exit2 "--unlock-below not a number" "e.g. 2x.*got 'lots'" build --grid "$DATA/etopo60.cdf" --icosphere 3 --keep-isovalue 0 --unlock-below lots --out "$WORK/x.lod"
expect_exit2 "no input" "exactly one" build --out "$WORK/x.lod"
expect_exit2 "draco speed out of range" "out of range.*0 \(smallest\)" extract "$WORK/a.lod" --vertices 1000 --draco-speed 11 --out "$WORK/x.drc"
expect_exit2 "draco speed for a PLY" "applies to drc and glb" extract "$WORK/a.lod" --vertices 1000 --draco-speed 3 --out "$WORK/x.ply"
expect_exit2 "threads other than 1 or 2" "threads 3 is not supported: give 1" extract "$WORK/a.lod" --vertices 1000 --threads 3 --out "$WORK/x.ply"
expect_exit2 "position bits past float precision" "at most 22" build --grid "$DATA/etopo60.cdf" --icosphere 3 --position-bits 24 --out "$WORK/x.lod"
expect_exit2 "bad cost" "cost" build --grid "$DATA/etopo60.cdf" --icosphere 2 --cost fancy --out "$WORK/x.lod"
expect_exit2 "bad cost refresh" "cost refresh.*eager or lazy" build --grid "$DATA/etopo60.cdf" --icosphere 2 --cost l2 --cost-refresh sometimes --out "$WORK/x.lod"
expect_exit2 "bad K" "k" build --grid "$DATA/etopo60.cdf" --icosphere 2 --k 0 --out "$WORK/x.lod"
expect_exit2 "N out of range says the range" "valid is 300 .*2562" extract "$WORK/a.lod" --vertices 10 --out "$WORK/x.ply"
expect_exit2 "unknown output format" "format" extract "$WORK/a.lod" --vertices 400 --out "$WORK/x.obj"
expect_exit2 "N too large" "out of range" extract "$WORK/a.lod" --vertices 999999 --out "$WORK/x.ply"
expect_exit2 "unknown subcommand" "subcommand|extras|not expected" frobnicate
head -c 1000 "$WORK/a.lod" >"$WORK/trunc.lod"
expect_exit2 "truncated hierarchy" "truncated|checksum|corrupt" info "$WORK/trunc.lod"
cp "$WORK/a.lod" "$WORK/flip.lod"; printf '\x55' | dd of="$WORK/flip.lod" bs=1 seek=5000 conv=notrunc 2>/dev/null
expect_exit2 "corrupted hierarchy" "CRC mismatch" extract "$WORK/flip.lod" --vertices 400 --out "$WORK/x.ply"
expect_exit2 "not a hierarchy" "wrong magic|not a lodglobe" info "$DATA/etopo60.cdf"
check "no partial output file left" [ ! -e "$WORK/x.lod" ]

echo "cli: $pass passed, $failures failed"
[ "$failures" -eq 0 ]
