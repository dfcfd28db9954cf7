apiVersion: apps/v1
kind: Deployment
metadata:
  name: api
  namespace: splatscan
  labels: {app.kubernetes.io/name: splatscan, app.kubernetes.io/component: api}
spec:
  replicas: 2
  selector:
    matchLabels: {app.kubernetes.io/component: api}
  template:
    metadata:
      labels: {app.kubernetes.io/name: splatscan, app.kubernetes.io/component: api}
    spec:
      initContainers:
        - name: migrate
          image: splatscan/api:latest
          command: ["python", "-m", "splatscan.infra.migrate"]
          envFrom: [{configMapRef: {name: splatscan-config}}, {secretRef: {name: splatscan-secrets}}]
      containers:
        - name: api
          image: splatscan/api:latest
          command: ["uvicorn", "services.api.app:app", "--host", "0.0.0.0", "--port", "8000", "--workers", "1"]
          ports: [{containerPort: 8000, name: http}]
          envFrom: [{configMapRef: {name: splatscan-config}}, {secretRef: {name: splatscan-secrets}}]
          readinessProbe:
            httpGet: {path: /health, port: http}
          resources:
            requests: {cpu: "500m", memory: 512Mi}
            limits: {memory: 2Gi}
          volumeMounts: [{name: work, mountPath: /var/lib/splatscan/work}]
      volumes:
        - name: work
          emptyDir: {sizeLimit: 50Gi}   # uploads are spooled here before going to the object store
---
apiVersion: v1
kind: Service
metadata:
  name: api
  namespace: splatscan
spec:
  selector: {app.kubernetes.io/component: api}
  ports: [{port: 80, targetPort: http, name: http}]
