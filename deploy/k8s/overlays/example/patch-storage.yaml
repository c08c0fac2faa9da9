apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: lodglobe-data
spec:
  storageClassName: nfs-client
  resources:
    requests:
      storage: 50Gi
