#!/usr/bin/env bash
# Installs the Node test tools pinned by package-lock.json files into their node_modules:
#   tests/tools  the Khronos glTF validator
#   deploy       kubernetes-models and yaml (offline checks of the Kubernetes and compose files)
# Idempotent: `npm ci` runs only when node_modules is missing or was installed from another
# package-lock.json (a checksum stamp), so `make test` calls it every time and needs the npm
# registry only when the pins change.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
for rel in tests/tools deploy; do
  dir="$root/$rel"
  stamp="$dir/node_modules/.lodglobe-package-lock.sha256"
  want="$(sha256sum "$dir/package-lock.json" | cut -d' ' -f1)"
  if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
    echo "install-npm: $rel/node_modules up to date"
    continue
  fi
  if ! command -v npm >/dev/null; then
    echo "install-npm: npm not found; run deploy/install-deps.sh as root first" >&2
    exit 1
  fi
  echo "install-npm: npm ci in $rel"
  # --ignore-scripts: none of these packages needs an install script, and none should run.
  (cd "$dir" && npm ci --no-audit --no-fund --ignore-scripts --loglevel=error)
  echo "$want" >"$stamp"
done
