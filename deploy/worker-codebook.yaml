# The codebook worker: consumes the splatscan.codebook queue; KEDA scales it on that queue's length.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: worker-codebook
  namespace: splatscan
  labels: {app.kubernetes.io/name: splatscan, app.kubernetes.io/component: worker-codebook}
spec:
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/component: worker-codebook}
  template:
    metadata:
      labels: {app.kubernetes.io/name: splatscan, app.kubernetes.io/component: worker-codebook}
    spec:
      terminationGracePeriodSeconds: 120
      containers:
        - name: worker
          image: splatscan/worker-cpu:latest
          command: ["python", "-m", "services.codebook"]
          envFrom: [{configMapRef: {name: splatscan-config}}, {secretRef: {name: splatscan-secrets}}]
          resources:
            requests: {cpu: "4", memory: 16Gi}
            limits: {memory: 16Gi}
          volumeMounts: [{name: work, mountPath: /var/lib/splatscan/work}]
      volumes:
        - name: work
          emptyDir: {}
---
apiVersion: keda.sh/v1alpha1
kind: ScaledObject
metadata:
  name: worker-codebook
  namespace: splatscan
spec:
  scaleTargetRef: {name: worker-codebook}
  minReplicaCount: 1
  maxReplicaCount: 8
  cooldownPeriod: 600
  triggers:
    - type: redis
      metadata:
        address: redis.splatscan.svc:6379
        listName: splatscan.codebook
        listLength: "1"
