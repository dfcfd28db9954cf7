# The reconstruction worker: consumes the splatscan.reconstruction queue; KEDA scales it on that queue's length.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: worker-reconstruction
  namespace: splatscan
  labels: {app.kubernetes.io/name: splatscan, app.kubernetes.io/component: worker-reconstruction}
spec:
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/component: worker-reconstruction}
  template:
    metadata:
      labels: {app.kubernetes.io/name: splatscan, app.kubernetes.io/component: worker-reconstruction}
    spec:
      terminationGracePeriodSeconds: 120
      tolerations:
        - {key: nvidia.com/gpu, operator: Exists, effect: NoSchedule}
      containers:
        - name: worker
          image: splatscan/worker-cuda:latest
          command: ["python", "-m", "services.reconstruction"]
          envFrom: [{configMapRef: {name: splatscan-config}}, {secretRef: {name: splatscan-secrets}}]
          resources:
            requests: {cpu: "8", memory: 48Gi, nvidia.com/gpu: 1}
            limits: {nvidia.com/gpu: 1, memory: 48Gi}
          volumeMounts: [{name: work, mountPath: /var/lib/splatscan/work}]
      volumes:
        - name: work
          emptyDir: {}
---
apiVersion: keda.sh/v1alpha1
kind: ScaledObject
metadata:
  name: worker-reconstruction
  namespace: splatscan
spec:
  scaleTargetRef: {name: worker-reconstruction}
  minReplicaCount: 0
  maxReplicaCount: 4
  cooldownPeriod: 600
  triggers:
    - type: redis
      metadata:
        address: redis.splatscan.svc:6379
        listName: splatscan.reconstruction
        listLength: "1"
