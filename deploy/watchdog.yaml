# The watchdog: fails stage runs whose worker stopped heartbeating (the error names the stage to
# resume from) and re-sends stages whose queue message was lost. One replica is enough.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: watchdog
  namespace: splatscan
  labels: {app.kubernetes.io/name: splatscan, app.kubernetes.io/component: watchdog}
spec:
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/component: watchdog}
  template:
    metadata:
      labels: {app.kubernetes.io/name: splatscan, app.kubernetes.io/component: watchdog}
    spec:
      containers:
        - name: watchdog
          image: splatscan/api:latest
          command: ["python", "-m", "splatscan", "watchdog"]
          envFrom: [{configMapRef: {name: splatscan-config}}, {secretRef: {name: splatscan-secrets}}]
          resources:
            requests: {cpu: 50m, memory: 256Mi}
            limits: {memory: 512Mi}
