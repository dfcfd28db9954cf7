"""Stable IFC GlobalIds for the register: the same scan and key always give the same id."""

from __future__ import annotations

import uuid

# Fixed namespace of SplatScan's register ids (uuid5 of the project's name); never change it,
# or every exported GlobalId changes.
NAMESPACE = uuid.uuid5(uuid.NAMESPACE_URL, "https://splatscan/register/global-id")

_IFC_B64 = "0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz_$"


def stable_global_id(scan_name: str, kind: str, key: str | int) -> str:
    """The IFC GlobalId (22 characters of IFC base 64) of uuid5(NAMESPACE, "scan/kind/key").

    ``kind`` names what the id is for ("asset", "storey", "space", ...), ``key`` its id
    within the scan (an asset's codebook id, a storey's or room's id)."""
    import ifcopenshell.guid

    u = uuid.uuid5(NAMESPACE, f"{scan_name}/{kind}/{key}")
    return ifcopenshell.guid.compress(u.hex)


def is_global_id(value: object) -> bool:
    """True for a well-formed IFC GlobalId (22 IFC base-64 characters, first one 0-3)."""
    return (isinstance(value, str) and len(value) == 22 and value[0] in "0123"
            and all(c in _IFC_B64 for c in value))
