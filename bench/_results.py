"""Results files carry no paths of the machine that ran a bench: a path inside the
repository becomes repository-relative, any other absolute path keeps only what follows its
first two components, under ``<work>/`` (``/tmp/paper/office/seed0/scan`` →
``<work>/office/seed0/scan``: the work folder's own name says nothing to a reader)."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
WORK = "<work>"
_ABS = re.compile(
    r"(?<![\w.~/\\:<>-])(/(?:tmp|work|root|home|var|mnt|srv|opt|data|scratch)(?:/[^\s'\"`,;()\[\]{}<>|=]*)?)")


def portable_path(path: str) -> str:
    root = str(ROOT)
    if path == root or path.startswith(root + "/"):
        return path[len(root) + 1:] or "."
    parts = [p for p in path.split("/") if p]
    return "/".join([WORK, *parts[2:]]) if len(parts) > 2 else WORK


def portable_text(text: str) -> str:
    return _ABS.sub(lambda m: portable_path(m.group(1)), text)


def portable(doc: Any) -> Any:
    """``doc`` with every machine path in its strings (and keys) made portable."""
    if isinstance(doc, str):
        return portable_text(doc)
    if isinstance(doc, dict):
        return {portable(k) if isinstance(k, str) else k: portable(v) for k, v in doc.items()}
    if isinstance(doc, (list, tuple)):
        return [portable(v) for v in doc]
    if isinstance(doc, Path):
        return portable_text(str(doc))
    return doc


def write_json(path: Path, doc: Any, **dumps: Any) -> None:
    """Writes ``doc`` as JSON (``json.dumps`` keywords, ``indent=1`` by default) with its paths made portable."""
    dumps.setdefault("indent", 1)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(portable(json.loads(json.dumps(doc, default=str))), **dumps) + "\n")
