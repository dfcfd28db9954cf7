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


SERVICE_PACKAGES = ("fastapi", "starlette", "uvicorn", "celery", "kombu", "redis", "sqlalchemy", "alembic", "minio",
                    "psycopg")
# the composition roots: `splatscan serve` starts the API with its embedded worker, `splatscan
# worker` the Celery tasks of a stage
MAY_IMPORT_SERVICES = {"splatscan/cli/serve.py", "splatscan/cli/worker.py"}


def _imports(path):
    import ast

    tree = ast.parse(path.read_text(), str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module


def test_every_library_module_points_down():
    """Every module of the library, read statically (lazy imports inside functions too): nothing
    imports `services`, and only `splatscan.infra` imports the web, queue, database and
    object-store packages."""
    from pathlib import Path

    lib = Path(__file__).parents[1] / "shared"
    wrong = []
    for path in sorted((lib / "splatscan").rglob("*.py")):
        rel = path.relative_to(lib).as_posix()
        for name in _imports(path):
            top = name.split(".")[0]
            if top == "services" and rel not in MAY_IMPORT_SERVICES:
                wrong.append(f"{rel} imports {name}")
            elif top in SERVICE_PACKAGES and not rel.startswith("splatscan/infra/") and rel not in MAY_IMPORT_SERVICES:
                wrong.append(f"{rel} imports {name} (only splatscan/infra may)")
    assert not wrong, "\n".join(wrong)


# package -> packages it must not import (statically, lazy imports inside functions too): the
# arrows point down: the codebook's boxes live in codebook/, the register's exports get a
# re-scan's changes as data (compare/exports.py reads the comparison and hands them over)
MUST_NOT_IMPORT = {"splatscan/codebook/": ("splatscan.evaluate",), "splatscan/register/": ("splatscan.compare",),
                   "splatscan/scene/": ("splatscan.codebook", "splatscan.register", "splatscan.compare",
                                        "splatscan.evaluate", "splatscan.checks", "splatscan.design")}


def test_packages_do_not_import_the_layers_above_them():
    from pathlib import Path

    lib = Path(__file__).parents[1] / "shared"
    wrong = []
    for path in sorted((lib / "splatscan").rglob("*.py")):
        rel = path.relative_to(lib).as_posix()
        for prefix, banned in MUST_NOT_IMPORT.items():
            if rel.startswith(prefix):
                wrong += [f"{rel} imports {name}" for name in _imports(path)
                          if any(name == b or name.startswith(b + ".") for b in banned)]
    assert not wrong, "\n".join(wrong)


def test_the_exported_change_classes_are_the_comparisons():
    from splatscan.compare.run import CLASSES
    from splatscan.register.exports.changes import ASSET_CHANGE_CLASSES

    assert ASSET_CHANGE_CLASSES == tuple(c for c in CLASSES if c != "removed")
