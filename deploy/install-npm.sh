#!/usr/bin/env bash
# Installs web/'s npm packages (three, draco3d, playwright-core) exactly as web/package-lock.json
# pins them. Idempotent: nothing happens when web/node_modules already matches the lock file, so
# `make deps` (and with it `make test`) calls it every time. Never downloads a browser: the tests
# drive Debian's /usr/bin/chromium through playwright-core.
set -euo pipefail
cd "$(dirname "$0")/../web"

if ! command -v npm >/dev/null; then
  if [ "$(id -u)" -ne 0 ]; then
    echo "install-npm: npm is missing; run as root (or: sudo apt-get install npm)" >&2
    exit 1
  fi
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends npm
fi

# npm ci leaves a copy of the lock it installed in node_modules/.package-lock.json.
if [ -f node_modules/.package-lock.json ] && [ ! package-lock.json -nt node_modules/.package-lock.json ] \
   && [ -f node_modules/three/package.json ] && [ -f node_modules/draco3d/package.json ] \
   && [ -f node_modules/playwright-core/package.json ]; then
  echo "install-npm: web/node_modules is up to date"
  exit 0
fi
echo "install-npm: npm ci (web/package-lock.json)"
PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci --no-audit --no-fund --loglevel=error
