#!/usr/bin/env bash
# Installs every build, test and data dependency of lodglobe from Debian 12's apt.
# Idempotent: packages already present are skipped, so `make test` can call it every time.
# Usage: deploy/install-deps.sh [build|image-build|web|runtime|data|test|bench|all]   (default: all)
#   build        everything to compile and test the tree (image-build + web + tools)
#   image-build  what the container's build stage needs for the `lodglobe` target alone (deploy/Dockerfile)
#   web          emscripten and node, for the wasm refiner and the browser client
#   runtime      the shared libraries `lodglobe` links (the container's slim stages; checked with ldd by
#                deploy/Dockerfile and the container test)
#   data         the real fields (ETOPO, COADS, ...)
#   test         test tools, podman and debootstrap for the container test
#   bench        the benchmarks' peers beyond those (nginx, wrk); not part of all: `make bench` asks
set -euo pipefail

profile="${1:-all}"

# Build: compiler toolchain and the C++ libraries the codec and server link against (clang-14 and
# its runtime libraries for the libFuzzer targets of tests/fuzz, which need clang). The image's
# build stage takes only the first list: emscripten (with its own clang/LLVM) and the tools would
# add hundreds of MB to every cold image build for a target the image does not compile.
image_build_pkgs=(
  build-essential cmake ninja-build ccache
  libboost-dev libeigen3-dev libopenmesh-dev libdraco-dev
  nlohmann-json3-dev catch2 libnetcdf-dev libcli11-dev libcgal-dev libgmp-dev libmpfr-dev zlib1g-dev
)
web_pkgs=( emscripten nodejs )
build_pkgs=(
  "${image_build_pkgs[@]}" "${web_pkgs[@]}"
  pkg-config git draco libzstd-dev libspdlog-dev libbenchmark-dev libmeshoptimizer-dev
  clang-14 libclang-rt-14-dev
)
# Data: the real fields lodglobe is demonstrated and tested on (never committed to the repo).
data_pkgs=( ferret-datasets proj-data netcdf-bin )
# Test and benchmark tools. npm installs the glTF validator (deploy/install-npm.sh); NodeSource's
# nodejs package bundles npm and conflicts with Debian's, so npm is asked for only when missing.
# podman (with runc: crun fails here) and debootstrap build and run the container image in the
# deploy test, with base images made from Debian's mirror instead of a registry; chromium runs the
# browser client's end-to-end test and bench_web (driven by npm playwright-core).
test_pkgs=( gnuplot-nox time podman runc debootstrap chromium )
command -v npm >/dev/null 2>&1 || test_pkgs+=( npm )
# Benchmark peers (`make bench` only): bench_serve runs Debian's nginx beside `lodglobe serve` on the
# same bytes, and wrk on the same URLs. nginx-light's package starts no server we use: bench_serve
# runs its own nginx with its own configuration on a free port.
bench_pkgs=( nginx-light wrk )
# Runtime-only libraries (the container's slim stages): the NEEDED entries of `lodglobe`
# (readelf -d) by package; their own dependencies come with them. libc, libgcc and libstdc++ are in
# every Debian base, named so that the list says what the binary needs.
runtime_pkgs=( libnetcdf19 libdraco7 libopenmesh1 libgmp10 zlib1g libstdc++6 )

case "$profile" in
  build)   want=( "${build_pkgs[@]}" ) ;;
  image-build) want=( "${image_build_pkgs[@]}" ) ;;
  web)     want=( "${web_pkgs[@]}" ) ;;
  runtime) want=( "${runtime_pkgs[@]}" ) ;;
  data)    want=( "${data_pkgs[@]}" ) ;;
  test)    want=( "${test_pkgs[@]}" ) ;;
  bench)   want=( "${bench_pkgs[@]}" ) ;;
  all)     want=( "${build_pkgs[@]}" "${data_pkgs[@]}" "${test_pkgs[@]}" ) ;;
  *) echo "install-deps.sh: unknown profile '$profile' (expected build, image-build, web, runtime, data, test, bench or all)" >&2; exit 2 ;;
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
