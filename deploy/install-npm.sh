#!/usr/bin/env bash
# Installs the npm packages pinned by the project's lock files:
#   web/          three, draco3d, esbuild, playwright-core (the browser client and its bundler, its
#                 e2e test and bench_web)
#   tests/tools/  the Khronos glTF validator
#   deploy/       kubernetes-models and yaml (offline checks of the Kubernetes and compose files)
# Idempotent: `npm ci` runs in a folder only when its node_modules is missing or was installed from
# another package-lock.json (a checksum stamp), so `make deps` / `make test` call it every time and
# need the npm registry only when the pins change. Never downloads a browser: the tests drive
# Debian's /usr/bin/chromium through playwright-core.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"

for rel in web tests/tools deploy; do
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
  # --ignore-scripts: none of these packages needs an install script, and none should run
  # (playwright-core's would not download a browser anyway; PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD says so).
  (cd "$dir" && PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci --no-audit --no-fund --ignore-scripts --loglevel=error)
  echo "$want" >"$stamp"
done
