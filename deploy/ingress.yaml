# An example Ingress for the API (ingress-nginx; other controllers have their own annotations).
# Replace the host, and either create the `splatscan-api-tls` Secret or let cert-manager do it
# (cert-manager.io/cluster-issuer). Videos go through the API (PUT /v1/scans/{id}/video, up to
# SPLATSCAN_MAX_UPLOAD_BYTES), so the body size limit is off and the request is streamed, not
# buffered by the proxy.
apiVersion: networking.k8s.io/v1
kind: Ingress
metadata:
  name: api
  namespace: splatscan
  labels: {app.kubernetes.io/name: splatscan, app.kubernetes.io/component: api}
  annotations:
    nginx.ingress.kubernetes.io/proxy-body-size: "0"
    nginx.ingress.kubernetes.io/proxy-request-buffering: "off"
    nginx.ingress.kubernetes.io/proxy-read-timeout: "3600"
    nginx.ingress.kubernetes.io/proxy-send-timeout: "3600"
spec:
  ingressClassName: nginx
  tls:
    - hosts: [splatscan.example.com]
      secretName: splatscan-api-tls
  rules:
    - host: splatscan.example.com
      http:
        paths:
          - path: /
            pathType: Prefix
            backend:
              service: {name: api, port: {name: http}}
