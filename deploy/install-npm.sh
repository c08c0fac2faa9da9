#!/usr/bin/env bash
# Installs the Node test tools pinned in tests/tools/package-lock.json (the Khronos glTF validator)
# into tests/tools/node_modules. Idempotent: `npm ci` runs only when node_modules is missing or was
# installed from another package-lock.json (a checksum stamp), so `make test` calls it every time
# and needs the npm registry only when the pins change.
set -euo pipefail
dir="$(cd "$(dirname "$0")/../tests/tools" && pwd)"
stamp="$dir/node_modules/.lodglobe-package-lock.sha256"
want="$(sha256sum "$dir/package-lock.json" | cut -d' ' -f1)"
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
  echo "install-npm: tests/tools/node_modules up to date"
  exit 0
fi
if ! command -v npm >/dev/null; then
  echo "install-npm: npm not found; run deploy/install-deps.sh as root first" >&2
  exit 1
fi
echo "install-npm: npm ci in tests/tools"
# --ignore-scripts: the validator needs no install scripts, and none should run.
(cd "$dir" && npm ci --no-audit --no-fund --ignore-scripts --loglevel=error)
echo "$want" >"$stamp"
