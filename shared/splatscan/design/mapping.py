"""Which scan class an IFC element stands for: a default table, overridable with ``--map``.

A rule names an IFC entity (``ifc_class``, matched with its subtypes: ``IfcFurnishingElement``
also matches ``IfcFurniture``), a type (``type``: a predefined type, ObjectType, ElementType or
type name, compared by ``names.name_key``, so "FIRE_EXTINGUISHER" and "Fire extinguisher" are
the same), or both, and the scan ``class`` it maps to (null: never check such elements).
An element is matched by the first rule that fits, in three tiers: entity and type, then
type alone, then entity alone; within a tier, the element's own names come before its type
object's, and the rules keep their order (``--map`` rules before the defaults). When the
first fitting rule's class is not one the scan looks for, a later fitting rule whose class it
does look for wins (IFC's DISPLAY is a "television" or a "computer monitor", whichever the scan
has).

The default table (``default_rules``) is ``splatscan.register.ifc_classes`` read backwards
(so the register's own IFC export maps back to the classes it came from), then every class
name as a type on any entity, a few names BIM libraries use ("pull station", "emergency
exit sign", ...), then entity-only fallbacks (IfcDoor → door, IfcWindow → window,
IfcLightFixture / IfcLamp → lamp, IfcAlarm → fire alarm).

``--map FILE`` (JSON, or YAML for .yaml/.yml; docs/design-check.md):
``{"rules": [{"ifc_class": "IfcFurniture", "type": "CHAIR", "class": "chair"}, ...],
"defaults": true}``; ``"defaults": false`` uses the file's rules only."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from splatscan.design.names import name_key
from splatscan.errors import FormatError

MAX_MAP_BYTES = 1 << 20
RULE_KEYS = {"ifc_class", "type", "class"}


@dataclass(frozen=True)
class MapRule:
    ifc_class: str | None  # an IFC entity name, e.g. "IfcFireSuppressionTerminal"
    type_key: str | None  # name_key of the type, e.g. "fireextinguisher"
    scan_class: str | None  # the scan's class; None: elements it matches are not checked
    source: str = "default"  # "default" or "<file>: rules[i]", for the record of each element

    @property
    def tier(self) -> int:
        return 0 if self.ifc_class and self.type_key else (1 if self.type_key else 2)


# names BIM object libraries use for the classes the generator and detector know
_EXTRA_NAMES = {
    "fire extinguisher": ("extinguisher", "portable fire extinguisher", "portable extinguisher"),
    "exit sign": ("emergency exit sign", "exit", "fire exit sign", "escape sign", "emergency exit"),
    "fire alarm": ("pull station", "fire alarm pull station", "manual pull station", "fire alarm call point"),
    "lamp": ("luminaire", "light fixture", "ceiling light", "downlight"),
    "drinking fountain": ("water fountain", "drinking water fountain"),
    "television": ("tv", "display screen"),
}
_ENTITY_FALLBACKS = (("IfcDoor", "door"), ("IfcWindow", "window"), ("IfcLightFixture", "lamp"),
                     ("IfcLamp", "lamp"), ("IfcAlarm", "fire alarm"))


def default_rules() -> list[MapRule]:
    from splatscan.register.ifc_classes import IFC_CLASSES

    rules = [MapRule(c.entity, name_key(c.object_type or c.predefined_type), label)
             for label, c in IFC_CLASSES.items()]
    rules.append(MapRule("IfcSign", "pictoral", "exit sign"))
    rules += [MapRule(None, name_key(label), label) for label in IFC_CLASSES]
    rules += [MapRule(None, name_key(n), label) for label, names in _EXTRA_NAMES.items() for n in names]
    rules += [MapRule(entity, None, label) for entity, label in _ENTITY_FALLBACKS]
    return rules


def _parse(path: Path, text: str):
    if path.suffix.lower() in (".yaml", ".yml"):
        import yaml

        try:
            return yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise FormatError(path, f"not valid YAML ({exc})") from exc
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise FormatError(path, f"not valid JSON ({exc})", hint="a .yaml or .yml file is read as YAML") from exc


def _is_ifc_entity(name: str) -> bool:
    import ifcopenshell.ifcopenshell_wrapper as wrapper

    for schema in ("IFC4", "IFC4X3_ADD2", "IFC2X3"):
        try:
            wrapper.schema_by_name(schema).declaration_by_name(name)
            return True
        except RuntimeError:
            continue
    return False


def _rule(path: Path, i: int, raw) -> MapRule:
    where = f"rules[{i}]"
    if not isinstance(raw, dict):
        raise FormatError(path, f"is a {type(raw).__name__}", field=where,
                          expected='{"ifc_class": ..., "type": ..., "class": ...}')
    unknown = sorted(set(raw) - RULE_KEYS)
    if unknown:
        raise FormatError(path, f"unknown keys {unknown}", field=where, expected=f"only {sorted(RULE_KEYS)}")
    if "class" not in raw:
        raise FormatError(path, "has no 'class'", field=where,
                          expected="the scan class it maps to, or null to leave such elements out")
    entity, type_name, cls = raw.get("ifc_class"), raw.get("type"), raw["class"]
    for key, value in (("ifc_class", entity), ("type", type_name), ("class", cls)):
        if value is not None and (not isinstance(value, str) or not value.strip()):
            raise FormatError(path, f"is {value!r}", field=f"{where}.{key}", expected="a non-empty string or null")
    if entity is None and type_name is None:
        raise FormatError(path, "names neither 'ifc_class' nor 'type'", field=where,
                          expected="at least one of them")
    if entity is not None and not _is_ifc_entity(entity.strip()):
        raise FormatError(path, f"{entity!r} is not an IFC entity", field=f"{where}.ifc_class",
                          expected="an entity of IFC2X3, IFC4 or IFC4X3, e.g. 'IfcFurniture'")
    if type_name is not None and not name_key(type_name):
        raise FormatError(path, f"{type_name!r} has no letter or digit", field=f"{where}.type")
    return MapRule(entity.strip() if entity else None, name_key(type_name) if type_name else None,
                   cls.strip() if cls else None, f"{path.name}: {where}")


def load_rules(path: str | Path | None) -> list[MapRule]:
    """The rules in force: ``path``'s (validated; errors name the file and field) before the
    defaults, or the defaults alone when ``path`` is None."""
    if path is None:
        return default_rules()
    path = Path(path)
    if not path.is_file():
        raise FormatError(path, "file not found", hint="--map takes a JSON or YAML mapping file")
    if path.stat().st_size > MAX_MAP_BYTES:
        raise FormatError(path, f"is {path.stat().st_size:,} bytes", expected=f"at most {MAX_MAP_BYTES:,}")
    try:
        text = path.read_text()
    except UnicodeDecodeError as exc:
        raise FormatError(path, "is not UTF-8 text") from exc
    doc = _parse(path, text)
    if not isinstance(doc, dict):
        raise FormatError(path, f"is a {type(doc).__name__}", expected='a mapping {"rules": [...]}')
    unknown = sorted(set(doc) - {"rules", "defaults", "format"})
    if unknown:
        raise FormatError(path, f"unknown keys {unknown}", expected="'rules' and optionally 'defaults'")
    rules = doc.get("rules")
    if not isinstance(rules, list):
        raise FormatError(path, f"is {type(rules).__name__}", field="rules", expected="a list of rules")
    defaults = doc.get("defaults", True)
    if not isinstance(defaults, bool):
        raise FormatError(path, f"is {defaults!r}", field="defaults", expected="true or false")
    own = [_rule(path, i, r) for i, r in enumerate(rules)]
    return own + (default_rules() if defaults else [])


def check_rule_classes(rules: list[MapRule], classes: list[str], source: str | Path | None) -> None:
    """A ``--map`` rule whose class the scan does not look for can never be installed: refused."""
    known = set(classes)
    for r in rules:
        if r.source != "default" and r.scan_class is not None and r.scan_class not in known:
            field = r.source.split(": ", 1)[-1] + ".class"
            raise FormatError(source or r.source, f"class {r.scan_class!r} is not one of the scan's classes",
                              field=field, expected=", ".join(sorted(known)))


@dataclass(frozen=True)
class Resolution:
    scan_class: str | None
    rule: MapRule | None
    matched_by: str | None  # the name or entity that matched, for the record


def resolve(is_a, own_keys: list[tuple[str, str]], rules: list[MapRule], classes: set[str]) -> Resolution:
    """``is_a(entity) -> bool`` of the element; ``own_keys``: (what, key) of its names in order
    (element first, then its type object). The first fitting rule, preferring one whose class
    the scan looks for (module docstring)."""
    fitting: list[tuple[MapRule, str | None]] = []
    for tier in (0, 1, 2):
        tier_rules = [r for r in rules if r.tier == tier]
        if tier == 2:
            fitting += [(r, r.ifc_class) for r in tier_rules if is_a(r.ifc_class)]
            continue
        for what, key in own_keys:
            fitting += [(r, f"{what} {key!r}") for r in tier_rules
                        if r.type_key == key and (r.ifc_class is None or is_a(r.ifc_class))]
    if not fitting:
        return Resolution(None, None, None)
    first = fitting[0]
    if first[0].scan_class is None:
        return Resolution(None, first[0], first[1])
    for rule, by in fitting:
        if rule.scan_class is None:
            break
        if rule.scan_class in classes:
            return Resolution(rule.scan_class, rule, by)
    return Resolution(first[0].scan_class, first[0], first[1])
