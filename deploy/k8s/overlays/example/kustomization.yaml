# An example production overlay: its own namespace, images from a private registry (this project
# publishes none: build them from deploy/Dockerfile and push), an NFS storage class, a real host
# with TLS, more replicas.
#   kubectl apply -k deploy/k8s/overlays/example
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: lodglobe
resources:
  - namespace.yaml
  - ../../base
images:
  - name: lodglobe
    newName: registry.example.com/lodglobe
    newTag: 0.1.0
  - name: lodglobe-builder
    newName: registry.example.com/lodglobe-builder
    newTag: 0.1.0
replicas:
  - name: lodglobe
    count: 3
patches:
  - path: patch-storage.yaml
  - path: patch-ingress.yaml
  - path: patch-hpa.yaml
