apiVersion: networking.k8s.io/v1
kind: Ingress
metadata:
  name: lodglobe
  annotations:
    cert-manager.io/cluster-issuer: letsencrypt
spec:
  tls:
    - hosts: [globe.example.com]
      secretName: lodglobe-tls
  rules:
    - host: globe.example.com
      http:
        paths:
          - path: /
            pathType: Prefix
            backend:
              service:
                name: lodglobe
                port:
                  name: http
