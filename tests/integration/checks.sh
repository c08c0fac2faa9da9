# Shared by the integration scripts (sourced): a scratch directory $WORK, removed on exit together
# with the background processes listed in PIDS, and `check NAME COMMAND...`, which counts passes
# and failures and prints each failure (with CHECK_VERBOSE=1, each pass too).
WORK="$(mktemp -d)"
PIDS=()
cleanup() {
  for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null; done
  rm -rf "$WORK"
}
trap cleanup EXIT
failures=0
pass=0
check() {  # check NAME CONDITION...
  local name="$1"; shift
  if "$@"; then
    pass=$((pass + 1))
    if [ "${CHECK_VERBOSE:-0}" = 1 ]; then echo "  ok: $name"; fi
  else
    echo "FAIL: $name"
    failures=$((failures + 1))
  fi
}
