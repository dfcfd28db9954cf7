# Written by `python -m splatscan.infra.deploy_files` from splatscan/stages.py: edit the stage's
# declaration there, not this file.
# The design_check stage (the scan against its IFC design model, docs/design-check.md; a minute or two):
# a KEDA ScaledJob on the splatscan.design_check queue. Each
# queued message gets its own Job whose worker runs that one task and exits, so no scale-in ever
# stops a running stage (docs/kubernetes.md: why Jobs and not a scaled Deployment).
apiVersion: keda.sh/v1alpha1
kind: ScaledJob
metadata:
  name: worker-design-check
  namespace: splatscan
  labels: {app.kubernetes.io/name: splatscan, app.kubernetes.io/component: worker-design-check}
spec:
  jobTargetRef:
    parallelism: 1
    completions: 1
    # no retry inside the Job: a message still waiting gets a new Job from KEDA, and one the
    # failed pod had taken stays unacknowledged in Redis (the watchdog fails that stage, resumable)
    backoffLimit: 0
    # above the visibility timeout (the longest a stage may run before Redis redelivers it)
    # plus start-up: only a hung stage reaches it
    activeDeadlineSeconds: 46800
    template:
      metadata:
        labels: {app.kubernetes.io/name: splatscan, app.kubernetes.io/component: worker-design-check}
        annotations:
          # node autoscalers leave a node alone while a stage runs on it
          cluster-autoscaler.kubernetes.io/safe-to-evict: "false"
          karpenter.sh/do-not-disrupt: "true"
      spec:
        restartPolicy: Never
        # SIGTERM is Celery's warm shutdown: the task runs on to its end. A stage publishes only
        # when it finished (no partial checkpoint survives the pod), so the grace is the
        # visibility timeout, the bound on a whole stage.
        terminationGracePeriodSeconds: 43200
        containers:
          - name: worker
            image: splatscan/worker-cpu:latest
            # --one-task: take one message, run it, exit 0; --idle-exit-s: exit 0 when no message
            # came (another Job took it) — `splatscan worker`, see docs/kubernetes.md
            command: ["python", "-m", "splatscan", "worker", "--stage", "design_check", "--one-task", "--idle-exit-s", "120"]
            envFrom: [{configMapRef: {name: splatscan-config}}, {secretRef: {name: splatscan-secrets}}]
            resources:
              requests: {cpu: "1", memory: 4Gi}
              limits: {memory: 4Gi}
            volumeMounts: [{name: work, mountPath: /var/lib/splatscan/work}]
        volumes:
          - name: work
            emptyDir: {}
  pollingInterval: 15
  minReplicaCount: 0
  maxReplicaCount: 2
  successfulJobsHistoryLimit: 5
  failedJobsHistoryLimit: 10
  # a changed ScaledJob (new image) applies to new Jobs only; the default would delete the
  # running ones
  rollout: {strategy: gradual}
  scalingStrategy:
    # the list holds only waiting messages (a started task left it): new Jobs = waiting
    # messages − Jobs not yet running, within maxReplicaCount
    strategy: accurate
  triggers:
    - type: redis
      metadata:
        # the KEDA operator runs in its own namespace: the broker of SPLATSCAN_BROKER_URL by its full name
        address: redis.splatscan.svc.cluster.local:6379
        databaseIndex: "0"
        listName: splatscan.design_check
        listLength: "1"
---
# Voluntary evictions (kubectl drain, cluster upgrades) wait until the running stages finished:
# minAvailable is at least maxReplicaCount, so no pod of this stage is ever evicted. A pod that
# finished no longer counts, and the drain goes on.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: worker-design-check
  namespace: splatscan
  labels: {app.kubernetes.io/name: splatscan, app.kubernetes.io/component: worker-design-check}
spec:
  minAvailable: 2
  selector:
    matchLabels: {app.kubernetes.io/component: worker-design-check}
