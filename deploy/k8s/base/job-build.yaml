# Builds the hierarchies: one completion index per line of datasets.txt, in parallel pods.
# The builder image is deploy/Dockerfile's `builder` stage (lodglobe + the Debian data packages).
# A data set already present is kept (re-running the Job is cheap); delete its file to rebuild it.
apiVersion: batch/v1
kind: Job
metadata:
  name: lodglobe-build
spec:
  completionMode: Indexed
  completions: 3          # = lines in datasets.txt
  parallelism: 2
  backoffLimitPerIndex: 2 # a failing data set does not use up the other's retries
  maxFailedIndexes: 0
  backoffLimit: 6         # checked as well when backoffLimitPerIndex is not supported by the cluster
  ttlSecondsAfterFinished: 86400
  template:
    metadata:
      labels:
        app.kubernetes.io/component: build
    spec:
      restartPolicy: Never
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001     # the volume is writable by the image's user
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: build
          image: lodglobe-builder
          command: ["/bin/bash", "-c"]
          args:
            - |
              set -euo pipefail
              line="$(sed -n "$((JOB_COMPLETION_INDEX + 1))p" /etc/lodglobe/datasets.txt)"
              [ -n "$line" ] || { echo "no data set on line $((JOB_COMPLETION_INDEX + 1))" >&2; exit 2; }
              id="${line%% *}"; flags="${line#* }"
              if [ -s "/data/$id.lod" ]; then echo "$id: present, kept"; exit 0; fi
              # Not *.lod until complete: a server starting meanwhile never opens half a file.
              lodglobe build $flags --name "$id" --quiet --out "/data/.$id.tmp"
              lodglobe info "/data/.$id.tmp"
              mv "/data/.$id.tmp" "/data/$id.lod"
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: [ALL]
          resources:
            # Level 8: 539 MiB peak, one core (README.md); level 9 needs 2 GiB.
            requests:
              cpu: "1"
              memory: 1Gi
            limits:
              cpu: "1"
              memory: 1536Mi
          volumeMounts:
            - name: data
              mountPath: /data
            - name: datasets
              mountPath: /etc/lodglobe
              readOnly: true
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: lodglobe-data
        - name: datasets
          configMap:
            name: lodglobe-datasets
