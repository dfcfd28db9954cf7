"""The library does not depend on the services: importing the stages pulls in no web,
queue, database or object-store package."""

import subprocess
import sys

FORBIDDEN = ("fastapi", "celery", "redis", "sqlalchemy", "minio", "services", "splatscan.infra", "kombu")


def test_stage_packages_import_no_service_package():
    code = ("import sys, splatscan.codebook, splatscan.scene, splatscan.pipeline, splatscan.inventory; "
            f"bad = sorted(m for m in sys.modules if m.split('.')[0] in {FORBIDDEN!r} or "
            f"any(m.startswith(f + '.') or m == f for f in {FORBIDDEN!r})); print(','.join(bad))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "", f"the library imports service packages: {out}"


def test_api_imports_no_torch():
    code = "import sys, services.api.app; print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "False"
