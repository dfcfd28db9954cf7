"""The shape of the code, checked: no module imports another module's private (underscore) names,
and no function of the library or the services is longer than ``MAX_FUNCTION_LINES``."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = (ROOT / "shared" / "splatscan", ROOT / "services")
MAX_FUNCTION_LINES = 100


def _modules():
    for base in PACKAGES:
        for path in sorted(base.rglob("*.py")):
            yield path, ast.parse(path.read_text(), filename=str(path))


def test_no_private_names_are_imported_across_modules():
    bad = []
    for path, tree in _modules():
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] in ("splatscan",
                                                                                                  "services"):
                bad += [f"{path.relative_to(ROOT)}:{node.lineno} imports {node.module}.{a.name}"
                        for a in node.names if a.name.startswith("_") and not a.name.startswith("__")]
    assert not bad, "private names imported from another module (make them public or move them):\n" + "\n".join(bad)


def test_no_function_is_longer_than_the_limit():
    long = []
    for path, tree in _modules():
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = (node.end_lineno or node.lineno) - node.lineno + 1
                if n > MAX_FUNCTION_LINES:
                    long.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name}: {n} lines")
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines (split them into their steps):\n" + "\n".join(long)
