apiVersion: v1
kind: Service
metadata:
  name: lodglobe
spec:
  type: ClusterIP
  # No sessionAffinity: a stream carries its own position (?from=K), any pod can continue it.
  selector:
    app.kubernetes.io/name: lodglobe
    app.kubernetes.io/component: server
  ports:
    - name: http
      port: 80
      targetPort: http
      protocol: TCP
