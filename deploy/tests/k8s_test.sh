#!/usr/bin/env bash
# Renders the kustomize base and the example overlay with `kubectl kustomize` and validates every
# object offline against the Kubernetes schemas (kubernetes-models, deploy/package-lock.json) plus
# the properties deploy/README.md promises (tests/check-k8s.js).
set -uo pipefail
DEPLOY="$(cd "$(dirname "$0")/.." && pwd)"
command -v kubectl >/dev/null || { echo "FAIL: kubectl missing (Debian has none recent enough: see deploy/README.md)"; exit 1; }
[ -d "$DEPLOY/node_modules/kubernetes-models" ] || { echo "FAIL: deploy/node_modules missing (deploy/install-npm.sh)"; exit 1; }
WORK="$(mktemp -d)"; trap 'rm -rf "$WORK"' EXIT
failures=0
kubectl version --client 2>/dev/null | sed -n 's/^Kustomize Version: /kustomize /p'
for dir in base overlays/example; do
  if ! kubectl kustomize "$DEPLOY/k8s/$dir" >"$WORK/out.yaml" 2>"$WORK/err"; then
    echo "FAIL: kubectl kustomize $dir: $(cat "$WORK/err")"; failures=$((failures + 1)); continue
  fi
  prefix=""; [ "$dir" = overlays/example ] && prefix=registry.example.com/
  echo "== $dir"
  EXPECT_IMAGE_PREFIX="$prefix" node "$DEPLOY/tests/check-k8s.js" "$WORK/out.yaml" || failures=$((failures + 1))
done
# The validator must reject a broken object (a check that cannot fail checks nothing).
kubectl kustomize "$DEPLOY/k8s/base" | sed 's/completionMode: Indexed/completionMode: Indexd/; s/replicas: 2$/replicas: two/' >"$WORK/bad.yaml"
if node "$DEPLOY/tests/check-k8s.js" "$WORK/bad.yaml" >"$WORK/bad.out"; then
  echo "FAIL: broken manifests accepted"; failures=$((failures + 1))
else
  echo "ok: broken manifests rejected ($(grep -c FAIL "$WORK/bad.out") failures found)"
fi
[ "$failures" -eq 0 ]
