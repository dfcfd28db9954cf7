"""The deployment files parse, and every command they run names a real module and queue."""

import importlib
import importlib.util
from pathlib import Path

import pytest
import yaml

from services.worker import load_stage_task
from splatscan.infra import deploy_files
from splatscan.infra.deploy_files import k8s_name, worker_command
from splatscan.infra.queue import STAGES, celery_app, queue_name, task_name

ROOT = Path(__file__).parents[2]


def _module_of(command: list[str]) -> str:
    if command[:2] == ["python", "-m"]:
        return command[2]
    if command[0] == "uvicorn":
        return command[1].split(":")[0]
    if command[0] == "celery":
        return command[command.index("-A") + 1].split(":")[0]
    raise AssertionError(f"unexpected command {command}")


def _check_command(command: list[str]) -> None:
    module = _module_of(command)
    spec = importlib.util.find_spec(module)
    assert spec is not None, f"{command}: no module {module}"
    if command[:2] == ["python", "-m"] and spec.submodule_search_locations is not None:
        assert importlib.util.find_spec(f"{module}.__main__") is not None, f"{command}: package without __main__"
    if command[0] == "uvicorn" or command[0] == "celery":
        mod, attr = command[1 if command[0] == "uvicorn" else command.index("-A") + 1].split(":")
        assert attr in ("app", "celery_app")


def _compose(path: str = "docker-compose.yml") -> dict:
    return yaml.safe_load((ROOT / path).read_text())


def _interpolate(value, env: dict):
    """Compose's ${VAR:-default} / ${VAR} / $$, enough for our files."""
    import re

    if isinstance(value, dict):
        return {k: _interpolate(v, env) for k, v in value.items()}
    if isinstance(value, list):
        return [_interpolate(v, env) for v in value]
    if not isinstance(value, str):
        return value
    value = re.sub(r"\$\{(\w+)(?::-([^}]*))?\}", lambda m: env.get(m.group(1)) or (m.group(2) or ""), value)
    return value.replace("$$", "$")


def _published(services: dict) -> dict[str, list[str]]:
    return {name: svc["ports"] for name, svc in services.items() if svc.get("ports")}


def _smoke_env() -> dict:
    lines = (ROOT / "docker/compose.smoke.env").read_text().splitlines()
    return dict(ln.split("=", 1) for ln in lines if ln.strip() and not ln.startswith("#"))


def test_compose_services_commands_and_gpus():
    doc = _compose()
    services = doc["services"]
    assert set(STAGES) | {"api", "redis", "postgres", "minio", "minio-init", "flower", "watchdog"} <= set(services)
    assert services["watchdog"]["command"][-1] == "watchdog"
    for _name, svc in services.items():
        if "command" in svc and svc.get("image", "").startswith("splatscan/"):
            _check_command(svc["command"])
    for stage in STAGES:
        assert services[stage]["command"] == worker_command(stage)
        gpu = services[stage].get("deploy", {}).get("resources", {}).get("reservations", {}).get("devices")
        assert bool(gpu) == (stage in ("reconstruction", "detection")), stage
        assert "work:/var/lib/splatscan/work" in services[stage]["volumes"], stage
    for svc in services.values():
        df = svc.get("build", {}).get("dockerfile")
        if df:
            assert (ROOT / df).is_file(), df
    assert "mc mb" in " ".join(services["minio-init"]["command"])


def test_compose_publishes_only_the_api_and_s3_and_the_app_is_no_storage_root():
    services = _interpolate(_compose()["services"], {})
    # Redis, PostgreSQL, Flower and the MinIO console stay on the stack's network
    assert _published(services) == {"api": ["8000:8000"], "minio": ["9000:9000"]}
    assert "--console-address" not in services["minio"]["command"]
    init = " ".join(services["minio-init"]["command"])
    assert "mc admin policy create" in init and "mc admin user add" in init and "policy attach" in init
    assert "arn:aws:s3:::%s/*" in init  # the app's policy names the bucket, not "*"
    for name, svc in services.items():
        if svc.get("image", "").startswith("splatscan/"):
            env = svc["environment"]
            assert env["SPLATSCAN_STORAGE__ACCESS_KEY"] == services["minio-init"]["environment"]["APP_ACCESS_KEY"], name
            assert env["SPLATSCAN_STORAGE__ACCESS_KEY"] != services["minio"]["environment"]["MINIO_ROOT_USER"], name
            assert env["MINIO_ROOT_PASSWORD"] == "", name  # .env's root secret masked
    assert "flower" in services["flower"]["command"]


def _dockerfile(name: str) -> str:
    return "\n".join(ln for ln in (ROOT / f"docker/{name}.Dockerfile").read_text().splitlines()
                     if not ln.startswith("#"))


def test_dockerfiles_api_without_torch_cuda_with_gsplat():
    import tomllib

    api = _dockerfile("api")
    assert "torch" not in api and "requirements.py /tmp/build/pyproject.toml api " in api and "[api]" in api
    assert "flower" in api
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    api_deps = project["dependencies"] + project["optional-dependencies"]["api"]
    assert not [d for d in api_deps if d.startswith(("torch", "transformers", "gsplat"))]
    cuda = _dockerfile("worker-cuda")
    assert "ARG BASE=nvidia/cuda:13.0" in cuda and "gsplat" in cuda
    assert "ARG TORCH_INDEX=https://download.pytorch.org/whl/cu130" in cuda  # torch 2.14.1 has no cu124 build
    cpu = _dockerfile("worker-cpu")
    assert "--only torch,torchvision" in cpu and "ARG TORCH_INDEX=https://download.pytorch.org/whl/cpu" in cpu


@pytest.mark.parametrize("name", ["api", "worker-cpu", "worker-cuda"])
def test_dockerfiles_take_a_base_own_the_work_dir_and_keep_pip_config_out(name):
    text = _dockerfile(name)
    assert text.splitlines()[0].startswith("ARG BASE=") and "FROM ${BASE}" in text
    # a fresh named volume on /var/lib/splatscan/work inherits this owner
    assert "install -d -o splatscan -g splatscan /var/lib/splatscan /var/lib/splatscan/work" in text
    assert text.index("/var/lib/splatscan/work") < text.index("USER splatscan")
    # pip's configuration only as a build secret, never a file or an address in the image
    copies = [ln.split()[1:-1] for ln in text.splitlines() if ln.startswith("COPY")]
    allowed = {"pyproject.toml", "docker/requirements.py", "--from=requirements", "/tmp/build/requirements.txt",
               "/tmp/build/torch.txt"}  # the requirement lists only
    assert all(set(c) <= allowed for c in copies), copies
    assert "pip.conf" not in text.replace("id=pip.conf,target=/etc/pip.conf", "")
    assert "127.0.0.1" not in text and "/opt/" not in text.replace("/opt/venv", "")
    for line in text.split("RUN ")[1:]:
        if "pip install" in line:
            assert "--mount=type=secret,id=pip.conf,target=/etc/pip.conf" in line


def test_requirements_helper_matches_pyproject():
    import subprocess
    import sys
    import tomllib

    def reqs(*args):
        out = subprocess.run([sys.executable, str(ROOT / "docker/requirements.py"), str(ROOT / "pyproject.toml"),
                              *args], capture_output=True, text=True, check=True).stdout
        return set(out.split())

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    extras = project["optional-dependencies"]
    assert reqs("api") == set(project["dependencies"]) | set(extras["api"])
    assert reqs("workers") == set(project["dependencies"]) | set(extras["api"]) | set(extras["gpu"])
    assert reqs("workers", "--only", "torch,torchvision") == {d for d in extras["gpu"] if d.startswith("torch")}


def test_smoke_override_swaps_only_the_object_store_and_the_gpu_workers():
    shipped = _compose()["services"]
    override = _compose("docker/compose.smoke.yml")["services"]
    assert set(override) == {"minio", "minio-init", "reconstruction", "detection", "reconstruction-cpu",
                             "detection-cpu"}
    # the object store: moto's S3 server, and the bucket made on it
    assert override["minio"]["image"] == override["minio-init"]["image"] == "splatscan/s3-moto:latest"
    assert override["minio"]["command"][:3] == ["python", "-m", "moto.server"]
    assert "ports" not in override["minio"]  # the shipped one, published through SPLATSCAN_S3_PUBLISH
    # the GPU workers are parked, and CPU copies without a GPU reservation take their queues
    for stage in ("reconstruction", "detection"):
        assert override[stage] == {"profiles": ["gpu"]}
        copy = dict(override[f"{stage}-cpu"])
        assert copy.pop("image") == "splatscan/worker-cpu:latest"
        want = {k: v for k, v in shipped[stage].items() if k not in ("deploy", "build", "image")}
        assert copy == want, stage
    # every port of the smoke stack on loopback, none on the host's own PostgreSQL/Redis/8000
    env = _smoke_env()
    merged = {**_interpolate(shipped, env), **_interpolate(override, env)}
    ports = [p for name, svc in _interpolate(shipped, env).items() for p in svc.get("ports", [])]
    assert ports and all(p.startswith("127.0.0.1:") for p in ports), ports
    assert {int(p.split(":")[1]) for p in ports}.isdisjoint({5432, 6379, 8000, 8080, 9000})
    assert not [n for n, svc in merged.items() if svc.get("ports") and n not in ("api", "minio")]


def _manifests():
    for p in sorted((ROOT / "deploy").glob("*.yaml")):
        for doc in yaml.safe_load_all(p.read_text()):
            if doc:
                yield p.name, doc


def test_manifests_one_scaledjob_per_worker_on_its_queue():
    docs = list(_manifests())
    kustom = yaml.safe_load((ROOT / "deploy/kustomization.yaml").read_text())
    assert {Path(r).name for r in kustom["resources"]} == {p.name for p in (ROOT / "deploy").glob("*.yaml")} - {
        "kustomization.yaml"}
    deployments = {d["metadata"]["name"]: d for _, d in docs if d["kind"] == "Deployment"}
    scaled = {d["metadata"]["name"]: d for _, d in docs if d["kind"] == "ScaledJob"}
    assert not [d for _, d in docs if d["kind"] == "ScaledObject"], "stage workers are ScaledJobs (docs/kubernetes.md)"
    prefix = yaml.safe_load((ROOT / "deploy/config.yaml").read_text())["data"]["SPLATSCAN_QUEUE_PREFIX"]
    assert deployments["watchdog"]["spec"]["replicas"] == 1
    assert not deployments["api"]["spec"]["template"]["spec"].get("initContainers"), "migrations run as one Job"
    for stage in STAGES:
        job = scaled[k8s_name(stage)]["spec"]
        (container,) = job["jobTargetRef"]["template"]["spec"]["containers"]
        assert container["command"][:6] == worker_command(stage)
        _check_command(container["command"])
        wants_gpu = "nvidia.com/gpu" in container["resources"]["limits"]
        assert wants_gpu == (stage in ("reconstruction", "detection"))
        trigger = job["triggers"][0]
        assert trigger["type"] == "redis" and trigger["metadata"]["listName"] == queue_name(stage, prefix)
    for _, d in docs:
        pod = (d.get("spec", {}).get("jobTargetRef") or d.get("spec", {})).get("template", {}).get("spec", {})
        for c in pod.get("containers", []) + pod.get("initContainers", []):
            if c["image"].startswith("splatscan/"):
                _check_command(c["command"])


def test_deploy_files_are_the_ones_stages_py_writes(tmp_path):
    """docker-compose.yml's worker services and deploy/worker-*.yaml are what
    ``splatscan.infra.deploy_files`` writes from stages.py: a stage whose worker is missing or
    differs, or a worker of a stage that does not exist, fails here."""
    import shutil

    assert deploy_files.stale(ROOT) == [], "run `python -m splatscan.infra.deploy_files`"
    # the check sees each way the files can drift from the stages, in a copy of them
    shutil.copy(ROOT / "docker-compose.yml", tmp_path / "docker-compose.yml")
    shutil.copytree(ROOT / "deploy", tmp_path / "deploy")
    assert deploy_files.stale(tmp_path) == []
    (tmp_path / "deploy/worker-gone.yaml").write_text((tmp_path / "deploy/worker-checks.yaml").read_text())
    compose = tmp_path / "docker-compose.yml"
    compose.write_text(compose.read_text().replace('"--stage", "register"', '"--stage", "registers"'))
    (tmp_path / "deploy/worker-compare.yaml").unlink()
    assert {p.name for p in deploy_files.stale(tmp_path)} == {"worker-gone.yaml", "docker-compose.yml",
                                                               "worker-compare.yaml"}
    assert deploy_files.main([str(tmp_path)]) == 0 and deploy_files.stale(tmp_path) == []
    assert not (tmp_path / "deploy/worker-gone.yaml").exists()


def test_compose_and_k8s_workers_are_the_stages():
    """Every stage has its worker on its queue, and every worker is a stage's (read from the
    files, not from the generator)."""
    services = _compose()["services"]
    entry = ["python", "-m", "splatscan", "worker"]
    workers = {n for n, svc in services.items() if svc.get("command", [])[:4] == entry}
    assert workers == set(STAGES)
    assert {services[s]["command"][-1] for s in STAGES} == set(STAGES)
    scaled = {d["metadata"]["name"] for _, d in _manifests() if d["kind"] == "ScaledJob"}
    assert scaled == {k8s_name(s) for s in STAGES}


@pytest.mark.parametrize("stage", STAGES)
def test_worker_service_registers_its_task_on_its_queue(stage):
    task = load_stage_task(stage)
    assert task.name == task_name(stage) and task.name in celery_app.tasks
    assert task.acks_late and task.max_retries >= 1
    conf = celery_app.conf
    assert conf.worker_prefetch_multiplier == 1
    assert conf.task_routes[task_name(stage)]["queue"] == queue_name(stage, conf_prefix())
    assert conf.broker_transport_options["visibility_timeout"] >= 6 * 3600


def conf_prefix() -> str:
    from splatscan.infra.settings import get_settings

    return get_settings().queue_prefix


def test_env_example_names_real_settings():
    from splatscan.infra.settings import Settings, StorageSettings

    for line in (ROOT / ".env.example").read_text().splitlines():
        if line.startswith("SPLATSCAN_") and "=" in line:
            key = line.split("=", 1)[0][len("SPLATSCAN_"):].lower()
            if key == "models_dir":
                continue
            if "__" in key:
                outer, inner = key.split("__")
                assert outer == "storage" and inner in StorageSettings.model_fields, key
            else:
                assert key in Settings.model_fields, key
