# The detection worker: consumes the splatscan.detection queue; KEDA scales it on that queue's length.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: worker-detection
  namespace: splatscan
  labels: {app.kubernetes.io/name: splatscan, app.kubernetes.io/component: worker-detection}
spec:
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/component: worker-detection}
  template:
    metadata:
      labels: {app.kubernetes.io/name: splatscan, app.kubernetes.io/component: worker-detection}
    spec:
      terminationGracePeriodSeconds: 120
      tolerations:
        - {key: nvidia.com/gpu, operator: Exists, effect: NoSchedule}
      containers:
        - name: worker
          image: splatscan/worker-cuda:latest
          command: ["python", "-m", "services.detection"]
          envFrom: [{configMapRef: {name: splatscan-config}}, {secretRef: {name: splatscan-secrets}}]
          resources:
            requests: {cpu: "4", memory: 24Gi, nvidia.com/gpu: 1}
            limits: {nvidia.com/gpu: 1, memory: 24Gi}
          volumeMounts: [{name: work, mountPath: /var/lib/splatscan/work}]
      volumes:
        - name: work
          emptyDir: {}
---
apiVersion: keda.sh/v1alpha1
kind: ScaledObject
metadata:
  name: worker-detection
  namespace: splatscan
spec:
  scaleTargetRef: {name: worker-detection}
  minReplicaCount: 0
  maxReplicaCount: 4
  cooldownPeriod: 600
  triggers:
    - type: redis
      metadata:
        address: redis.splatscan.svc:6379
        listName: splatscan.detection
        listLength: "1"
