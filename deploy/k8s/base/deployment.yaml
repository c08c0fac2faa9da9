# The servers: stateless, every pod serves every data set from the shared volume (read-only), so
# any pod can take any request or stream, and a stream resumed with ?from=K continues on any pod.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: lodglobe
spec:
  replicas: 2
  revisionHistoryLimit: 5
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxSurge: 25%
      maxUnavailable: 0
  selector:
    matchLabels:
      app.kubernetes.io/name: lodglobe
      app.kubernetes.io/component: server
  template:
    metadata:
      labels:
        app.kubernetes.io/name: lodglobe
        app.kubernetes.io/component: server
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "8080"
        prometheus.io/path: /metrics
    spec:
      # SIGTERM handling: preStop sleeps 5 s so the endpoint leaves the Service and the ingress
      # before the server stops accepting; then the server closes streams with 1001 and exits 0 by
      # its deadline (LODGLOBE_SHUTDOWN_TIMEOUT = 20 s). 5 + 20 + 5 s margin = 30 s before SIGKILL.
      terminationGracePeriodSeconds: 30
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      topologySpreadConstraints:
        - maxSkew: 1
          topologyKey: kubernetes.io/hostname
          whenUnsatisfiable: ScheduleAnyway
          labelSelector:
            matchLabels:
              app.kubernetes.io/name: lodglobe
              app.kubernetes.io/component: server
      initContainers:
        # The server opens the data directory once at start: wait until the Job has written every
        # data set named in datasets.txt, so that no pod starts with a partial catalogue.
        - name: wait-for-data
          image: lodglobe
          command: ["/bin/bash", "-c"]
          args:
            - |
              while read -r id _; do
                [ -n "$id" ] || continue
                until [ -s "/data/$id.lod" ]; do echo "waiting for /data/$id.lod"; sleep 5; done
              done </etc/lodglobe/datasets.txt
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: [ALL]
          resources:
            requests:
              cpu: 10m
              memory: 16Mi
            limits:
              cpu: 100m
              memory: 32Mi
          volumeMounts:
            - name: data
              mountPath: /data
              readOnly: true
            - name: datasets
              mountPath: /etc/lodglobe
              readOnly: true
      containers:
        - name: lodglobe
          image: lodglobe
          env:
            - name: LODGLOBE_DATA
              value: /data
            - name: LODGLOBE_LISTEN
              value: 0.0.0.0:8080
            # As many threads as the CPU limit (the default would be the node's cores).
            - name: LODGLOBE_THREADS
              value: "2"
            - name: LODGLOBE_CACHE_MB
              value: "128"
            # Idle streams cost a socket and a few hundred bytes; 1024 (the default) would cap a
            # pod well below what its CPU and bandwidth carry (deploy/README.md).
            - name: LODGLOBE_MAX_CONNECTIONS
              value: "4096"
            - name: LODGLOBE_SHUTDOWN_TIMEOUT
              value: "20"
            # Compare mode's first request per data set answered from the cache: the values at n
            # decoded at start at the lowest CPU priority (server/README.md, --warm).
            - name: LODGLOBE_WARM
              value: "1"
          ports:
            - name: http
              containerPort: 8080
              protocol: TCP
          readinessProbe:
            httpGet:
              path: /readyz
              port: http
            periodSeconds: 5
            timeoutSeconds: 2
            failureThreshold: 2
          livenessProbe:
            httpGet:
              path: /healthz
              port: http
            initialDelaySeconds: 5
            periodSeconds: 10
            timeoutSeconds: 3
            failureThreshold: 3
          lifecycle:
            preStop:
              exec:
                command: ["/bin/sleep", "5"]
          resources:
            # Memory: the mapped .lod pages (shared, evictable page cache), the /mesh cache
            # (LODGLOBE_CACHE_MB) and mesh_at's working set for one large mesh.
            requests:
              cpu: 500m
              memory: 256Mi
            limits:
              cpu: "2"
              memory: 768Mi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: [ALL]
          volumeMounts:
            - name: data
              mountPath: /data
              readOnly: true
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: lodglobe-data
            readOnly: true
        - name: datasets
          configMap:
            name: lodglobe-datasets
