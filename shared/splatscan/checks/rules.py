"""Rule sets as data: YAML files of rules, each with its id, the check it runs, its source
(standard and clause), parameters in SI units with the original unit beside them, the classes
it applies to and its severity. A file is validated as a whole before anything runs; every
problem is refused with the file and the field named (``FormatError``)."""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass, field
from pathlib import Path

from splatscan.checks.kinds import kinds
from splatscan.errors import FormatError

RULESET_DIR = Path(__file__).parent / "rulesets"
DEFAULT_RULESETS = ("nfpa10", "osha-exit-signs")
SEVERITIES = ("critical", "major", "minor")
RULE_KEYS = {"id", "check", "source", "applies_to", "severity", "params", "description"}
REQUIRED_RULE_KEYS = ("id", "check", "source", "applies_to", "severity", "params")
FILE_KEYS = {"ruleset", "title", "rules"}
QUANTITY_KEYS = {"value", "unit", "original"}

# the SI unit each dimension's values are given in
SI_UNITS = {"length": "m", "area": "m2", "mass": "kg", "ratio": "1"}
# units an ``original`` may be written in: factor to the SI unit
ORIGINAL_UNITS = {
    "length": {"m": 1.0, "cm": 0.01, "mm": 0.001, "ft": 0.3048, "in": 0.0254},
    "area": {"m2": 1.0, "ft2": 0.09290304, "in2": 0.00064516},
    "mass": {"kg": 1.0, "lb": 0.45359237},
    "ratio": {"1": 1.0, "%": 0.01},
}
ORIGINAL_TOLERANCE = 0.02  # the SI value and the original may differ by 2 % (rounding to centimetres)


@dataclass(frozen=True)
class Quantity:
    value: float
    unit: str
    original: str | None = None

    def to_json(self) -> dict:
        d = {"value": self.value, "unit": self.unit}
        if self.original is not None:
            d["original"] = self.original
        return d


@dataclass(frozen=True)
class Rule:
    id: str
    check: str
    source: dict
    applies_to: tuple[str, ...]
    severity: str
    params: dict = field(default_factory=dict)  # name -> Quantity | list
    description: str = ""
    file: str = ""

    def value(self, name: str):
        p = self.params[name]
        return p.value if isinstance(p, Quantity) else p

    def to_json(self) -> dict:
        return {"id": self.id, "check": self.check, "source": self.source, "applies_to": list(self.applies_to),
                "severity": self.severity, "description": self.description,
                "params": {k: (v.to_json() if isinstance(v, Quantity) else v) for k, v in self.params.items()}}


@dataclass(frozen=True)
class RuleSet:
    rules: tuple[Rule, ...]
    files: tuple[dict, ...]  # {"path", "ruleset", "title", "sha256"}

    def to_json(self) -> dict:
        return {"files": list(self.files), "rules": [r.id for r in self.rules]}


def _quantity(path: Path, where: str, dim: str, raw) -> Quantity:
    if not isinstance(raw, dict):
        raise FormatError(path, f"{raw!r} is not a quantity", field=where,
                          expected=f"{{value: NUMBER, unit: {SI_UNITS[dim]}, original: '...'}}")
    unknown = sorted(set(raw) - QUANTITY_KEYS)
    if unknown:
        raise FormatError(path, f"unknown key {unknown[0]!r}", field=f"{where}.{unknown[0]}",
                          expected=f"one of {sorted(QUANTITY_KEYS)}")
    for k in ("value", "unit"):
        if k not in raw:
            raise FormatError(path, f"missing {k!r}", field=f"{where}.{k}")
    value = raw["value"]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value >= 0:
        raise FormatError(path, f"value {value!r} is not a number >= 0", field=f"{where}.value")
    unit = str(raw["unit"])
    if unit != SI_UNITS[dim]:
        raise FormatError(path, f"unit {unit!r} is wrong for a {dim}", field=f"{where}.unit",
                          expected=f"'{SI_UNITS[dim]}' (values are in SI units; put the standard's own unit in "
                                   f"'original', e.g. original: 75 ft)")
    original = raw.get("original")
    if original is not None:
        m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+)\s*(\S+)\s*", str(original))
        units = ORIGINAL_UNITS[dim]
        if m is None or m.group(2) not in units:
            raise FormatError(path, f"original {original!r} is not a {dim} in a known unit", field=f"{where}.original",
                              expected=f"NUMBER UNIT with UNIT one of {sorted(units)}")
        si = float(m.group(1)) * units[m.group(2)]
        if abs(si - float(value)) > ORIGINAL_TOLERANCE * max(abs(si), 1e-9) + 1e-9:
            raise FormatError(path, f"value {value} {unit} does not match original {original} (= {si:.4g} {unit})",
                              field=f"{where}.value", expected="the original converted to SI, within 2 %")
    return Quantity(float(value), unit, None if original is None else str(original))


def _rule(path: Path, i: int, raw) -> Rule:
    where = f"rules[{i}]"
    if not isinstance(raw, dict):
        raise FormatError(path, "a rule is not a mapping", field=where)
    rid = raw.get("id")
    if rid is not None:
        where = f"rules[{i}] ({rid})"
    unknown = sorted(set(raw) - RULE_KEYS)
    if unknown:
        raise FormatError(path, f"unknown key {unknown[0]!r}", field=f"{where}.{unknown[0]}",
                          expected=f"keys {sorted(RULE_KEYS)}")
    for k in REQUIRED_RULE_KEYS:
        if k not in raw:
            raise FormatError(path, f"missing {k!r}", field=f"{where}.{k}")
    if not isinstance(rid, str) or not re.fullmatch(r"[a-z0-9][a-z0-9._-]*", rid):
        raise FormatError(path, f"id {rid!r} is not a lower-case identifier", field=f"{where}.id")
    check = raw["check"]
    known = kinds()
    if check not in known:
        raise FormatError(path, f"unknown check {check!r}", field=f"{where}.check", expected=f"one of {sorted(known)}")
    source = raw["source"]
    if not isinstance(source, dict) or set(source) != {"standard", "clause"} or not all(
            isinstance(v, str) and v for v in source.values()):
        raise FormatError(path, f"source {source!r}", field=f"{where}.source",
                          expected="{standard: '...', clause: '...'}")
    applies = raw["applies_to"]
    if not isinstance(applies, list) or not applies or not all(isinstance(c, str) and c for c in applies):
        raise FormatError(path, f"applies_to {applies!r}", field=f"{where}.applies_to",
                          expected="a list of class names")
    if raw["severity"] not in SEVERITIES:
        raise FormatError(path, f"severity {raw['severity']!r}", field=f"{where}.severity",
                          expected=f"one of {list(SEVERITIES)}")
    params_raw = raw["params"]
    if not isinstance(params_raw, dict):
        raise FormatError(path, "params is not a mapping", field=f"{where}.params")
    schema = known[check].params
    unknown = sorted(set(params_raw) - set(schema))
    if unknown:
        raise FormatError(path, f"unknown parameter {unknown[0]!r} of check {check!r}",
                          field=f"{where}.params.{unknown[0]}", expected=f"parameters {sorted(schema)}")
    missing = [k for k in schema if k not in params_raw]
    if missing:
        raise FormatError(path, f"missing parameter {missing[0]!r} of check {check!r}",
                          field=f"{where}.params.{missing[0]}", expected=f"parameters {sorted(schema)}")
    params: dict[str, Quantity | list] = {}
    for name, dim in schema.items():
        v = params_raw[name]
        pw = f"{where}.params.{name}"
        if dim == "classes":
            if not isinstance(v, list) or not v or not all(isinstance(c, str) and c for c in v):
                raise FormatError(path, f"{v!r} is not a list of class names", field=pw)
            params[name] = list(v)
        elif dim == "ids":
            if not isinstance(v, list) or not all(isinstance(c, int) and not isinstance(c, bool) for c in v):
                raise FormatError(path, f"{v!r} is not a list of asset ids", field=pw)
            params[name] = list(v)
        else:
            params[name] = _quantity(path, pw, dim, v)
    return Rule(rid, check, dict(source), tuple(applies), raw["severity"], params,
                str(raw.get("description") or ""), str(path))


def read_rule_file(path: str | Path) -> tuple[list[Rule], dict]:
    import yaml

    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError as exc:
        raise FormatError(path, "file not found",
                          hint=f"built-in rule sets: {', '.join(DEFAULT_RULESETS)} "
                               "(splatscan/checks/rulesets)") from exc
    except UnicodeDecodeError as exc:
        raise FormatError(path, f"not UTF-8 text ({exc})", expected="a YAML rule file") from exc
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise FormatError(path, f"not valid YAML ({exc})") from exc
    if not isinstance(doc, dict):
        raise FormatError(path, "not a mapping", expected="ruleset:, title:, rules:")
    unknown = sorted(set(doc) - FILE_KEYS)
    if unknown:
        raise FormatError(path, f"unknown key {unknown[0]!r}", field=unknown[0], expected=f"keys {sorted(FILE_KEYS)}")
    if "rules" not in doc:
        raise FormatError(path, "missing 'rules'", field="rules")
    if not isinstance(doc["rules"], list) or not doc["rules"]:
        raise FormatError(path, "rules is not a non-empty list", field="rules")
    rules = [_rule(path, i, r) for i, r in enumerate(doc["rules"])]
    info = {"path": str(path), "ruleset": str(doc.get("ruleset") or path.stem), "title": str(doc.get("title") or ""),
            "sha256": hashlib.sha256(text.encode()).hexdigest()}
    return rules, info


def builtin_path(name: str) -> Path:
    return RULESET_DIR / f"{name}.yaml"


def load_rules(files: list[str | Path] | tuple | str | Path | None = None) -> RuleSet:
    """The rules of ``files`` (paths, or the names of built-in rule sets); the built-in
    ``nfpa10`` and ``osha-exit-signs`` when none are given. Rule ids are unique across files."""
    if files is None or files == () or files == []:
        files = [builtin_path(n) for n in DEFAULT_RULESETS]
    elif isinstance(files, (str, Path)):
        files = [files]
    rules: list[Rule] = []
    infos: list[dict] = []
    seen: dict[str, str] = {}
    for f in files:
        p = Path(f)
        if not p.suffix and builtin_path(str(f)).is_file():  # a built-in name never reads a local file
            p = builtin_path(str(f))
        rs, info = read_rule_file(p)
        for r in rs:
            if r.id in seen:
                raise FormatError(p, f"rule id {r.id!r} is also in {seen[r.id]}", field="rules.id",
                                  expected="unique rule ids")
            seen[r.id] = str(p)
        rules += rs
        infos.append(info)
    return RuleSet(tuple(rules), tuple(infos))
