"""The Kubernetes manifests (deploy/, `kubectl apply -k deploy/`), rendered the way kubectl
renders them when a kustomize is installed, and from the kustomization's resource list with
PyYAML in any case; every property is checked on each rendering."""

import shutil
import subprocess
from pathlib import Path
from urllib.parse import urlsplit

import pytest
import yaml
from test_deploy import _check_command

from splatscan.infra.deploy_files import k8s_name, worker_command
from splatscan.infra.queue import STAGES, queue_name
from tests.timing import scaled

ROOT = Path(__file__).parents[2]
DEPLOY = ROOT / "deploy"
GPU_STAGES = ("reconstruction", "detection")
LOCAL_HOSTS = ("localhost", "127.0.0.1", "0.0.0.0", "::1")
POD_KINDS = ("Deployment", "StatefulSet", "Job")


def _render_pyyaml() -> list[dict]:
    kustomization = yaml.safe_load((DEPLOY / "kustomization.yaml").read_text())
    namespace = kustomization.get("namespace")
    docs = []
    for resource in kustomization["resources"]:
        for doc in yaml.safe_load_all((DEPLOY / resource).read_text()):
            if doc:
                if namespace and doc["kind"] != "Namespace":
                    doc.setdefault("metadata", {})["namespace"] = namespace
                docs.append(doc)
    return docs


def _kustomize_command() -> list[str] | None:
    if shutil.which("kustomize"):
        return ["kustomize", "build", str(DEPLOY)]
    if shutil.which("kubectl"):
        return ["kubectl", "kustomize", str(DEPLOY)]
    return None


def _render_kustomize() -> list[dict]:
    out = subprocess.run(_kustomize_command(), check=True, capture_output=True, text=True, timeout=scaled(120)).stdout
    return [d for d in yaml.safe_load_all(out) if d]


RENDERERS = [pytest.param(_render_pyyaml, id="pyyaml"),
             pytest.param(_render_kustomize, id="kustomize",
                          marks=pytest.mark.skipif(_kustomize_command() is None, reason="no kustomize/kubectl"))]


@pytest.fixture(params=RENDERERS, scope="module")
def docs(request) -> list[dict]:
    return request.param()


def _by_kind(docs, kind: str) -> dict[str, dict]:
    return {d["metadata"]["name"]: d for d in docs if d["kind"] == kind}


def _config(docs) -> dict[str, str]:
    (config,) = [d for d in docs if d["kind"] == "ConfigMap" and d["metadata"]["name"] == "splatscan-config"]
    return config["data"]


def _pod_spec(doc: dict) -> dict | None:
    if doc["kind"] in POD_KINDS:
        return doc["spec"]["template"]["spec"]
    if doc["kind"] == "ScaledJob":
        return doc["spec"]["jobTargetRef"]["template"]["spec"]
    return None


def _pod_labels(doc: dict) -> dict:
    template = doc["spec"]["jobTargetRef"]["template"] if doc["kind"] == "ScaledJob" else doc["spec"]["template"]
    return template.get("metadata", {}).get("labels", {})


def _containers(doc: dict) -> list[dict]:
    spec = _pod_spec(doc) or {}
    return spec.get("initContainers", []) + spec.get("containers", [])


def _worker(docs, stage: str) -> tuple[dict, dict]:
    job = _by_kind(docs, "ScaledJob")[k8s_name(stage)]
    (container,) = _pod_spec(job)["containers"]
    return job, container


def _service_of(host: str, namespace: str) -> str:
    """The Service a host name means from inside ``namespace`` (or from another namespace, as
    the KEDA operator reaches it), or '' for a name outside the cluster."""
    parts = host.split(".")
    if len(parts) == 1:
        return parts[0]
    if parts[1] == namespace and parts[2:] in (["svc"], ["svc", "cluster", "local"]):
        return parts[0]
    return ""


def _host_port(address: str) -> tuple[str, int]:
    host, _, port = address.rpartition(":")
    return host, int(port)


def test_k8s_every_stage_is_a_scaledjob_on_its_own_queue(docs):
    config = _config(docs)
    prefix = config["SPLATSCAN_QUEUE_PREFIX"]
    scaled_objects = [d["spec"]["scaleTargetRef"]["name"] for d in docs if d["kind"] == "ScaledObject"]
    deployments = _by_kind(docs, "Deployment")
    broker = urlsplit(config["SPLATSCAN_BROKER_URL"])
    services = _by_kind(docs, "Service")
    queues = set()
    for stage in STAGES:
        job, _ = _worker(docs, stage)
        assert k8s_name(stage) not in deployments and k8s_name(stage) not in scaled_objects, stage
        spec = job["spec"]
        (trigger,) = spec["triggers"]
        meta = trigger["metadata"]
        assert trigger["type"] == "redis" and meta["listName"] == queue_name(stage, prefix), stage
        queues.add(meta["listName"])
        assert int(meta["listLength"]) == 1, f"{stage}: one Job per queued message"
        # the list holds waiting messages only: any other strategy over- or under-counts Jobs
        assert spec["scalingStrategy"]["strategy"] == "accurate", stage
        assert spec["rollout"]["strategy"] == "gradual", f"{stage}: an apply must not delete running Jobs"
        assert spec.get("minReplicaCount", 0) == 0 and spec["maxReplicaCount"] >= 1
        # the trigger watches the very Redis database the workers consume
        host, port = _host_port(meta["address"])
        assert port == (broker.port or 6379), stage
        assert int(meta.get("databaseIndex", 0)) == int(broker.path.lstrip("/") or 0), stage
        assert _service_of(host, job["metadata"]["namespace"]) == _service_of(broker.hostname, "splatscan") != "", \
            f"{stage}: trigger {host} is not the broker {broker.hostname} by a name the KEDA operator resolves"
        assert "." in host, f"{stage}: the KEDA operator runs in its own namespace: {host} does not resolve there"
    assert len(queues) == len(STAGES)
    assert _service_of(broker.hostname, "splatscan") in services


def test_k8s_workers_run_one_task_and_exit(docs):
    for stage in STAGES:
        job, container = _worker(docs, stage)
        command = container["command"]
        assert command[:6] == worker_command(stage), stage
        _check_command(command)
        assert "--one-task" in command, f"{stage}: a Job's worker must exit after its task"
        idle = command[command.index("--idle-exit-s") + 1]
        assert 0 < int(idle) <= 600, f"{stage}: a Job that found no message must give its node back"
        target = job["spec"]["jobTargetRef"]
        assert target.get("parallelism", 1) == 1 and target.get("completions", 1) == 1, stage
        assert target["backoffLimit"] == 0, stage
        assert _pod_spec(job)["restartPolicy"] == "Never", stage


def test_k8s_gpu_stages_request_a_gpu_and_cpu_stages_none(docs):
    for stage in STAGES:
        job, container = _worker(docs, stage)
        resources = container["resources"]
        gpus = [int(resources.get(k, {}).get("nvidia.com/gpu", 0)) for k in ("requests", "limits")]
        tolerated = any(t.get("key") == "nvidia.com/gpu" for t in _pod_spec(job).get("tolerations", []))
        if stage in GPU_STAGES:
            assert gpus == [1, 1] and tolerated, stage
            assert container["image"].startswith("splatscan/worker-cuda:"), stage
        else:
            assert gpus == [0, 0] and not tolerated, stage
            assert container["image"].startswith("splatscan/worker-cpu:"), stage
        assert "memory" in resources["requests"] and resources["limits"]["memory"] == resources["requests"]["memory"]
    (detection,) = [c for c in _worker(docs, "detection")[1]["volumeMounts"] if c["name"] == "models"]
    assert detection["mountPath"] == "/models" and detection["readOnly"] is True


def test_k8s_termination_grace_covers_a_whole_stage(docs):
    """A stage publishes only when it finished and keeps no checkpoint past its pod, so its
    checkpoint interval is the stage itself, bounded by the visibility timeout."""
    from splatscan.infra.settings import Settings

    config = _config(docs)
    visibility = int(config["SPLATSCAN_VISIBILITY_TIMEOUT_S"])
    defaults = Settings.model_fields
    stale = float(config.get("SPLATSCAN_WATCHDOG_STALE_S", defaults["watchdog_stale_s"].default))
    heartbeat = float(config.get("SPLATSCAN_HEARTBEAT_S", defaults["heartbeat_s"].default))
    assert visibility >= 6 * 3600 and heartbeat * 4 <= stale < visibility
    for stage in STAGES:
        job, _ = _worker(docs, stage)
        grace = _pod_spec(job)["terminationGracePeriodSeconds"]
        assert grace >= visibility, f"{stage}: grace {grace} s < the {visibility} s a stage may run"
        deadline = job["spec"]["jobTargetRef"].get("activeDeadlineSeconds")
        assert deadline is None or deadline > visibility, f"{stage}: the Job deadline cuts a legitimate run"
        annotations = job["spec"]["jobTargetRef"]["template"]["metadata"]["annotations"]
        assert annotations["cluster-autoscaler.kubernetes.io/safe-to-evict"] == "false", stage


def test_k8s_migrations_only_in_the_migrate_job(docs):
    runs = [(d["kind"], d["metadata"]["name"], c["name"]) for d in docs for c in _containers(d)
            if "splatscan.infra.migrate" in " ".join(c.get("command", []) + c.get("args", []))]
    assert runs == [("Job", "migrate", "migrate")]
    for d in docs:
        assert not (_pod_spec(d) or {}).get("initContainers"), f"{d['kind']}/{d['metadata']['name']}: initContainers"
    job = _by_kind(docs, "Job")["migrate"]
    assert job["spec"]["template"]["spec"]["restartPolicy"] in ("Never", "OnFailure")
    assert job["spec"].get("ttlSecondsAfterFinished") is not None, "a finished Job blocks the next rollout's"
    (container,) = job["spec"]["template"]["spec"]["containers"]
    assert container["image"].startswith("splatscan/api:")
    assert {"configMapRef": {"name": "splatscan-config"}} in container["envFrom"]
    assert {"secretRef": {"name": "splatscan-secrets"}} in container["envFrom"]


def _selects(pdb: dict, labels: dict) -> bool:
    match = pdb["spec"]["selector"]["matchLabels"]
    return all(labels.get(k) == v for k, v in match.items())


def test_k8s_disruption_budgets(docs):
    pdbs = _by_kind(docs, "PodDisruptionBudget")
    api = _by_kind(docs, "Deployment")["api"]
    (api_pdb,) = [p for p in pdbs.values() if _selects(p, _pod_labels(api))]
    replicas = api["spec"]["replicas"]
    if "minAvailable" in api_pdb["spec"]:
        assert 1 <= api_pdb["spec"]["minAvailable"] < replicas, "the API must stay up and nodes drainable"
    else:
        assert 1 <= api_pdb["spec"]["maxUnavailable"] < replicas
    for stage in STAGES:
        job, _ = _worker(docs, stage)
        (pdb,) = [p for p in pdbs.values() if _selects(p, _pod_labels(job))]
        # Job pods have no scale subresource: only an integer minAvailable works, and at least
        # maxReplicaCount of them means no running stage is ever evicted
        assert isinstance(pdb["spec"]["minAvailable"], int) and "maxUnavailable" not in pdb["spec"], stage
        assert pdb["spec"]["minAvailable"] >= job["spec"]["maxReplicaCount"], stage
    for d in docs:
        if _pod_spec(d) is not None:
            owners = [name for name, p in pdbs.items() if _selects(p, _pod_labels(d))]
            assert len(owners) <= 1, f"{d['metadata']['name']}: in PDBs {owners} (evictions would fail)"


def test_k8s_ingress_routes_to_the_api(docs):
    (ingress,) = _by_kind(docs, "Ingress").values()
    api, service = _by_kind(docs, "Deployment")["api"], _by_kind(docs, "Service")["api"]
    assert all(_pod_labels(api).get(k) == v for k, v in service["spec"]["selector"].items())
    (container,) = api["spec"]["template"]["spec"]["containers"]
    port_names = {p["name"] for p in container["ports"]}
    port_numbers = {p["containerPort"] for p in container["ports"]}
    assert {p["targetPort"] for p in service["spec"]["ports"]} <= port_names | port_numbers
    backends = [p["backend"]["service"] for rule in ingress["spec"]["rules"] for p in rule["http"]["paths"]]
    assert backends
    for backend in backends:
        assert backend["name"] == "api"
        port = backend["port"]
        assert port.get("name") in {p.get("name") for p in service["spec"]["ports"]} or \
            port.get("number") in {p["port"] for p in service["spec"]["ports"]}
    assert ingress["metadata"]["annotations"]["nginx.ingress.kubernetes.io/proxy-body-size"] == "0", \
        "videos are uploaded through the API"


def _env_file(path: Path) -> dict[str, str]:
    return dict(line.split("=", 1) for line in path.read_text().splitlines()
                if line.strip() and not line.startswith("#"))


def test_k8s_no_local_endpoints_and_no_committed_secrets(docs):
    assert not [d["metadata"]["name"] for d in docs if d["kind"] == "Secret"], "secrets are created, not committed"
    example = _env_file(DEPLOY / "secrets.env.example")
    values = {**{f"ConfigMap/{d['metadata']['name']}/{k}": str(v) for d in docs if d["kind"] == "ConfigMap"
                 for k, v in d.get("data", {}).items()},
              **{f"secrets.env.example/{k}": v for k, v in example.items()},
              **{f"ScaledJob/{d['metadata']['name']}/address": t["metadata"].get("address", "")
                 for d in docs if d["kind"] == "ScaledJob" for t in d["spec"]["triggers"]}}
    for where, value in values.items():
        assert not any(h in value.lower() for h in LOCAL_HOSTS), f"{where}={value}: a local endpoint"
    config = _config(docs)
    services = _by_kind(docs, "Service")
    for key in ("SPLATSCAN_BROKER_URL", "SPLATSCAN_STORAGE__ENDPOINT"):
        value = config[key] if "://" in config[key] else f"tcp://{config[key]}"
        svc = _service_of(urlsplit(value).hostname, "splatscan")
        assert svc in services and urlsplit(value).port in {p["port"] for p in services[svc]["spec"]["ports"]}, key
    assert config["SPLATSCAN_ENVIRONMENT"] == "production"
    assert "SPLATSCAN_API_KEY_PEPPER" not in config and "SPLATSCAN_DATABASE_URL" not in config
    for pod in (d for d in docs if _pod_spec(d) is not None and d["metadata"]["name"] != "minio-create-bucket"):
        for c in _containers(pod):
            if c["image"].startswith("splatscan/"):
                assert {"secretRef": {"name": "splatscan-secrets"}} in c["envFrom"], pod["metadata"]["name"]


def test_k8s_secrets_example_names_real_settings_and_is_refused_as_is():
    from pydantic import ValidationError

    from splatscan.infra.settings import Settings, StorageSettings

    example = _env_file(DEPLOY / "secrets.env.example")
    infra = {"POSTGRES_USER", "POSTGRES_PASSWORD", "POSTGRES_DB", "MINIO_ROOT_USER", "MINIO_ROOT_PASSWORD"}
    for key in example:
        if key in infra:
            continue
        name = key.removeprefix("SPLATSCAN_").lower()
        outer, _, inner = name.partition("__")
        assert (inner in StorageSettings.model_fields) if inner else (outer in Settings.model_fields), key
    assert {"SPLATSCAN_API_KEY_PEPPER", "SPLATSCAN_DATABASE_URL", "SPLATSCAN_STORAGE__SECRET_KEY"} <= set(example)
    url = urlsplit(example["SPLATSCAN_DATABASE_URL"])
    assert (url.username, url.password, url.path.lstrip("/")) == (
        example["POSTGRES_USER"], example["POSTGRES_PASSWORD"], example["POSTGRES_DB"])
    assert (example["SPLATSCAN_STORAGE__ACCESS_KEY"], example["SPLATSCAN_STORAGE__SECRET_KEY"]) == (
        example["MINIO_ROOT_USER"], example["MINIO_ROOT_PASSWORD"])
    env = {k.removeprefix("SPLATSCAN_").lower(): v for k, v in example.items() if k.startswith("SPLATSCAN_")}
    storage = {k.split("__", 1)[1]: env.pop(k) for k in list(env) if k.startswith("storage__")}
    with pytest.raises(ValidationError, match="PEPPER"):
        Settings(_env_file=None, environment="production", storage=storage, **env)


def test_k8s_every_command_names_a_real_module(docs):
    checked = 0
    for d in docs:
        for c in _containers(d):
            if c["image"].startswith("splatscan/"):
                _check_command(c["command"])
                checked += 1
    assert checked >= len(STAGES) + 3  # the stages, the API, the watchdog, the migration


def test_k8s_worker_entry_takes_the_one_task_flags(monkeypatch):
    """The flags of the ScaledJobs' command are the worker entry's own: Celery never sees them
    (it would refuse to start on an unknown option)."""
    import logging

    import services.worker
    from splatscan.infra import log_redaction

    seen = []
    monkeypatch.setattr(services.worker.celery_app, "worker_main", lambda argv: seen.append(argv))
    monkeypatch.setattr(log_redaction, "install_log_redaction", lambda *a, **k: None)
    monkeypatch.setattr(logging, "basicConfig", lambda *a, **k: None)
    services.worker.main("evaluation", ["--one-task", "--idle-exit-s", "120"])
    (argv,) = seen
    assert "--one-task" not in argv and "--idle-exit-s" not in argv and "120" not in argv
    assert argv[argv.index("--pool") + 1] == "solo"


def test_a_one_task_worker_with_nothing_queued_exits_cleanly(tmp_path):
    """A ScaledJob's pod whose message a sibling took: the real worker process (real Redis)
    exits 0 after --idle-exit-s instead of holding its node."""
    import os
    import subprocess
    import sys
    import time
    import uuid

    env = {**os.environ, "SPLATSCAN_BROKER_URL": "redis://127.0.0.1:6379/11",
           "SPLATSCAN_QUEUE_PREFIX": f"idle-{uuid.uuid4().hex[:8]}", "SPLATSCAN_WORK_DIR": str(tmp_path),
           "SPLATSCAN_DATABASE_URL": f"sqlite:///{tmp_path / 'db.sqlite'}"}
    t0 = time.monotonic()
    done = subprocess.run([sys.executable, "-m", "splatscan", "worker", "--stage", "evaluation", "--one-task",
                           "--idle-exit-s", "2"],
                          env=env, cwd=ROOT, capture_output=True, text=True, timeout=scaled(120))
    assert done.returncode == 0, done.stderr[-2000:]
    assert time.monotonic() - t0 < 100
