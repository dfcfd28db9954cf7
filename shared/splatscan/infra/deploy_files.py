"""The stage workers of the deployment files, written from ``splatscan.stages`` (each stage's
``queue`` and ``worker``): ``deploy/worker-<stage>.yaml`` (a KEDA ScaledJob and its disruption
budget), the worker entries of ``deploy/kustomization.yaml`` and the block of worker services in
``docker-compose.yml`` between its two marker lines. A new or changed stage needs no edit of
those files by hand:

    python -m splatscan.infra.deploy_files          # rewrite them from stages.py
    python -m splatscan.infra.deploy_files --check  # exit 1, naming the files, when they differ

(tests/services/test_deploy.py runs the check). Everything else in the files is kept as it is."""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from splatscan.stages import SPECS, StageSpec

BEGIN = "  # BEGIN stage workers: written by `python -m splatscan.infra.deploy_files` from splatscan/stages.py\n"
END = "  # END stage workers\n"
IDLE_EXIT_S = 120  # a Job that found no message (a sibling took it) gives its node back after this
DEFAULT_PREFIX = "splatscan"  # deploy/config.yaml's SPLATSCAN_QUEUE_PREFIX
MODELS_PVC = """---
# Model weights for the detector, filled once (docs/kubernetes.md); read-only in the workers.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: splatscan-models
  namespace: splatscan
  labels: {app.kubernetes.io/name: splatscan}
spec:
  accessModes: [ReadWriteMany]
  resources: {requests: {storage: 20Gi}}
"""


def worker_command(stage: str) -> list[str]:
    return ["python", "-m", "splatscan", "worker", "--stage", stage]


def _image(s: StageSpec) -> str:
    return f"splatscan/worker-{'cuda' if s.worker.gpu else 'cpu'}:latest"


def _flow(items: list[str]) -> str:
    return "[" + ", ".join(f'"{i}"' for i in items) + "]"


def k8s_name(stage: str) -> str:
    """The stage's worker as Kubernetes names it (``worker-<stage>``, a DNS-1123 label: no ``_``)."""
    return f"worker-{stage.replace('_', '-')}"


def k8s_worker(s: StageSpec, prefix: str = DEFAULT_PREFIX) -> str:
    """``deploy/worker-<stage>.yaml``."""
    w, name = s.worker, k8s_name(s.name)
    labels = f"{{app.kubernetes.io/name: splatscan, app.kubernetes.io/component: {name}}}"
    gpu = ", nvidia.com/gpu: 1" if w.gpu else ""
    tolerations = ("        tolerations:\n          - {key: nvidia.com/gpu, operator: Exists, effect: NoSchedule}\n"
                   if w.gpu else "")
    mounts = "[{name: work, mountPath: /var/lib/splatscan/work}"
    mounts += ", {name: models, mountPath: /models, readOnly: true}]" if w.models else "]"
    models_volume = ("          - name: models   # OWLv2 and SAM weights: job params detection.owlv2=/models/…, "
                     "detection.sam=/models/…\n"
                     "            persistentVolumeClaim: {claimName: splatscan-models, readOnly: true}\n"
                     if w.models else "")
    command = _flow([*worker_command(s.name), "--one-task", "--idle-exit-s", str(IDLE_EXIT_S)])
    return f"""# Written by `python -m splatscan.infra.deploy_files` from splatscan/stages.py: edit the stage's
# declaration there, not this file.
# The {s.name} stage ({w.about}):
# a KEDA ScaledJob on the {prefix}.{s.queue} queue. Each
# queued message gets its own Job whose worker runs that one task and exits, so no scale-in ever
# stops a running stage (docs/kubernetes.md: why Jobs and not a scaled Deployment).
apiVersion: keda.sh/v1alpha1
kind: ScaledJob
metadata:
  name: {name}
  namespace: splatscan
  labels: {labels}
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
        labels: {labels}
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
{tolerations}        containers:
          - name: worker
            image: {_image(s)}
            # --one-task: take one message, run it, exit 0; --idle-exit-s: exit 0 when no message
            # came (another Job took it) — `splatscan worker`, see docs/kubernetes.md
            command: {command}
            envFrom: [{{configMapRef: {{name: splatscan-config}}}}, {{secretRef: {{name: splatscan-secrets}}}}]
            resources:
              requests: {{cpu: "{w.cpu}", memory: {w.memory_gib}Gi{gpu}}}
              limits: {{memory: {w.memory_gib}Gi{gpu}}}
            volumeMounts: {mounts}
        volumes:
          - name: work
            emptyDir: {{}}
{models_volume}  pollingInterval: 15
  minReplicaCount: 0
  maxReplicaCount: {w.max_replicas}
  successfulJobsHistoryLimit: 5
  failedJobsHistoryLimit: 10
  # a changed ScaledJob (new image) applies to new Jobs only; the default would delete the
  # running ones
  rollout: {{strategy: gradual}}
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
        listName: {prefix}.{s.queue}
        listLength: "1"
---
# Voluntary evictions (kubectl drain, cluster upgrades) wait until the running stages finished:
# minAvailable is at least maxReplicaCount, so no pod of this stage is ever evicted. A pod that
# finished no longer counts, and the drain goes on.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: {name}
  namespace: splatscan
  labels: {labels}
spec:
  minAvailable: {w.max_replicas}
  selector:
    matchLabels: {{app.kubernetes.io/component: {name}}}
""" + (MODELS_PVC if w.models else "")


def compose_workers() -> str:
    """The block of worker services in ``docker-compose.yml`` (markers included)."""
    out, built = [BEGIN], set()
    for s in SPECS:
        w, image = s.worker, _image(s)
        out.append(f"  {s.name}:\n    # {w.about}\n")
        out.append("    <<: [*worker, *gpu]\n" if w.gpu else "    <<: *worker\n")
        if image not in built:  # each image built once, by its first service
            built.add(image)
            dockerfile = f"docker/worker-{'cuda' if w.gpu else 'cpu'}.Dockerfile"
            out.append(f"    build: {{context: ., dockerfile: {dockerfile}}}\n")
        out.append(f"    image: {image}\n    command: {_flow(worker_command(s.name))}\n")
        if w.models:
            out.append("    volumes:\n      - work:/var/lib/splatscan/work\n"
                       "      - ${SPLATSCAN_MODELS_DIR:-./models}:/models:ro\n")
        out.append("\n")
    out.append(END)
    return "".join(out)


def _with_compose_workers(text: str, path: Path) -> str:
    if text.count(BEGIN) != 1 or text.count(END) != 1:
        raise SystemExit(f"{path}: the worker block's marker lines are missing or doubled; put\n{BEGIN}{END}"
                         f"where the stage workers go under services:")
    head, rest = text.split(BEGIN)
    return head + compose_workers() + rest.split(END, 1)[1]


def _with_kustomization_workers(text: str) -> str:
    """The ``- worker-*.yaml`` entries replaced, in place, by one per stage."""
    lines = text.splitlines(keepends=True)
    first = next((i for i, line in enumerate(lines) if re.fullmatch(r"\s*- worker-[\w-]+\.yaml\s*", line)), None)
    kept = [line for line in lines if not re.fullmatch(r"\s*- worker-[\w-]+\.yaml\s*", line)]
    at = first if first is not None else len(kept)
    return "".join(kept[:at] + [f"  - {k8s_name(s.name)}.yaml\n" for s in SPECS] + kept[at:])


def expected(root: Path) -> dict[Path, str | None]:
    """Each file the stages decide and its content (None: a worker file of no stage, removed)."""
    deploy = root / "deploy"
    files: dict[Path, str | None] = {deploy / f"{k8s_name(s.name)}.yaml": k8s_worker(s) for s in SPECS}
    for old in deploy.glob("worker-*.yaml"):
        files.setdefault(old, None)
    kustomization, compose = deploy / "kustomization.yaml", root / "docker-compose.yml"
    files[kustomization] = _with_kustomization_workers(kustomization.read_text())
    files[compose] = _with_compose_workers(compose.read_text(), compose)
    return files


def stale(root: Path) -> list[Path]:
    """The files that differ from what the stages decide."""
    out = []
    for path, text in expected(root).items():
        current = path.read_text() if path.is_file() else None
        if current != text:
            out.append(path)
    return out


def write(root: Path) -> list[Path]:
    changed = stale(root)
    for path, text in expected(root).items():
        if path in changed:
            if text is None:
                path.unlink()
            else:
                path.write_text(text)
    return changed


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m splatscan.infra.deploy_files",
                                     description=(__doc__ or "").split("\n\n")[0])
    parser.add_argument("root", nargs="?", type=Path, default=Path.cwd(), help="the repository (default: here)")
    parser.add_argument("--check", action="store_true", help="change nothing; exit 1 when a file differs")
    args = parser.parse_args(argv)
    if not (args.root / "docker-compose.yml").is_file():
        parser.error(f"{args.root} holds no docker-compose.yml: run it in the repository or name the repository")
    paths = stale(args.root) if args.check else write(args.root)
    for p in paths:
        print(f"{'differs' if args.check else 'written'}: {p.relative_to(args.root)}")
    if args.check and paths:
        print("run `python -m splatscan.infra.deploy_files` to write them from splatscan/stages.py", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
