# Voluntary disruptions (node drains) take one server at a time.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: lodglobe
spec:
  maxUnavailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: lodglobe
      app.kubernetes.io/component: server
