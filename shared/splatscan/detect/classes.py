"""The detection class file: which classes to query, the text prompt of each, and per-class box
thresholds (one threshold for all prompts floods some classes with false positives and misses
others, so each class may override the default).

YAML (or JSON)::

    default_threshold: 0.1        # optional; else --box-threshold
    classes:
      - door                      # a plain name: prompt = name, default threshold
      - name: exit sign
        threshold: 0.25
      - name: trash can
        prompt: a trash can       # the text OWLv2 sees; the mask label stays "trash can"
        threshold: 0.15

Plain text (``.txt``): one class per line, ``#`` starts a comment, an optional per-class
threshold after the last ``:`` (``exit sign: 0.25``). Every name must be one of scan.json's
classes; without a class file all of scan.json's classes are queried at the default threshold.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from splatscan.errors import FormatError, InputError
from splatscan.scene.scandir import validate_classes


@dataclass(frozen=True)
class ClassSpec:
    name: str  # the label written into masks (one of scan.json's classes)
    prompt: str  # the OWLv2 text query (multi-word names kept whole)
    threshold: float  # OWLv2 box score threshold for this class


def _threshold(value, path: Path, field: str) -> float:
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not 0.0 <= float(value) <= 1.0:
        raise FormatError(path, f"threshold {value!r}", field=field, expected="a number in [0, 1]")
    return float(value)


def _parse_txt(path: Path, text: str) -> tuple[list[dict], float | None]:
    entries = []
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        name, thr = line, None
        head, sep, tail = line.rpartition(":")
        if sep:
            try:
                thr, name = float(tail), head.strip()
            except ValueError:
                raise FormatError(path, f"line {lineno}: '{tail.strip()}' after ':' is not a threshold",
                                  expected="'<class name>' or '<class name>: <threshold>'") from None
        if thr is not None:
            thr = _threshold(thr, path, f"line {lineno}")
        entries.append({"name": name, "threshold": thr, "_where": f"line {lineno}"})
    return entries, None


def _parse_mapping(path: Path, doc) -> tuple[list[dict], float | None]:
    if isinstance(doc, list):
        doc = {"classes": doc}
    if not isinstance(doc, dict) or "classes" not in doc:
        raise FormatError(path, "no 'classes' list", expected="{'default_threshold': x, 'classes': [...]}")
    unknown = sorted(set(doc) - {"classes", "default_threshold"})
    if unknown:
        raise FormatError(path, f"unknown key(s) {unknown}", expected="'classes' and optional 'default_threshold'")
    default = doc.get("default_threshold")
    if default is not None:
        default = _threshold(default, path, "default_threshold")
    if not isinstance(doc["classes"], list):
        raise FormatError(path, "is not a list", field="classes")
    entries = []
    for i, item in enumerate(doc["classes"]):
        where = f"classes[{i}]"
        if isinstance(item, str):
            item = {"name": item}
        if not isinstance(item, dict) or not isinstance(item.get("name"), str):
            raise FormatError(path, f"{item!r}", field=where, expected="a class name or {name, prompt?, threshold?}")
        extra = sorted(set(item) - {"name", "prompt", "threshold"})
        if extra:
            raise FormatError(path, f"unknown key(s) {extra}", field=where, expected="name, prompt, threshold")
        thr = item.get("threshold")
        if thr is not None:
            thr = _threshold(thr, path, f"{where}.threshold")
        prompt = item.get("prompt")
        if prompt is not None and (not isinstance(prompt, str) or not prompt.strip()):
            raise FormatError(path, f"prompt {prompt!r}", field=f"{where}.prompt", expected="a non-empty string")
        entries.append({"name": item["name"], "prompt": prompt, "threshold": thr, "_where": where})
    return entries, default


def read_class_file(path: str | Path, scan_classes: list[str], default_threshold: float) -> list[ClassSpec]:
    """The class specs of a class file, checked against the scan's classes."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise InputError(f"class file {path} not found") from None
    except UnicodeDecodeError as exc:
        raise FormatError(path, f"not UTF-8 text ({exc})") from exc
    if path.suffix.lower() in (".yaml", ".yml", ".json"):
        import yaml

        try:
            doc = json.loads(text) if path.suffix.lower() == ".json" else yaml.safe_load(text)
        except (json.JSONDecodeError, yaml.YAMLError) as exc:
            raise FormatError(path, f"cannot be parsed ({exc})") from exc
        entries, default = _parse_mapping(path, doc)
    else:
        entries, default = _parse_txt(path, text)
    default = default_threshold if default is None else default
    names = [e["name"] for e in entries]
    try:
        validate_classes(names, where=str(path))
    except InputError as exc:
        raise FormatError(path, str(exc).removeprefix(f"{path}").lstrip(": "), field="classes") from exc
    unknown = [n for n in names if n not in scan_classes]
    if unknown:
        raise FormatError(path, f"class '{unknown[0]}' is not one of scan.json's classes", field="classes",
                          expected=f"names among {scan_classes}")
    specs = [ClassSpec(e["name"], (e.get("prompt") or e["name"]).strip(),
                       default if e["threshold"] is None else e["threshold"]) for e in entries]
    prompts = [s.prompt.lower() for s in specs]
    dup = next((s for s, p in zip(specs, prompts, strict=False) if prompts.count(p) > 1), None)
    if dup is not None:
        raise FormatError(path, f"prompt '{dup.prompt}' is used by two classes", field="classes",
                          expected="one text query per class")
    return specs


def class_specs(scan_classes: list[str], default_threshold: float,
                class_file: str | Path | None = None) -> list[ClassSpec]:
    """The classes to detect: the class file's when given, else all of the scan's."""
    if not 0.0 <= default_threshold <= 1.0:
        raise InputError(f"--box-threshold {default_threshold}: expected a number in [0, 1]")
    if class_file is not None:
        return read_class_file(class_file, scan_classes, default_threshold)
    return [ClassSpec(c, c, default_threshold) for c in validate_classes(list(scan_classes))]
