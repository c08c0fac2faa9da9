# ingress-nginx: WebSocket upgrades pass through by default; its 60 s proxy timeouts would cut a
# quiet stream (a paused client, or a done one waiting for its next target), so they are an hour.
# The server pings after half its own idle timeout (30 s) and closes dead peers itself.
apiVersion: networking.k8s.io/v1
kind: Ingress
metadata:
  name: lodglobe
  annotations:
    nginx.ingress.kubernetes.io/proxy-read-timeout: "3600"
    nginx.ingress.kubernetes.io/proxy-send-timeout: "3600"
    nginx.ingress.kubernetes.io/proxy-connect-timeout: "5"
    # Requests are GETs; the server refuses bodies over 16 KiB anyway.
    nginx.ingress.kubernetes.io/proxy-body-size: 16k
    # Stream batches go out as they are written (no buffering of WebSocket or chunk responses).
    nginx.ingress.kubernetes.io/proxy-buffering: "off"
spec:
  ingressClassName: nginx
  rules:
    - host: lodglobe.local
      http:
        paths:
          - path: /
            pathType: Prefix
            backend:
              service:
                name: lodglobe
                port:
                  name: http
