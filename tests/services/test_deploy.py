"""The deployment files parse, and every command they run names a real module and queue."""

import importlib
import importlib.util
from pathlib import Path

import pytest
import yaml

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


def test_compose_services_commands_and_gpus():
    doc = yaml.safe_load((ROOT / "docker-compose.yml").read_text())
    services = doc["services"]
    assert set(STAGES) | {"api", "redis", "postgres", "minio", "minio-init", "flower", "watchdog"} <= set(services)
    assert services["watchdog"]["command"][-1] == "watchdog"
    for name, svc in services.items():
        if "command" in svc and svc.get("image", "").startswith("splatscan/"):
            _check_command(svc["command"])
    for stage in STAGES:
        assert services[stage]["command"] == ["python", "-m", f"services.{stage}"]
        gpu = services[stage].get("deploy", {}).get("resources", {}).get("reservations", {}).get("devices")
        assert bool(gpu) == (stage in ("reconstruction", "detection")), stage
    for svc in services.values():
        df = svc.get("build", {}).get("dockerfile")
        if df:
            assert (ROOT / df).is_file(), df
    assert "mc mb" in " ".join(services["minio-init"]["command"])


def test_dockerfiles_api_without_torch_cuda_with_gsplat():
    import tomllib

    api = "\n".join(ln for ln in (ROOT / "docker/api.Dockerfile").read_text().splitlines()
                    if not ln.startswith("#"))
    assert "torch" not in api and '".[api]"' in api
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    api_deps = project["dependencies"] + project["optional-dependencies"]["api"]
    assert not [d for d in api_deps if d.startswith(("torch", "transformers", "gsplat"))]
    cuda = (ROOT / "docker/worker-cuda.Dockerfile").read_text()
    assert "nvidia/cuda" in cuda and "gsplat" in cuda
    assert "torch" in (ROOT / "docker/worker-cpu.Dockerfile").read_text()


def _manifests():
    for p in sorted((ROOT / "deploy").glob("*.yaml")):
        for doc in yaml.safe_load_all(p.read_text()):
            if doc:
                yield p.name, doc


def test_manifests_one_deployment_per_worker_scaled_on_its_queue():
    docs = list(_manifests())
    kustom = yaml.safe_load((ROOT / "deploy/kustomization.yaml").read_text())
    assert {Path(r).name for r in kustom["resources"]} == {p.name for p in (ROOT / "deploy").glob("*.yaml")} - {
        "kustomization.yaml"}
    deployments = {d["metadata"]["name"]: d for _, d in docs if d["kind"] == "Deployment"}
    scaled = {d["spec"]["scaleTargetRef"]["name"]: d for _, d in docs if d["kind"] == "ScaledObject"}
    prefix = yaml.safe_load((ROOT / "deploy/config.yaml").read_text())["data"]["SPLATSCAN_QUEUE_PREFIX"]
    assert deployments["watchdog"]["spec"]["replicas"] == 1
    for stage in STAGES:
        dep = deployments[f"worker-{stage}"]
        (container,) = dep["spec"]["template"]["spec"]["containers"]
        assert container["command"] == ["python", "-m", f"services.{stage}"]
        _check_command(container["command"])
        wants_gpu = "nvidia.com/gpu" in container["resources"]["limits"]
        assert wants_gpu == (stage in ("reconstruction", "detection"))
        trigger = scaled[f"worker-{stage}"]["spec"]["triggers"][0]
        assert trigger["type"] == "redis" and trigger["metadata"]["listName"] == queue_name(stage, prefix)
    for _, d in docs:
        for c in d.get("spec", {}).get("template", {}).get("spec", {}).get("containers", []) + \
                d.get("spec", {}).get("template", {}).get("spec", {}).get("initContainers", []):
            if c["image"].startswith("splatscan/"):
                _check_command(c["command"])


@pytest.mark.parametrize("stage", STAGES)
def test_worker_service_registers_its_task_on_its_queue(stage):
    mod = importlib.import_module(f"services.{stage}.tasks")
    task = getattr(mod, f"run_{stage}")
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
