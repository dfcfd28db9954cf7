# The evaluation worker: consumes the splatscan.evaluation queue; KEDA scales it on that queue's length.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: worker-evaluation
  namespace: splatscan
  labels: {app.kubernetes.io/name: splatscan, app.kubernetes.io/component: worker-evaluation}
spec:
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/component: worker-evaluation}
  template:
    metadata:
      labels: {app.kubernetes.io/name: splatscan, app.kubernetes.io/component: worker-evaluation}
    spec:
      terminationGracePeriodSeconds: 120
      containers:
        - name: worker
          image: splatscan/worker-cpu:latest
          command: ["python", "-m", "services.evaluation"]
          envFrom: [{configMapRef: {name: splatscan-config}}, {secretRef: {name: splatscan-secrets}}]
          resources:
            requests: {cpu: "1", memory: 4Gi}
            limits: {memory: 4Gi}
          volumeMounts: [{name: work, mountPath: /var/lib/splatscan/work}]
      volumes:
        - name: work
          emptyDir: {}
---
apiVersion: keda.sh/v1alpha1
kind: ScaledObject
metadata:
  name: worker-evaluation
  namespace: splatscan
spec:
  scaleTargetRef: {name: worker-evaluation}
  minReplicaCount: 1
  maxReplicaCount: 2
  cooldownPeriod: 600
  triggers:
    - type: redis
      metadata:
        address: redis.splatscan.svc:6379
        listName: splatscan.evaluation
        listLength: "1"
