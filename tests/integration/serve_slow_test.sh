#!/usr/bin/env bash
# A deliberately slow WebSocket reader does not grow server memory past the bound: a stream session
# holds at most a small fixed amount (256 KiB) however slow its reader (server/README.md,
# "Backpressure"). 40 streams that read nothing, or 256 bytes every 100 ms, on a data set whose stream
# (~1.26 MB) is far more than the kernels then hold for each of them (~70 KiB: serve_client.cpp,
# slow_readers, says why). While they are stalled:
#   (a) the server's anonymous memory (and RSS) grows by at most 256 KiB per slow session;
#   (b) backpressure engaged: each stalled stream still has more than twice the bound left to send,
#       both by the server's own count (/metrics bytes sent) and by the kernel's (/proc/net/tcp send
#       and receive queues) -- so a server that queued the rest would have failed (a);
#   (c) a normal client is served the whole stream (decoded = mesh_at(n)) meanwhile;
# and then
#   (d) when the slow readers read, each receives the complete stream, byte for byte the file's.
#   serve_slow_test.sh LODGLOBE SERVE_CLIENT
set -uo pipefail
LODGLOBE="$1"
CLIENT="$2"
DATA=/usr/share/ferret-vis/data
SLOW=40        # slow sessions
TRICKLE=10     # of which this many read 256 B every 100 ms; the others read nothing
BOUND_KIB=256  # the bound per session
HOST=127.0.0.1
CHECK_VERBOSE=1
source "$(dirname "${BASH_SOURCE[0]}")/checks.sh"
finish() {
  echo "serve slow readers: $pass passed, $failures failed"
  [ "$failures" -eq 0 ]
  exit
}

# The data set: etopo20 at 150,000 random points of the plane, K = 1 to build in half the time of
# K = 2: a ~1.26 MB stream in 38 chunks. (Not the icosphere: its records on the lattice (format 2)
# take ~27 bits, and a level-7 stream of ~0.56 MB is too short for check (b) below, which needs
# well over twice the 256 KiB bound plus what the kernels hold.)
mkdir -p "$WORK/data"
t0=$(date +%s)
"$LODGLOBE" build --grid "$DATA/etopo20.cdf" --planar-random 150000 --window=-180,180,-90,90 --position-bits 20 --k 1 \
  --quiet --out "$WORK/data/slow.lod" >/dev/null
check "build the data set ($(($(date +%s) - t0)) s)" test -s "$WORK/data/slow.lod"
[ "$failures" -eq 0 ] || finish

"$LODGLOBE" serve --data "$WORK/data" --listen "$HOST:0" --threads 2 --ws-idle-timeout 600 --shutdown-timeout 5 \
  >"$WORK/log.out" 2>"$WORK/log" &
SPID=$!
PIDS+=("$SPID")
URL=
for _ in $(seq 200); do
  URL=$(sed -n 's/^lodglobe serve: listening on //p' "$WORK/log.out")
  [ -n "$URL" ] && curl -sf "${URL}readyz" >/dev/null && break
  URL=
  sleep 0.1
done
[ -n "$URL" ] || { echo "FAIL: server did not start: $(cat "$WORK/log")"; failures=$((failures + 1)); finish; }
PORT=$(echo "$URL" | sed 's/.*:\([0-9]*\)\/$/\1/')
echo "server at $URL (pid $SPID)"

anon_kib() { awk '/^Anonymous:/ {print $2}' /proc/"$SPID"/smaps_rollup; }
rss_kib() { awk '/^VmRSS:/ {print $2}' /proc/"$SPID"/status; }
metric() { curl -s "${URL}metrics" | awk -v m="$1" '$1 == m {printf "%.0f\n", $2}'; }
# kernel_queues: for the established connections to the server's port, from /proc/net/tcp: the most
# and the sum of the server sockets' send queues, the most and the sum of the client sockets' receive
# queues, in bytes.
kernel_queues() {
  awk -v p="$(printf '%04X' "$PORT")" '
    function hex(s,   i, v) { v = 0; s = toupper(s); for (i = 1; i <= length(s); i++) v = v * 16 + index("0123456789ABCDEF", substr(s, i, 1)) - 1; return v }
    NR > 1 && $4 == "01" {
      split($2, l, ":"); split($3, r, ":"); split($5, q, ":")
      if (l[2] == p) { tx = hex(q[1]); stx += tx; if (tx > mtx) mtx = tx }
      if (r[2] == p) { rx = hex(q[2]); srx += rx; if (rx > mrx) mrx = rx }
    }
    END { printf "%d %d %d %d\n", mtx, stx, mrx, srx }' /proc/net/tcp
}

# Warm-up, and the reference: one normal client streams everything first (the server's one-time
# allocations happen before the baseline).
timeout 120 "$CLIENT" stream "$HOST" "$PORT" slow "$WORK/data/slow.lod" >"$WORK/warm.out" 2>&1
warm_rc=$?
check "a normal client before the slow ones: $(tail -1 "$WORK/warm.out")" [ "$warm_rc" -eq 0 ]
for _ in $(seq 100); do [ "$(metric lodglobe_ws_sessions_open)" = 0 ] && break; sleep 0.1; done
sleep 0.5
anon0=$(anon_kib); rss0=$(rss_kib); sent0=$(metric lodglobe_ws_bytes_sent_total); open0=$(metric lodglobe_ws_sessions_open)

# The slow readers: one process, $SLOW sockets, each with a 4 KiB receive buffer and a 1460-byte MSS.
rm -f "$WORK/go"
"$CLIENT" slow-readers "$HOST" "$PORT" slow "$WORK/data/slow.lod" "$SLOW" "$TRICKLE" "$WORK/go" >"$WORK/slow.out" 2>&1 &
CPID=$!
PIDS+=("$CPID")
for _ in $(seq 1200); do  # up to 120 s for every handshake
  grep -q '^slow-readers: stalled' "$WORK/slow.out" 2>/dev/null && break
  kill -0 "$CPID" 2>/dev/null || break
  sleep 0.1
done
check "$SLOW slow streams open" grep -q '^slow-readers: stalled' "$WORK/slow.out"
[ "$failures" -eq 0 ] || { cat "$WORK/slow.out"; finish; }
STREAM_BYTES=$(sed -n 's/^slow-readers: stream-bytes \([0-9]*\).*/\1/p' "$WORK/slow.out")
open=0
for _ in $(seq 600); do
  open=$(metric lodglobe_ws_sessions_open)
  [ "$((open - open0))" -ge "$SLOW" ] && break
  sleep 0.1
done
check "the server counts $SLOW more open sessions ($open0 -> $open)" [ "$((open - open0))" -ge "$SLOW" ]
sleep 2  # each session fills its kernel buffers within milliseconds; a server that buffered would have by now

# While stalled: memory, bytes sent, kernel queues; a normal client; memory again.
anon1=$(anon_kib); rss1=$(rss_kib); sent1=$(metric lodglobe_ws_bytes_sent_total)
read -r max_tx sum_tx max_rx sum_rx <<<"$(kernel_queues)"
t0=$(date +%s.%N)
timeout 120 "$CLIENT" stream "$HOST" "$PORT" slow "$WORK/data/slow.lod" >"$WORK/normal.out" 2>&1
normal_rc=$?
normal_s=$(echo "$(date +%s.%N) - $t0" | bc)
anon2=$(anon_kib); rss2=$(rss_kib)
open2=$(metric lodglobe_ws_sessions_open)

anon_peak=$((anon1 > anon2 ? anon1 : anon2)); rss_peak=$((rss1 > rss2 ? rss1 : rss2))
anon_per=$(((anon_peak - anon0) / SLOW)); rss_per=$(((rss_peak - rss0) / SLOW))
sent_per=$(((sent1 - sent0) / SLOW))
unsent_per=$((STREAM_BYTES - sent_per))
kernel_per=$((max_tx + max_rx))
echo "  stream: $STREAM_BYTES bytes; $SLOW slow sessions ($TRICKLE trickling), bound $BOUND_KIB KiB each"
echo "  server anonymous memory ${anon0} -> ${anon1} / ${anon2} kB: $anon_per KiB per slow session; RSS ${rss0} -> ${rss1} / ${rss2} kB: $rss_per KiB per slow session"
echo "  bytes sent to each stalled session (server's count): $sent_per of $STREAM_BYTES ($((100 * sent_per / STREAM_BYTES)) %); left to send: $unsent_per"
echo "  kernel queues: server send queues at most $max_tx B (total $sum_tx), client receive queues at most $max_rx B (total $sum_rx)"
echo "  normal client meanwhile: $(tail -1 "$WORK/normal.out") (${normal_s} s wall)"
check "(a) anonymous memory per slow session: $anon_per KiB <= $BOUND_KIB KiB" [ "$anon_per" -le "$BOUND_KIB" ]
check "(a) RSS per slow session: $rss_per KiB <= $BOUND_KIB KiB" [ "$rss_per" -le "$BOUND_KIB" ]
check "(b) each stalled session has more than twice the bound left to send (server's count: $unsent_per B)" \
  [ "$unsent_per" -gt $((2 * BOUND_KIB * 1024)) ]
check "(c) a normal client was served the whole stream meanwhile" [ "$normal_rc" -eq 0 ]
check "(c) ... while the slow sessions stayed open ($open2 open)" [ "$((open2 - open0))" -ge "$SLOW" ]

# (d) Now the slow readers read: each must get the whole stream, byte for byte.
touch "$WORK/go"
wait "$CPID"
slow_rc=$?
grep '^FAIL' "$WORK/slow.out" | head -5
echo "  $(grep 'received so far' "$WORK/slow.out")"
echo "  $(grep 'retargeted stream stopped' "$WORK/slow.out")"
# (b), the kernel's side: what the kernels held for a connection while stalled, plus what its reader
# had taken by then (at most what it had taken by the go), is far less than the stream: the rest
# was nowhere but in the server's memory (a) or not yet made.
trickled=$(sed -n 's/.*received so far at most \([0-9]*\) B (trickling).*/\1/p' "$WORK/slow.out")
check "(b) the kernels held less than the stream minus twice the bound per connection ($kernel_per B + $trickled B read)" \
  [ "$((kernel_per + ${trickled:-999999999}))" -lt $((STREAM_BYTES - 2 * BOUND_KIB * 1024)) ]
check "(d) every slow reader got the complete stream: $(tail -1 "$WORK/slow.out")" \
  bash -c "[ $slow_rc -eq 0 ] && grep -q '^slow-readers: $SLOW of $SLOW streams complete' '$WORK/slow.out'"
# The server's own account, logged as each session closes: every record to each slow session.
RECORDS=$(sed -n 's/.*each \([0-9]*\) records.*/\1/p' "$WORK/slow.out")
full=0
for _ in $(seq 100); do
  full=$(grep '"type":"ws"' "$WORK/log" | grep -c "\"records\":${RECORDS:-x},")
  [ "$full" -ge $((SLOW + 1)) ] && break
  sleep 0.1
done
# SLOW + 2 sessions, less the slow one that asked to stop at the base (serve_client's retarget).
check "(d) the server logged all $RECORDS records sent to each session that asked for them ($full sessions)" [ "$full" -ge $((SLOW + 1)) ]
echo "  after the slow sessions closed: anonymous memory $(anon_kib) kB, RSS $(rss_kib) kB"

kill -TERM "$SPID"
wait "$SPID"
check "SIGTERM: exit 0" [ $? -eq 0 ]
finish
