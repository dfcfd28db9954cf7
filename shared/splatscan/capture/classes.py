"""Target class lists: the paper's default and reading a user's class file."""

from __future__ import annotations

import json
from pathlib import Path

from splatscan.errors import FormatError
from splatscan.scene.scandir import validate_classes

# The paper's Cory 3rd Floor list (Table "Indoor asset class labels").
DEFAULT_CLASSES = ["door", "drinking fountain", "exit sign", "fire alarm", "fire extinguisher", "lamp",
                   "television", "window"]


def read_classes_file(path: str | Path) -> list[str]:
    """A JSON list of class names, or a text file with one name per line ('#' comments)."""
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise FormatError(path, f"cannot read the class file ({exc})") from exc
    if path.suffix.lower() == ".json" or text.lstrip().startswith("["):
        try:
            classes = json.loads(text)
        except json.JSONDecodeError as exc:
            raise FormatError(path, f"not valid JSON ({exc})", expected='["door", "window", ...]') from exc
    else:
        classes = [ln.strip() for ln in text.splitlines() if ln.strip() and not ln.strip().startswith("#")]
    try:
        return validate_classes(classes, where=str(path))
    except ValueError as exc:
        raise FormatError(path, str(exc), expected="unique, non-empty class names") from exc
