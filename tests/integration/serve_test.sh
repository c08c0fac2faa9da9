#!/usr/bin/env bash
# `lodglobe serve` end to end over real sockets on 127.0.0.1: the HTTP API with curl, the WebSocket
# stream with serve_client (decoded and compared with LodDataset::mesh_at), limits, bad input,
# path traversal, slowloris, max connections, environment variables, SIGTERM.
#   serve_test.sh LODGLOBE SERVE_CLIENT
set -uo pipefail
LODGLOBE="$1"
CLIENT="$2"
DATA=/usr/share/ferret-vis/data
source "$(dirname "${BASH_SOURCE[0]}")/checks.sh"
# get URL [curl args...]: body in $WORK/body, headers in $WORK/headers, status in $code
get() {
  local url="$1"; shift
  rm -f "$WORK/body" "$WORK/headers"
  code=$(curl -s -o "$WORK/body" -D "$WORK/headers" -w '%{http_code}' "$@" "$URL${url#/}")
}
header() { grep -i "^$1:" "$WORK/headers" | head -1 | cut -d' ' -f2- | tr -d '\r'; }
is_error_json() {  # the body is {"error": ..., "detail": ...}
  grep -q '"error":' "$WORK/body" && grep -q '"detail":' "$WORK/body"
}
# start_server LOG [args...]: sets SPID and URL once it listens and is ready
start_server() {
  local log="$1"; shift
  "$LODGLOBE" serve "$@" >"$log.out" 2>"$log" &
  SPID=$!
  PIDS+=("$SPID")
  for _ in $(seq 100); do
    URL=$(sed -n 's/^lodglobe serve: listening on //p' "$log.out")
    [ -n "$URL" ] && curl -sf "${URL}readyz" >/dev/null && return 0
    sleep 0.1
  done
  echo "FAIL: server did not start: $(cat "$log")"; exit 1
}
# stop_server PID SECONDS: SIGTERM, exit status 0 within SECONDS
stop_server() {
  local pid="$1" limit="$2" t0 rc
  t0=$(date +%s.%N)
  kill -TERM "$pid"
  wait "$pid"; rc=$?
  local dt; dt=$(echo "$(date +%s.%N) - $t0" | bc)
  echo "  SIGTERM: exit $rc after ${dt} s"
  [ "$rc" -eq 0 ] && [ "$(echo "$dt < $limit" | bc)" -eq 1 ]
}

# A tiny data set (etopo20 on the level-5 icosphere), a broken file beside it, a web root.
mkdir -p "$WORK/data" "$WORK/web/js"
"$LODGLOBE" build --grid "$DATA/etopo20.cdf" --icosphere 5 --keep-isovalue 0 --base-vertices 500 \
  --chunk-records 1024 --quiet --out "$WORK/data/tiny.lod" >/dev/null 2>&1 ||
  "$LODGLOBE" build --grid "$DATA/etopo20.cdf" --icosphere 5 --keep-isovalue 0 --base-vertices 500 \
    --quiet --out "$WORK/data/tiny.lod" >/dev/null
check "build the tiny data set" test -s "$WORK/data/tiny.lod"
# A data set whose base mesh (93 KB) is larger than the socket takes in one go on a fresh
# connection (tiny.lod's frames are all small): its frame's payload is sent from the file from an
# offset into it (server/http/net.cpp, send_frame_part).
"$LODGLOBE" build --grid "$DATA/etopo20.cdf" --icosphere 6 --base-vertices 12000 --quiet --out "$WORK/data/bigbase.lod" >/dev/null
BIGBASE=$("$LODGLOBE" info "$WORK/data/bigbase.lod" | sed -n 's/^ *base mesh *\([0-9]*\) bytes.*/\1/p')
check "the big-base data set's base is over 64 KiB ($BIGBASE bytes)" [ "${BIGBASE:-0}" -gt 65536 ]
echo "not a lod file" >"$WORK/data/broken.lod"
echo '<!doctype html><title>globe</title>' >"$WORK/web/index.html"
echo 'export const x = 1;' >"$WORK/web/js/app.mjs"
printf '\0asm\1\0\0\0' >"$WORK/web/refiner.wasm"
echo 'secret' >"$WORK/secret.txt"
ln -s "$WORK/secret.txt" "$WORK/web/link.txt"

LODGLOBE_WARM=1 start_server "$WORK/log" --data "$WORK/data" --listen 127.0.0.1:0 --web "$WORK/web" --threads 2 \
  --request-timeout 1 --shutdown-timeout 3 --cache-mb 16
MAIN_PID=$SPID
HOST=127.0.0.1
PORT=$(echo "$URL" | sed 's/.*:\([0-9]*\)\/$/\1/')
echo "server at $URL"

get /healthz; check "healthz 200" [ "$code" = 200 ]
get /readyz; check "readyz 200 when loaded" [ "$code" = 200 ]
check "the broken file is logged with the reason" bash -c "grep '\"status\":\"skipped\"' '$WORK/log' | grep broken.lod | grep -q '\"reason\"'"
get /api/v1/datasets
check "list: 200 JSON" [ "$code" = 200 ]
check "list has tiny, not broken" bash -c "grep -q '\"id\":\"tiny\"' '$WORK/body' && ! grep -q broken '$WORK/body'"
get /api/v1/datasets/tiny
check "detail 200" [ "$code" = 200 ]
check "detail has the error curve" grep -q '"error_curve":\[{' "$WORK/body"

N=$(sed 's/.*"n":\([0-9]*\).*/\1/' "$WORK/body")
M=$(sed 's/.*"m":\([0-9]*\).*/\1/' "$WORK/body")
echo "  tiny: n = $N, m = $M"

# The background warm-up (--warm, here from LODGLOBE_WARM): each data set's values at n decoded into the
# /mesh cache once, logged; compare mode's first request (format=values at n, gzip as browsers send
# it) is then a cache hit: hits + 1, misses unchanged.
warmed() { grep '"type":"warm"' "$WORK/log" | grep -q '"dataset":"tiny"'; }
for _ in $(seq 100); do warmed && break; sleep 0.1; done
check "warm: the values at n decoded in the background, logged" bash -c \
  "grep '\"type\":\"warm\"' '$WORK/log' | grep '\"dataset\":\"tiny\"' | grep -q '\"bytes\":[1-9]'"
metric() { curl -s "${URL}metrics" | sed -n "s/^$1 //p"; }
hits0=$(metric lodglobe_mesh_cache_hits_total); misses0=$(metric lodglobe_mesh_cache_misses_total)
get "/api/v1/datasets/tiny/mesh?vertices=$N&format=values" -H 'Accept-Encoding: gzip'
hits1=$(metric lodglobe_mesh_cache_hits_total); misses1=$(metric lodglobe_mesh_cache_misses_total)
check "warm: compare mode's first request is a cache hit ($hits0 -> $hits1 hits, $misses0 -> $misses1 misses)" \
  bash -c "[ $code = 200 ] && [ $hits1 -eq $((hits0 + 1)) ] && [ $misses1 -eq $misses0 ]"
get /api/v1/datasets/nope
check "unknown id: 404 JSON" bash -c "[ $code = 404 ] && grep -q '\"error\"' '$WORK/body' && grep -q 'served: bigbase, tiny' '$WORK/body'"
get /api/v1/nothing; check "unknown API path: 404" [ "$code" = 404 ]

# /mesh = lodglobe extract, byte for byte. After the middle count, the next ones start at the chunk
# boundary it kept (keyframes.hpp), the last from its own.
for V in "$M" $(((M + N) / 2)) $(((M + N) / 2 + 1)) $(((M + N) / 2 - 1)) "$N"; do
  "$LODGLOBE" extract "$WORK/data/tiny.lod" --vertices "$V" --out "$WORK/x-$V.ply" >/dev/null
  get "/api/v1/datasets/tiny/mesh?vertices=$V&format=ply"
  check "mesh ply at $V: 200" [ "$code" = 200 ]
  check "mesh ply at $V equals lodglobe extract" cmp -s "$WORK/body" "$WORK/x-$V.ply"
  "$LODGLOBE" extract "$WORK/data/tiny.lod" --vertices "$V" --out "$WORK/x-$V.drc" >/dev/null
  get "/api/v1/datasets/tiny/mesh?vertices=$V&format=drc"
  check "mesh drc at $V equals lodglobe extract" cmp -s "$WORK/body" "$WORK/x-$V.drc"
done
get "/api/v1/datasets/tiny/mesh?vertices=$M&format=values"
check "mesh values: 8 bytes per vertex, octet-stream" bash -c "[ $code = 200 ] && [ \$(stat -c %s '$WORK/body') = $((8 * M)) ] && grep -qi 'content-type: application/octet-stream' '$WORK/headers'"
# glTF from /mesh passes the Khronos validator (uncompressed: fully, no warning; Draco: see
# tests/tools/validate_gltf.sh for what the validator can check).
TOOLS="$(cd "$(dirname "$0")/../tools" && pwd)"
get "/api/v1/datasets/tiny/mesh?vertices=$M&format=glb-raw"
cp "$WORK/body" "$WORK/m-raw.glb"
check "mesh glb-raw: model/gltf-binary" grep -qi "content-type: model/gltf-binary" "$WORK/headers"
check "mesh glb-raw passes gltf-validator" node "$TOOLS/validate-gltf.js" --strict "$WORK/m-raw.glb"
get "/api/v1/datasets/tiny/mesh?vertices=$N&format=glb"
cp "$WORK/body" "$WORK/m.glb"
check "mesh glb (Draco) passes gltf-validator" node "$TOOLS/validate-gltf.js" "$WORK/m.glb"
get "/api/v1/datasets/tiny/mesh?vertices=$M&format=ply"
check "mesh Content-Length" [ "$(header Content-Length)" = "$(stat -c %s "$WORK/x-$M.ply")" ]
check "mesh Content-Type" [ -n "$(header Content-Type)" ]
ETAG=$(header ETag)
check "mesh ETag" [ -n "$ETAG" ]
get "/api/v1/datasets/tiny/mesh?vertices=$M&format=ply" -H "If-None-Match: $ETAG"
check "If-None-Match: 304" [ "$code" = 304 ]
check "304 has no body" [ ! -s "$WORK/body" ]
get "/api/v1/datasets/tiny/mesh?vertices=$M&format=ply" -H "Accept-Encoding: gzip"
check "gzip on request" [ "$(header Content-Encoding)" = gzip ]
check "gzip body decodes to the PLY" bash -c "gzip -dc '$WORK/body' | cmp -s - '$WORK/x-$M.ply'"
get "/api/v1/datasets/tiny/mesh?vertices=$M&format=json" --compressed
check "json mesh: 200, decoded by curl" bash -c "[ $code = 200 ] && grep -q '\"vertex_count\":$M' '$WORK/body'"
get "/api/v1/datasets/tiny/mesh?fraction=0.5&format=ply"
check "fraction: 200 and the count in a header" bash -c "[ $code = 200 ] && [ -n '$(header X-Lodglobe-Vertices)' ]"
get "/api/v1/datasets/tiny/mesh?error=0.05&format=ply"
check "error target: 200" [ "$code" = 200 ]
get "/api/v1/datasets/tiny/mesh?vertices=3&format=ply"
check "vertices out of range: 400 with the valid range" bash -c "[ $code = 400 ] && grep -q '$M (base) to $N (full)' '$WORK/body'"
get "/api/v1/datasets/tiny/mesh?vertices=abc"; check "vertices not a number: 400" [ "$code" = 400 ]
get "/api/v1/datasets/tiny/mesh?vertices=$M&format=obj"
check "unknown format: 400 listing the formats" bash -c "[ $code = 400 ] && grep -q 'ply' '$WORK/body'"
get "/api/v1/datasets/tiny/mesh?format=ply"; check "no target: 400" [ "$code" = 400 ]
get "/api/v1/datasets/tiny/mesh?vertices=$M&fraction=1"; check "two targets: 400" [ "$code" = 400 ]
get "/api/v1/datasets/tiny/mesh?vertices=$M&colour=red"; check "unknown parameter: 400" bash -c "[ $code = 400 ] && $(declare -f is_error_json); WORK='$WORK' is_error_json"

# The immutable pieces.
get /api/v1/datasets/tiny/base
check "base: 200" [ "$code" = 200 ]
check "base: immutable" [ "$(header Cache-Control)" = "public, max-age=31536000, immutable" ]
BETAG=$(header ETag)
check "base: strong ETag" bash -c "[[ '$BETAG' == '\"'* ]]"
BSIZE=$(stat -c %s "$WORK/body")
get /api/v1/datasets/tiny/base -H "If-None-Match: $BETAG"; check "base: 304" [ "$code" = 304 ]
get /api/v1/datasets/tiny/base -H "Range: bytes=0-9"
check "base: Range 206" bash -c "[ $code = 206 ] && [ \$(stat -c %s '$WORK/body') = 10 ]"
check "base: Content-Range" [ "$(header Content-Range)" = "bytes 0-9/$BSIZE" ]
get /api/v1/datasets/tiny/base -H "Range: bytes=-5"
check "base: suffix Range" bash -c "[ $code = 206 ] && [ \$(stat -c %s '$WORK/body') = 5 ]"
get /api/v1/datasets/tiny/base -H "Range: bytes=99999999-"
check "base: unsatisfiable Range 416" bash -c "[ $code = 416 ] && [ '$(header Content-Range)' = 'bytes */$BSIZE' ]"
get /api/v1/datasets/tiny/chunks/0
check "chunk 0: 200 immutable" bash -c "[ $code = 200 ] && [ '$(header Cache-Control)' = 'public, max-age=31536000, immutable' ]"
get /api/v1/datasets/tiny/chunks/0 -H "Range: bytes=4-"
check "chunk 0: open Range 206" [ "$code" = 206 ]
get /api/v1/datasets/tiny/chunks/99999; check "chunk out of range: 404" [ "$code" = 404 ]
get /api/v1/datasets/tiny/chunks/x; check "chunk not a number: 400" [ "$code" = 400 ]
get "/api/v1/datasets/tiny/chunks/0?v=deadbeef"; check "stale version: 404" [ "$code" = 404 ]
get /api/v1/datasets/tiny/stream; check "stream without upgrade: 426" [ "$code" = 426 ]

# Methods and limits.
get /api/v1/datasets -X DELETE
check "DELETE: 405 with Allow" bash -c "[ $code = 405 ] && [ '$(header Allow)' = 'GET, HEAD' ]"
get /api/v1/datasets -I; check "HEAD: 200" [ "$code" = 200 ]
get /healthz -H "X-Big: $(head -c 12000 /dev/zero | tr '\0' a)"
check "oversize header: 431 JSON" bash -c "[ $code = 431 ] && grep -q '\"error\"' '$WORK/body'"
head -c 40000 /dev/zero | tr '\0' a >"$WORK/big"
get /healthz -X POST -H "Expect:" --data-binary @"$WORK/big"
check "oversize body: 413 JSON" bash -c "[ $code = 413 ] && grep -q '\"error\"' '$WORK/body'"

# Static files.
get /; check "index at /" bash -c "[ $code = 200 ] && [[ '$(header Content-Type)' == text/html* ]]"
get /js/app.mjs; check ".mjs is text/javascript" bash -c "[[ '$(header Content-Type)' == text/javascript* ]]"
get /refiner.wasm; check ".wasm is application/wasm" [ "$(header Content-Type)" = application/wasm ]
get /missing.js; check "missing static: 404 JSON" bash -c "[ $code = 404 ] && grep -q '\"error\"' '$WORK/body'"
for p in "/../secret.txt" "/js/../../secret.txt" "/%2e%2e/secret.txt" "/js/%2E%2E/%2e%2e/secret.txt" "/..%2fsecret.txt" "/link.txt" "/%5c..%5csecret.txt"; do
  get "$p" --path-as-is
  check "path traversal refused: $p ($code)" bash -c "[ $code != 200 ] && ! grep -q secret '$WORK/body'"
done
printf 'GET /../secret.txt HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n' >"$WORK/raw"
check "raw ../ request refused" bash -c "! curl -s --path-as-is '${URL}../secret.txt' | grep -q secret"

# The stream, decoded and compared with mesh_at.
"$CLIENT" stream-checks "$HOST" "$PORT" tiny "$WORK/data/tiny.lod" >"$WORK/ws.out" 2>&1
rc=$?
check "websocket stream checks ($(tail -1 "$WORK/ws.out"))" [ $rc -eq 0 ]
grep FAIL "$WORK/ws.out"
"$CLIENT" stream "$HOST" "$PORT" bigbase "$WORK/data/bigbase.lod" >"$WORK/big.out" 2>&1
rc=$?
check "a base over 64 KiB streams and decodes ($(tail -1 "$WORK/big.out"))" [ $rc -eq 0 ]
grep FAIL "$WORK/big.out"
WSH=(-H "Connection: Upgrade" -H "Upgrade: websocket" -H "Sec-WebSocket-Version: 13" -H "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==")
get /api/v1/datasets/nope/stream "${WSH[@]}"
check "stream of an unknown id: 404 JSON, no upgrade" bash -c "[ $code = 404 ] && grep -q '\"error\"' '$WORK/body'"
get "/api/v1/datasets/tiny/stream?vertices=1" "${WSH[@]}"
check "stream with a bad target: 400 with the valid range" bash -c "[ $code = 400 ] && grep -q '(base) to' '$WORK/body'"
"$CLIENT" slowloris "$HOST" "$PORT" 2.5 >"$WORK/slow.out" 2>&1
rc=$?
check "slowloris cut off after the request timeout ($(cat "$WORK/slow.out"))" [ $rc -eq 0 ]

get /metrics
check "metrics: requests by route and status" grep -q 'lodglobe_http_requests_total{route="mesh",status="200"}' "$WORK/body"
check "metrics: latency histogram" grep -q 'lodglobe_http_request_duration_seconds_bucket{route="mesh",le="+Inf"}' "$WORK/body"
check "metrics: cache hits and misses" bash -c "grep -q '^lodglobe_mesh_cache_hits_total [1-9]' '$WORK/body' && grep -q '^lodglobe_mesh_cache_misses_total [1-9]' '$WORK/body'"
check "metrics: websocket sessions and records" bash -c "grep -q '^lodglobe_ws_sessions_open ' '$WORK/body' && grep -q '^lodglobe_ws_records_sent_total [1-9]' '$WORK/body'"
check "log: one JSON line per request" bash -c "grep '\"type\":\"http\"' '$WORK/log' | grep -q '\"route\":\"mesh\"'"
check "log: one JSON line per session" bash -c "grep '\"type\":\"ws\"' '$WORK/log' | grep -q '\"close_code\":1009'"

# A corpus of hostile requests over raw sockets: each gets a 4xx status (or the connection is
# closed for garbage that is not HTTP), the server never hangs on one, and a normal client is served
# during and after.
# raw_status REQUEST: sends the bytes (backslash escapes as in printf %b) and prints the response's status code, or
# "closed" when the server closed without a response; bounded by 4 s.
raw_status() {
  timeout 4 bash -c 'exec 3<>/dev/tcp/'"$HOST"'/'"$PORT"'; printf "%b" "$1" >&3; IFS= read -r line <&3 || { echo closed; exit 0; }; echo "$line" | cut -d" " -f2' _ "$1" 2>/dev/null || echo timeout
}
hostile_ok=0; hostile_total=0
hostile() {  # hostile NAME REQUEST EXPECTED-REGEX
  local got; got=$(raw_status "$2" | tr -d '\r')
  hostile_total=$((hostile_total + 1))
  if [[ "$got" =~ ^($3)$ ]]; then hostile_ok=$((hostile_ok + 1)); else echo "FAIL: hostile request '$1': got '$got', want $3"; failures=$((failures + 1)); fi
}
( for _ in $(seq 40); do curl -s -o /dev/null -w '%{http_code}\n' "${URL}healthz"; sleep 0.05; done >"$WORK/during" ) &
DURING=$!
H='Host: x\r\nConnection: close\r\n'
A=/api/v1/datasets/tiny
for m in PUT POST DELETE PATCH OPTIONS TRACE CONNECT FOO; do hostile "method $m" "$m $A HTTP/1.1\r\n$H\r\n" "405|400"; done
for t in "/api/v1/datasets/%zz" "/api/v1/datasets/%" "/api/v1/datasets/ti%00ny" "/%2e%2e/%2e%2e/etc/passwd" "/..%c0%af../etc/passwd" "/api/v1/datasets/tiny/../../../etc/passwd" "/api/v1/datasets/%2e%2e" "/\\\\..\\\\..\\\\etc\\\\passwd"; do
  hostile "target $t" "GET $t HTTP/1.1\r\n$H\r\n" "400|403|404"
done
for v in -1 0 1 2 abc 1e3 NaN nan inf -inf 1.5 99999999999999999999 18446744073709551617 "%20" "" 0x10 "1;2" 299; do
  hostile "vertices=$v" "GET $A/mesh?vertices=$v&format=ply HTTP/1.1\r\n$H\r\n" "400"
done
for q in "fraction=2" "fraction=-0.1" "fraction=NaN" "error=-1" "error=abc" "vertices=400&format=obj" "vertices=400&format=" "vertices=400&vertices=500" "format=ply" "vertices=400&fraction=0.5&error=0.1"; do
  hostile "mesh?$q" "GET $A/mesh?$q HTTP/1.1\r\n$H\r\n" "400"
done
for id in "nope" "tiny.lod" "..%2Ftiny" "TINY" "tiny%20" "$(head -c 300 /dev/zero | tr '\0' x)"; do
  hostile "dataset id $id" "GET /api/v1/datasets/$id HTTP/1.1\r\n$H\r\n" "404|400|431"
done
hostile "chunk -1" "GET $A/chunks/-1 HTTP/1.1\r\n$H\r\n" "400|404"
hostile "chunk 99999999999" "GET $A/chunks/99999999999 HTTP/1.1\r\n$H\r\n" "400|404"
hostile "bad range" "GET $A/chunks/0 HTTP/1.1\r\nRange: bytes=999999-\r\n$H\r\n" "416"
hostile "garbage range" "GET $A/chunks/0 HTTP/1.1\r\nRange: lines=a-b\r\n$H\r\n" "200|400|416"
hostile "HTTP/0.9" "GET /healthz\r\n\r\n" "400|closed"
hostile "HTTP/2.0 line" "GET /healthz HTTP/2.0\r\n$H\r\n" "400|505|closed"
hostile "no host, bad version" "GET /healthz HTTP/9.9\r\n\r\n" "400|505|closed"
hostile "binary garbage" '\x16\x03\x01\x02\x00\x01\x00\x01\xfc\x03\x03' "400|closed"
hostile "header without colon" "GET /healthz HTTP/1.1\r\nHost x\r\n\r\n" "400|closed"
hostile "negative content-length" "POST /healthz HTTP/1.1\r\nContent-Length: -5\r\n$H\r\n" "400|405|closed"
hostile "huge content-length" "POST /healthz HTTP/1.1\r\nContent-Length: 99999999999999\r\n$H\r\n" "413|400|closed"
hostile "bad chunked body" "POST /healthz HTTP/1.1\r\nTransfer-Encoding: chunked\r\n$H\r\nzz\r\n" "400|405|413|closed"
hostile "websocket: wrong version" "GET $A/stream HTTP/1.1\r\nConnection: Upgrade\r\nUpgrade: websocket\r\nSec-WebSocket-Version: 8\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n$H\r\n" "400|426"
hostile "websocket: no key" "GET $A/stream HTTP/1.1\r\nConnection: Upgrade\r\nUpgrade: websocket\r\nSec-WebSocket-Version: 13\r\n$H\r\n" "400|426"
hostile "websocket: bad target" "GET $A/stream?from=-3 HTTP/1.1\r\nConnection: Upgrade\r\nUpgrade: websocket\r\nSec-WebSocket-Version: 13\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n$H\r\n" "400"
hostile "websocket: POST" "POST $A/stream HTTP/1.1\r\nConnection: Upgrade\r\nUpgrade: websocket\r\nSec-WebSocket-Version: 13\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n$H\r\n" "400|405"
# A valid handshake followed by garbage frames: the server answers the upgrade, then closes.
hostile "websocket: garbage frames" "GET $A/stream HTTP/1.1\r\nHost: x\r\nConnection: Upgrade\r\nUpgrade: websocket\r\nSec-WebSocket-Version: 13\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n\r\n\xff\xff\xff\xff\xff\xff\xff\xff\x00\x01" "101"
wait "$DURING"
echo "  hostile corpus: $hostile_ok of $hostile_total as expected; during it $(grep -c "^200$" "$WORK/during") of 40 health checks answered 200"
check "hostile corpus: $hostile_ok of $hostile_total answered as expected (at least 50)" [ "$hostile_total" -ge 50 ] && [ "$hostile_ok" -eq "$hostile_total" ]
check "a normal client was served throughout the corpus" bash -c "[ \$(grep -c '^200$' '$WORK/during') -eq 40 ]"
get /healthz; check "and after it" [ "$code" = 200 ]
# 1,000 connect-and-abort cycles leave no descriptors and no memory behind.
fds_before=$(ls /proc/"$MAIN_PID"/fd | wc -l)
rss_before=$(awk '/VmRSS/ {print $2}' /proc/"$MAIN_PID"/status)
for _ in $(seq 1000); do (exec 3<>/dev/tcp/"$HOST"/"$PORT"; exec 3>&-) 2>/dev/null; done
sleep 1
fds_after=$(ls /proc/"$MAIN_PID"/fd | wc -l)
rss_after=$(awk '/VmRSS/ {print $2}' /proc/"$MAIN_PID"/status)
echo "  1000 connect-and-abort cycles: descriptors $fds_before -> $fds_after, RSS $rss_before -> $rss_after kB"
check "1000 connect-and-abort cycles: descriptors $fds_before -> $fds_after" [ "$fds_after" -le $((fds_before + 2)) ]
check "1000 connect-and-abort cycles: RSS ${rss_before} -> ${rss_after} kB" [ "$rss_after" -le $((rss_before + 8192)) ]

# Memory per idle WebSocket session: 50 clients that took the base and wait (fraction=0); the
# server's anonymous memory before and after, per session (target: <= 64 KiB).
anon() { awk '/^Anonymous:/ {print $2}' /proc/"$MAIN_PID"/smaps_rollup; }
anon_before=$(anon)
IDLE=()
for i in $(seq 50); do "$CLIENT" hold "$HOST" "$PORT" tiny >"$WORK/idle$i.out" 2>&1 & IDLE+=($!); done
for _ in $(seq 100); do
  ready=$(cat "$WORK"/idle*.out 2>/dev/null | grep -c streaming)
  [ "$ready" -ge 50 ] && break
  sleep 0.1
done
sleep 0.5
anon_after=$(anon)
per_session=$(( (anon_after - anon_before) / 50 ))
echo "  idle WebSocket sessions: $ready open; server anonymous memory ${anon_before} -> ${anon_after} kB, ${per_session} KiB per session"
check "50 idle sessions open" [ "$ready" -ge 50 ]
check "memory per idle session ${per_session} KiB <= 64 KiB" [ "$per_session" -le 64 ]
kill "${IDLE[@]}" 2>/dev/null; wait "${IDLE[@]}" 2>/dev/null

# A second server configured from the environment (flags win), at most 2 connections.
LODGLOBE_DATA="$WORK/data" LODGLOBE_LISTEN=not-an-address LODGLOBE_MAX_CONNECTIONS=2 LODGLOBE_SHUTDOWN_TIMEOUT=3 \
  start_server "$WORK/log2" --listen 127.0.0.1:0
SECOND=$SPID
P2=$(echo "$URL" | sed 's/.*:\([0-9]*\)\/$/\1/')
check "configured from the environment, --listen wins" grep -q '"max_connections":2' "$WORK/log2"
sleep 0.3
check "without --warm: no background warm-up" bash -c "! grep -q '\"type\":\"warm\"' '$WORK/log2'"
"$CLIENT" hold "$HOST" "$P2" tiny >"$WORK/hold1.out" 2>&1 & H1=$!
"$CLIENT" hold "$HOST" "$P2" tiny >"$WORK/hold2.out" 2>&1 & H2=$!
for _ in $(seq 50); do
  grep -q streaming "$WORK/hold1.out" 2>/dev/null && grep -q streaming "$WORK/hold2.out" 2>/dev/null && break
  sleep 0.1
done
get /healthz
check "503 at --max-connections, JSON" bash -c "[ $code = 503 ] && grep -q 'too many connections' '$WORK/body'"
check "SIGTERM with streams open: exit 0 within the deadline" stop_server "$SECOND" 4.5
wait "$H1"; r1=$?
wait "$H2"; r2=$?
check "open streams closed with 1001 going away ($(cat "$WORK/hold1.out" | tail -1))" [ "$r1" -eq 0 ] && [ "$r2" -eq 0 ]

URL="http://$HOST:$PORT/"
check "SIGTERM: main server exits 0" stop_server "$MAIN_PID" 4.5
check "log: shutdown line" grep -q '"type":"shutdown"' "$WORK/log"

echo "serve: $pass passed, $failures failed"
[ "$failures" -eq 0 ]
