# The API: stateless, two replicas behind the `api` Service (deploy/ingress.yaml exposes it).
# The schema is upgraded by the `migrate` Job (deploy/migrate.yaml), not by every replica.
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
  strategy:
    rollingUpdate: {maxUnavailable: 0, maxSurge: 1}
  template:
    metadata:
      labels: {app.kubernetes.io/name: splatscan, app.kubernetes.io/component: api}
    spec:
      # an upload in flight is spooled to the work volume: let it finish before the pod goes
      terminationGracePeriodSeconds: 300
      containers:
        - name: api
          image: splatscan/api:latest
          command: ["python", "-m", "services.api", "--host", "0.0.0.0", "--port", "8000", "--workers", "1",
                    "--timeout-graceful-shutdown", "280"]
          ports: [{containerPort: 8000, name: http}]
          envFrom: [{configMapRef: {name: splatscan-config}}, {secretRef: {name: splatscan-secrets}}]
          readinessProbe:
            httpGet: {path: /health, port: http}
            periodSeconds: 10
          livenessProbe:
            httpGet: {path: /health, port: http}
            periodSeconds: 30
            failureThreshold: 4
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
  labels: {app.kubernetes.io/name: splatscan, app.kubernetes.io/component: api}
spec:
  selector: {app.kubernetes.io/component: api}
  ports: [{port: 80, targetPort: http, name: http}]
---
# a node drain or cluster upgrade takes API replicas down one at a time
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: api
  namespace: splatscan
  labels: {app.kubernetes.io/name: splatscan, app.kubernetes.io/component: api}
spec:
  minAvailable: 1
  selector:
    matchLabels: {app.kubernetes.io/component: api}
