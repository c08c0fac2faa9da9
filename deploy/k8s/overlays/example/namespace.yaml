apiVersion: v1
kind: Namespace
metadata:
  name: lodglobe
  labels:
    # The pods already meet the restricted Pod Security Standard; enforce it.
    pod-security.kubernetes.io/enforce: restricted
