# The hierarchies: written once by the Job, read (memory-mapped, read-only) by every server pod on
# any node, hence ReadWriteMany (NFS, CephFS, EFS, Filestore...). Files are replaced, never edited:
# the Job writes a temporary name and renames it.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: lodglobe-data
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests:
      storage: 10Gi
