#!/usr/bin/env bash
# The image for real, with Debian's podman: base images from debootstrap (no registry), the image
# built from deploy/Dockerfile with a SMALL hierarchy (etopo20 on the level-4 icosphere: seconds, not
# the default level-8 ETOPO5's minutes), then run with no arguments and checked: /healthz, the data
# set listing, one WebSocket stream to the end (tests/integration/serve_client, decoded and compared
# with the hierarchy copied out of the image), a non-root user, the HEALTHCHECK, every library
# present, and podman stop -> SIGTERM -> exit 0 within the server's deadline.
#   container_test.sh SERVE_CLIENT CONTAINERS_CONF
# Cached between runs on this machine: the base image tarballs (/var/cache/lodglobe), podman's layer
# cache, and the build's cache mounts (apt's .debs, ccache). Prints the build time, image size and
# start-to-ready time. Root only (rootful podman).
set -uo pipefail
CLIENT="$1"
export CONTAINERS_CONF="$2"
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
IMAGE=localhost/lodglobe:ctest
ID=etopo20-l4
NAME="lodglobe-ctest-$$"
WORK="$(mktemp -d)"
cleanup() {
  podman rm -f -t 0 "$NAME" >/dev/null 2>&1
  rm -rf "$WORK"
}
trap cleanup EXIT
failures=0; pass=0
check() {  # check NAME CONDITION...
  local name="$1"; shift
  if "$@"; then pass=$((pass + 1)); echo "ok: $name"; else echo "FAIL: $name"; failures=$((failures + 1)); fi
}
now() { date +%s.%N; }
since() { printf '%.1f' "$(echo "$(now) - $1" | bc)"; }

for tool in podman debootstrap curl bc; do
  command -v "$tool" >/dev/null || { echo "FAIL: $tool missing (deploy/install-deps.sh test)"; exit 1; }
done
[ "$(id -u)" -eq 0 ] || { echo "FAIL: needs root (rootful podman, debootstrap)"; exit 1; }

t0=$(now)
bash "$ROOT/deploy/tests/base-images.sh" || { echo "FAIL: base images"; exit 1; }
echo "base images: $(since "$t0") s"

t0=$(now)
podman build --format docker --layers -f "$ROOT/deploy/Dockerfile" -t "$IMAGE" \
  --build-arg DATA_GRID=/usr/share/ferret-vis/data/etopo20.cdf --build-arg DATA_LEVEL=4 --build-arg DATA_ID=$ID \
  --build-arg "DATA_FLAGS=--keep-isovalue 0 --base-vertices 500 --chunk-records 256" --build-arg WEB=off --build-arg JOBS=2 \
  "$ROOT" >"$WORK/build.log" 2>&1
rc=$?
build_s=$(since "$t0")
[ $rc -eq 0 ] || { tail -40 "$WORK/build.log"; echo "FAIL: podman build (exit $rc)"; exit 1; }
grep -E '^ccache: ' "$WORK/build.log"
size=$(podman image inspect --format '{{.Size}}' "$IMAGE")
echo "image: build $build_s s, size $((size / 1000000)) MB ($(grep -c 'Using cache' "$WORK/build.log") steps from the layer cache)"

check "image user is the non-root uid" [ "$(podman image inspect --format '{{.Config.User}}' "$IMAGE")" = "10001:10001" ]
check "image has a HEALTHCHECK" bash -c "podman image inspect --format '{{.HealthCheck.Test}}' '$IMAGE' | grep -q lodglobe-healthcheck"
check "every library of lodglobe is in the image (ldd)" bash -c \
  "podman run --rm --entrypoint /usr/bin/ldd '$IMAGE' /usr/local/bin/lodglobe >'$WORK/ldd' && ! grep 'not found' '$WORK/ldd'"
check "no compiler in the runtime image" bash -c "! podman run --rm --entrypoint /bin/sh '$IMAGE' -c 'command -v gcc || command -v c++'"

# Run with no arguments: the baked-in hierarchy, configured by the image's environment.
t0=$(now)
podman run -d --name "$NAME" -p 127.0.0.1::8080 "$IMAGE" >/dev/null || { echo "FAIL: podman run"; exit 1; }
PORT=$(podman port "$NAME" 8080/tcp | sed 's/.*://')
URL="http://127.0.0.1:$PORT/"
ready=0
for _ in $(seq 300); do
  curl -sf -o /dev/null "${URL}readyz" && { ready=1; break; }
  sleep 0.1
done
ready_s=$(since "$t0")
check "container ready (/readyz 200)" [ $ready = 1 ]
[ $ready = 1 ] || { podman logs "$NAME" | tail -20; exit 1; }
echo "start to ready: $ready_s s (podman run to /readyz 200)"

code=$(curl -s -o "$WORK/h" -w '%{http_code}' "${URL}healthz")
check "/healthz 200" [ "$code" = 200 ]
curl -s -o "$WORK/list" "${URL}api/v1/datasets"
check "the listing has the baked-in data set" grep -q "\"id\":\"$ID\"" "$WORK/list"
check "runs as uid 10001, not root" [ "$(podman exec "$NAME" id -u)" = 10001 ]
check "PID 1 is lodglobe serve (signals reach it)" bash -c "podman exec '$NAME' cat /proc/1/cmdline | tr '\0' ' ' | grep -q '^/usr/local/bin/lodglobe serve'"
check "HEALTHCHECK passes" podman healthcheck run "$NAME"
check "listens on 0.0.0.0:8080 (image environment)" bash -c "podman logs '$NAME' 2>&1 | grep -q 'listening on http://0.0.0.0:8080'"

# One WebSocket stream to the end, and the rest of the stream checks, against the image's own file.
podman cp "$NAME:/data/$ID.lod" "$WORK/$ID.lod"
"$CLIENT" stream-checks 127.0.0.1 "$PORT" "$ID" "$WORK/$ID.lod" >"$WORK/ws.out" 2>&1
rc=$?
check "websocket stream through the published port ($(tail -1 "$WORK/ws.out"))" [ $rc -eq 0 ]
grep FAIL "$WORK/ws.out"

# podman stop sends SIGTERM; the server exits 0 within its deadline (LODGLOBE_SHUTDOWN_TIMEOUT = 5 s).
t0=$(now)
podman stop -t 15 "$NAME" >/dev/null
stop_s=$(since "$t0")
exit_code=$(podman inspect --format '{{.State.ExitCode}}' "$NAME")
echo "  podman stop: exit $exit_code after $stop_s s"
check "SIGTERM: exit 0" [ "$exit_code" = 0 ]
check "SIGTERM: within the 5 s deadline" [ "$(echo "$stop_s < 6" | bc)" = 1 ]
check "log: shutdown line" bash -c "podman logs '$NAME' 2>&1 | grep -q '\"type\":\"shutdown\"'"

echo "deploy image: $pass passed, $failures failed; build $build_s s, $((size / 1000000)) MB, ready in $ready_s s"
[ "$failures" -eq 0 ]
