apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: lodglobe
spec:
  minReplicas: 3
  maxReplicas: 40
