# CPU tracks delivered stream bytes (bench_serve: ~300-550 MB per CPU-second). Scale-down is slow:
# a pod going away closes its streams (1001) and their clients reconnect and resume elsewhere.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: lodglobe
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: lodglobe
  minReplicas: 2
  maxReplicas: 20
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 60
  behavior:
    scaleUp:
      stabilizationWindowSeconds: 0
      policies:
        - type: Percent
          value: 100
          periodSeconds: 30
    scaleDown:
      stabilizationWindowSeconds: 300
      policies:
        - type: Pods
          value: 1
          periodSeconds: 60
