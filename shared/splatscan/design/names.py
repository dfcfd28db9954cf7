"""Object and type names as BIM tools write them, reduced to one comparable key.

"Fire extinguisher", "FIRE_EXTINGUISHER", "FireExtinguisher", "fire-extinguisher" and
"FIREEXTINGUISHER" all give the key ``fireextinguisher``: case, spaces, underscores and
hyphens vary between tools, and IFC enumerations run the words together, so the key keeps only
letters and digits. Revit-style names ("Fire Extinguisher:6kg:348812", "Door 12") also give
the key of their first part with the trailing instance number left out."""

from __future__ import annotations

import re

_SEPARATED_ID = re.compile(r"[\s_\-#.]*\d+$")  # "Door 12", "door_12", "Lamp-3"


def name_key(name: object) -> str:
    """The comparable key of a name: lower case letters and digits only."""
    if name is None:
        return ""
    return re.sub(r"[^a-z0-9]", "", str(name).lower())


def name_keys(name: object) -> list[str]:
    """Every key a name may stand for, most specific first: the whole name, the part before the
    first ':' (a Revit family), and each of those without a trailing instance number."""
    if name is None:
        return []
    text = str(name).strip()
    candidates = [text, text.split(":", 1)[0]]
    candidates += [_SEPARATED_ID.sub("", c) for c in candidates]
    keys: list[str] = []
    for c in candidates:
        k = name_key(c)
        if k and k not in keys and not k.isdigit():
            keys.append(k)
    return keys
