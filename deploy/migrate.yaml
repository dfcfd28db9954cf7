# The schema upgrade, once per rollout: `python -m splatscan.infra.migrate` (Alembic to head).
# A Job's pod template cannot change once created, and the Job deletes itself an hour after it
# finished; to migrate again within that hour (a new image), `kubectl -n splatscan delete job
# migrate` first. Upgrades are written to be safe while the previous API version still runs.
apiVersion: batch/v1
kind: Job
metadata:
  name: migrate
  namespace: splatscan
  labels: {app.kubernetes.io/name: splatscan, app.kubernetes.io/component: migrate}
spec:
  backoffLimit: 6            # PostgreSQL may still be starting on a fresh install
  activeDeadlineSeconds: 1800
  ttlSecondsAfterFinished: 3600
  template:
    metadata:
      labels: {app.kubernetes.io/name: splatscan, app.kubernetes.io/component: migrate}
    spec:
      restartPolicy: Never
      containers:
        - name: migrate
          image: splatscan/api:latest
          command: ["python", "-m", "splatscan.infra.migrate"]
          envFrom: [{configMapRef: {name: splatscan-config}}, {secretRef: {name: splatscan-secrets}}]
          resources:
            requests: {cpu: 100m, memory: 256Mi}
            limits: {memory: 512Mi}
