"""The package as a user installs it: the built wheel in a clean virtual environment outside
the source tree runs the main job (`splatscan run --demo`, every stage of the default job) and
`splatscan check` with the built-in rule sets. The source tree's tests cannot see a file that
the package data leaves out; this one does."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = {"shared/splatscan": "splatscan", "services": "services"}
NOT_SHIPPED = {".gitignore"}  # files of the source tree a running package never reads


def _tracked_files() -> list[str]:
    if (ROOT / ".git").exists() and shutil.which("git"):
        # what a clone holds once the work in progress is committed: tracked and new, not ignored
        out = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                             capture_output=True, check=True)
        return [p for p in out.stdout.decode().split("\0") if p and (ROOT / p).is_file()]
    skip = {".git", "__pycache__", "build", "dist"}
    return [p.relative_to(ROOT).as_posix() for p in ROOT.rglob("*")
            if p.is_file() and not skip & set(p.relative_to(ROOT).parts) and ".egg-info" not in str(p)]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The wheel built from a copy of the tracked files (the checkout stays untouched)."""
    src = tmp_path_factory.mktemp("src")
    for rel in _tracked_files():
        (src / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / rel, src / rel)
    dist = tmp_path_factory.mktemp("dist")
    res = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
                          "--disable-pip-version-check", "-w", str(dist), str(src)], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    (built,) = dist.glob("splatscan-*.whl")
    return built


def test_every_data_file_of_the_packages_is_in_the_wheel(wheel):
    with zipfile.ZipFile(wheel) as zf:
        shipped = set(zf.namelist())
    missing = []
    for rel in _tracked_files():
        for src_dir, pkg in PACKAGES.items():
            if rel.startswith(src_dir + "/") and not rel.endswith(".py") and Path(rel).name not in NOT_SHIPPED:
                in_wheel = pkg + rel[len(src_dir):]
                if in_wheel not in shipped:
                    missing.append(rel)
    assert not missing, (f"{len(missing)} package files are not in the wheel (declare them under "
                         f"[tool.setuptools.package-data] in pyproject.toml): {missing}")


@pytest.fixture(scope="module")
def clean_env(wheel, tmp_path_factory) -> Path:
    """A new virtual environment holding only the wheel; its dependencies are read from this
    interpreter's site-packages (a plain path entry, so the editable install of the checkout is
    not activated there)."""
    env_dir = tmp_path_factory.mktemp("clean") / "venv"
    venv.EnvBuilder(with_pip=False).create(env_dir)
    py = env_dir / "bin" / "python"
    site = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          capture_output=True, text=True, check=True).stdout.strip()
    Path(site, "zz_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    res = subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "-q", "--no-deps",
                          "--disable-pip-version-check", str(wheel)], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    return env_dir


def _run(env_dir: Path, args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    return subprocess.run([str(env_dir / "bin" / "splatscan"), *args], cwd=cwd, env=env, capture_output=True,
                          text=True)


def test_the_installed_package_is_the_wheel_not_the_checkout(clean_env, tmp_path):
    where = subprocess.run([str(clean_env / "bin" / "python"), "-c",
                            "import splatscan, services.api; print(splatscan.__file__); print(services.api.__file__)"],
                           cwd=tmp_path, capture_output=True, text=True, check=True).stdout.split()
    assert all(Path(p).is_relative_to(clean_env) for p in where), where


def test_the_installed_wheel_runs_the_default_job_and_the_checks(clean_env, tmp_path):
    res = _run(clean_env, ["run", "--demo", "--size", "tiny", "--out", "demo"], cwd=tmp_path)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    result = tmp_path / "demo" / "result"
    checks = json.loads((result / "checks.json").read_text())
    assert checks["rules"], "the default job's checks stage ran no rule"
    assert (result / "register" / "register.json").is_file()
    assert (tmp_path / "demo" / "report.html").is_file()
    out = tmp_path / "checks-again"
    res = _run(clean_env, ["check", "demo/scan", "demo/result", "--out", str(out)], cwd=tmp_path)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    doc = json.loads((out / "checks.json").read_text())
    rulesets = {f["ruleset"] for f in doc["ruleset"]["files"]}
    assert {"nfpa10", "osha-exit-signs"} <= rulesets, rulesets
    assert doc["rules"], "splatscan check ran no rule"
