# lodglobe on Kubernetes: stateless servers over hierarchy files built once by an Indexed Job into a
# ReadWriteMany volume (deploy/README.md: how it scales). Overlays set the namespace, the image
# registry and tag, the storage class and the host name (overlays/example).
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
labels:
  - pairs:
      app.kubernetes.io/name: lodglobe
      app.kubernetes.io/part-of: lodglobe
    includeSelectors: false
resources:
  - datasets.yaml
  - pvc.yaml
  - job-build.yaml
  - deployment.yaml
  - service.yaml
  - hpa.yaml
  - pdb.yaml
  - ingress.yaml
