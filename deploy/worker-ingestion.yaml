# The ingestion worker: consumes the splatscan.ingestion queue; KEDA scales it on that queue's length.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: worker-ingestion
  namespace: splatscan
  labels: {app.kubernetes.io/name: splatscan, app.kubernetes.io/component: worker-ingestion}
spec:
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/component: worker-ingestion}
  template:
    metadata:
      labels: {app.kubernetes.io/name: splatscan, app.kubernetes.io/component: worker-ingestion}
    spec:
      terminationGracePeriodSeconds: 120
      containers:
        - name: worker
          image: splatscan/worker-cpu:latest
          command: ["python", "-m", "services.ingestion"]
          envFrom: [{configMapRef: {name: splatscan-config}}, {secretRef: {name: splatscan-secrets}}]
          resources:
            requests: {cpu: "2", memory: 4Gi}
            limits: {memory: 4Gi}
          volumeMounts: [{name: work, mountPath: /var/lib/splatscan/work}]
      volumes:
        - name: work
          emptyDir: {}
---
apiVersion: keda.sh/v1alpha1
kind: ScaledObject
metadata:
  name: worker-ingestion
  namespace: splatscan
spec:
  scaleTargetRef: {name: worker-ingestion}
  minReplicaCount: 1
  maxReplicaCount: 4
  cooldownPeriod: 600
  triggers:
    - type: redis
      metadata:
        address: redis.splatscan.svc:6379
        listName: splatscan.ingestion
        listLength: "1"
