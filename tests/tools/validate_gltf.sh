#!/usr/bin/env bash
# ctest gltf_validator: writes sample glb files and runs the Khronos glTF validator on them.
# The uncompressed files must have no error and no warning. The Draco files must have no error; the
# validator does not support KHR_draco_mesh_compression, so for them it checks the container, the
# JSON against the schema, the extension's declaration (used + required) and the accessors'
# declared formats and counts, not the compressed data (test_mesh_formats decodes that).
# Usage: validate_gltf.sh WRITE_GLTF_SAMPLES
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
writer="$1"
command -v node >/dev/null || { echo "gltf_validator: node not found; run deploy/install-deps.sh" >&2; exit 1; }
# A no-op when node_modules matches package-lock.json (make test runs it before ctest as well).
bash "$here/../../deploy/install-npm.sh"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
"$writer" "$work"
node "$here/validate-gltf.js" --strict "$work/sphere-raw.glb" "$work/plane-raw.glb" "$work/sphere-l7-raw.glb" "$work/sst-nodata-raw.glb"
node "$here/validate-gltf.js" "$work/sphere.glb" "$work/plane.glb" "$work/sphere-l7.glb" "$work/sst-nodata.glb" "$work/sst-nodata-l7.glb"
echo "gltf_validator: all files valid"
