#!/usr/bin/env bash
# Installs every build, test and data dependency of lodglobe from Debian 12's apt.
# Idempotent: packages already present are skipped, so `make test` can call it every time.
# Usage: deploy/install-deps.sh [build|runtime|all]   (default: all)
set -euo pipefail

profile="${1:-all}"

# Build: compiler toolchain and the C++ libraries the codec and server link against (clang-14 and
# its runtime libraries only for the libFuzzer targets of tests/fuzz, which need clang).
build_pkgs=(
  build-essential cmake ninja-build ccache pkg-config git
  libboost-dev libeigen3-dev libopenmesh-dev libdraco-dev draco
  nlohmann-json3-dev catch2 libnetcdf-dev libzstd-dev libcli11-dev libspdlog-dev
  libbenchmark-dev libmeshoptimizer-dev libcgal-dev libgmp-dev libmpfr-dev
  emscripten nodejs
  clang-14 libclang-rt-14-dev
)
# Data: the real fields lodglobe is demonstrated and tested on (never committed to the repo).
data_pkgs=( ferret-datasets proj-data netcdf-bin )
# Test and benchmark tools. npm installs the glTF validator (deploy/install-npm.sh); NodeSource's
# nodejs package bundles npm and conflicts with Debian's, so npm is asked for only when missing.
# chromium: the browser client's end-to-end test and bench_web (driven by npm playwright-core).
test_pkgs=( gnuplot-nox time chromium )
command -v npm >/dev/null 2>&1 || test_pkgs+=( npm )
# Runtime-only libraries (the container's slim stage).
runtime_pkgs=( libnetcdf19 libzstd1 libdraco7 libopenmesh1 libspdlog1.10 ca-certificates )

case "$profile" in
  build)   want=( "${build_pkgs[@]}" ) ;;
  runtime) want=( "${runtime_pkgs[@]}" ) ;;
  all)     want=( "${build_pkgs[@]}" "${data_pkgs[@]}" "${test_pkgs[@]}" ) ;;
  *) echo "install-deps.sh: unknown profile '$profile' (expected build, runtime or all)" >&2; exit 2 ;;
esac

missing=()
for p in "${want[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=( "$p" )
done

if [ "${#missing[@]}" -eq 0 ]; then
  echo "install-deps: all ${#want[@]} packages present"
  exit 0
fi

if [ "$(id -u)" -ne 0 ]; then
  echo "install-deps: missing packages: ${missing[*]}" >&2
  echo "install-deps: run as root (or: sudo $0 $profile)" >&2
  exit 1
fi

echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends "${missing[@]}"
