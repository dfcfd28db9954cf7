"""The design model: the asset elements of an IFC file with their place, storey, space and box.

Each element's box comes from its own geometry (``ifcopenshell.geom``, world coordinates),
else from its type object's shape (RepresentationMaps) at its placement, else from the
placement alone (a point; a box of ``PLACEMENT_BOX_M``): the record's ``box_source`` says
which (``geometry``, ``type_geometry``, ``placement``). Lengths are in metres whatever the
file's unit. A file over the size limit is refused before it is parsed (InputError), one that
is not an IFC STEP file of IFC2X3, IFC4 or IFC4X3 as a FormatError naming the file."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from splatscan.design.mapping import MapRule, resolve
from splatscan.design.names import name_keys
from splatscan.errors import FormatError, InputError

SCHEMAS = ("IFC2X3", "IFC4", "IFC4X3")
# entities that are the building itself, never an asset
STRUCTURE = ("IfcWall", "IfcSlab", "IfcBeam", "IfcColumn", "IfcCovering", "IfcRoof", "IfcStair",
             "IfcStairFlight", "IfcRamp", "IfcRampFlight", "IfcRailing", "IfcCurtainWall", "IfcPlate",
             "IfcMember", "IfcFooting", "IfcPile", "IfcOpeningElement", "IfcVirtualElement",
             "IfcFlowSegment", "IfcFlowFitting", "IfcBuildingElementPart", "IfcDistributionPort")
PLACEMENT_BOX_M = 0.3
_NO_TYPE = {"", "NOTDEFINED", "USERDEFINED"}


@dataclass(frozen=True)
class DesignStorey:
    global_id: str
    name: str
    elevation: float  # metres, design frame


@dataclass(frozen=True)
class DesignElement:
    global_id: str
    ifc_class: str
    name: str | None
    type_name: str | None  # the element's type: ObjectType, PredefinedType or its type object's
    scan_class: str | None
    matched_by: str | None
    rule: str | None
    storey: str | None  # GlobalId of the storey holding it
    space: str | None  # Name of the IfcSpace holding it
    center: tuple[float, float, float]  # design frame, metres
    size: tuple[float, float, float]  # length >= width, width, height
    yaw_deg: float
    box_source: str  # geometry | type_geometry | placement


@dataclass
class DesignModel:
    path: Path
    schema: str
    storeys: list[DesignStorey]
    elements: list[DesignElement]  # mapped to a scan class
    ignored: Counter = field(default_factory=Counter)  # IFC class -> elements not read (structure, or no rule)

    def storey(self, global_id: str | None) -> DesignStorey | None:
        return next((s for s in self.storeys if s.global_id == global_id), None)


def open_ifc(path: str | Path, max_bytes: int):
    """The parsed file, or a clear refusal (too large, not STEP, not parsable, unknown schema)."""
    import ifcopenshell

    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: design model not found")
    size = path.stat().st_size
    if size > max_bytes:
        raise InputError(f"{path}: the design model is {size / 1e6:.3g} MB, over the limit of "
                         f"{max_bytes / 1e6:g} MB (DesignParams.max_ifc_mb / --max-mb)")
    with path.open("rb") as fh:
        head = fh.read(64)
    if head.startswith(b"PK"):
        raise FormatError(path, "is a zip archive (ifcZIP)", expected="an IFC STEP file (.ifc)", hint="unzip it first")
    if not head.lstrip(b"\xef\xbb\xbf \r\n\t").startswith(b"ISO-10303-21;"):
        raise FormatError(path, "does not start with ISO-10303-21;",
                          expected="an IFC STEP file (ifcXML and ifcJSON are not read)")
    try:
        f = ifcopenshell.open(str(path))
    except Exception as exc:  # ifcopenshell raises plain exceptions on a broken file
        raise FormatError(path, f"could not be parsed as IFC ({type(exc).__name__}: {exc})") from exc
    schema = str(f.schema)
    if not any(schema.upper().startswith(s) for s in SCHEMAS):
        raise FormatError(path, f"schema {schema}", field="FILE_SCHEMA", expected=" or ".join(SCHEMAS))
    return f


def _is_asset_candidate(el) -> bool:
    return not any(_is_a(el, s) for s in STRUCTURE)


def _is_a(el, entity: str) -> bool:
    try:
        return bool(el.is_a(entity))
    except RuntimeError:  # an entity this schema does not have (IfcSign in IFC4)
        return False


def _own_keys(el, type_obj) -> list[tuple[str, str]]:
    named: list[tuple[str, object]] = []
    for what, obj in (("element", el), ("type object", type_obj)):
        if obj is None:
            continue
        predefined = getattr(obj, "PredefinedType", None)
        for attr in ("ObjectType", "ElementType"):
            if hasattr(obj, attr):
                named.append((f"{what} {attr}", getattr(obj, attr)))
        if predefined and str(predefined) not in _NO_TYPE:
            named.append((f"{what} PredefinedType", predefined))
    for what, obj in (("element", el), ("type object", type_obj)):
        if obj is not None:
            named.append((f"{what} Name", getattr(obj, "Name", None)))
    out: list[tuple[str, str]] = []
    for what, value in named:
        for k in name_keys(value):
            if all(k != seen for _, seen in out):
                out.append((what, k))
    return out


def _type_label(el, type_obj) -> str | None:
    for obj in (el, type_obj):
        if obj is None:
            continue
        for attr in ("ObjectType", "ElementType", "PredefinedType"):
            value = getattr(obj, attr, None)
            if value and str(value) not in _NO_TYPE:
                return str(value)
    return getattr(type_obj, "Name", None) if type_obj is not None else None


def _box_from_vertices(verts: np.ndarray, x_axis: np.ndarray):
    a = float(np.arctan2(x_axis[1], x_axis[0])) if np.hypot(*x_axis[:2]) > 1e-9 else 0.0
    u, v = np.array([np.cos(a), np.sin(a)]), np.array([-np.sin(a), np.cos(a)])
    pu, pv, pz = verts[:, :2] @ u, verts[:, :2] @ v, verts[:, 2]
    lo, hi = np.array([pu.min(), pv.min(), pz.min()]), np.array([pu.max(), pv.max(), pz.max()])
    mid = (lo + hi) / 2
    center = (mid[0] * u + mid[1] * v).tolist() + [float(mid[2])]
    length, width, height = (hi - lo).tolist()
    yaw = np.degrees(a)
    if width > length:
        length, width, yaw = width, length, yaw + 90.0
    return tuple(float(c) for c in center), (length, width, height), float(yaw % 180.0)


def _shape_vertices(settings, what) -> np.ndarray | None:
    import ifcopenshell.geom

    try:
        shape = ifcopenshell.geom.create_shape(settings, what)
    except Exception:  # no or unsupported geometry: the caller falls back
        return None
    geometry: Any = getattr(shape, "geometry", shape)  # the element shape's mesh, or the mesh itself
    verts = np.asarray(geometry.verts, np.float64).reshape(-1, 3)
    return verts if len(verts) else None


def _element_box(el, type_obj, placement: np.ndarray, world_settings, local_settings):
    x_axis = placement[:3, 0]
    if el.Representation is not None:
        verts = _shape_vertices(world_settings, el)
        if verts is not None:
            return (*_box_from_vertices(verts, x_axis), "geometry")
    for rep_map in (getattr(type_obj, "RepresentationMaps", None) or ()):
        verts = _shape_vertices(local_settings, rep_map.MappedRepresentation)
        if verts is not None:
            world = verts @ placement[:3, :3].T + placement[:3, 3]
            return (*_box_from_vertices(world, x_axis), "type_geometry")
    s = PLACEMENT_BOX_M
    center = tuple(float(c) for c in placement[:3, 3])
    return center, (s, s, s), float(np.degrees(np.arctan2(x_axis[1], x_axis[0])) % 180.0), "placement"


def _storey_and_space(el) -> tuple[str | None, str | None]:
    import ifcopenshell.util.element as ue

    container = ue.get_container(el)
    space = None
    while container is not None and not container.is_a("IfcBuildingStorey"):
        if container.is_a("IfcSpace") and space is None:
            space = container.Name or container.LongName
        if container.is_a("IfcBuilding") or container.is_a("IfcSite"):
            return None, space
        container = ue.get_aggregate(container) or ue.get_container(container)
    return (container.GlobalId if container is not None else None), space


def _storeys(f, scale: float) -> list[DesignStorey]:
    import ifcopenshell.util.placement as up

    out = []
    for s in f.by_type("IfcBuildingStorey"):
        if s.Elevation is not None:
            z = float(s.Elevation) * scale
        elif s.ObjectPlacement is not None:
            z = float(up.get_local_placement(s.ObjectPlacement)[2, 3]) * scale
        else:
            z = 0.0
        out.append(DesignStorey(s.GlobalId, s.Name or s.LongName or s.GlobalId, z))
    return sorted(out, key=lambda s: s.elevation)


def read_design(path: str | Path, rules: list[MapRule], classes: list[str], *, max_bytes: int) -> DesignModel:
    """The elements of ``path`` that ``rules`` map to a class (``classes``: the scan's, preferred
    where several rules fit); the others are counted per IFC class in ``ignored``."""
    import ifcopenshell.geom
    import ifcopenshell.util.element as ue
    import ifcopenshell.util.placement as up
    import ifcopenshell.util.unit as uu

    path = Path(path)
    f = open_ifc(path, max_bytes)
    scale = float(uu.calculate_unit_scale(f))
    world, local = ifcopenshell.geom.settings(), ifcopenshell.geom.settings()
    world.set("use-world-coords", True)
    known = set(classes)
    elements: list[DesignElement] = []
    ignored: Counter[str] = Counter()
    for el in f.by_type("IfcElement"):
        if not _is_asset_candidate(el):
            ignored[el.is_a()] += 1
            continue
        type_obj = ue.get_type(el)
        found = resolve(lambda e, el=el: _is_a(el, e), _own_keys(el, type_obj), rules, known)
        if found.scan_class is None:
            ignored[el.is_a()] += 1
            continue
        placement = np.eye(4)
        if el.ObjectPlacement is not None:
            placement = np.asarray(up.get_local_placement(el.ObjectPlacement), np.float64)
            placement[:3, 3] *= scale
        center, size, yaw, source = _element_box(el, type_obj, placement, world, local)
        storey, space = _storey_and_space(el)
        elements.append(DesignElement(
            el.GlobalId, el.is_a(), el.Name, _type_label(el, type_obj), found.scan_class, found.matched_by,
            found.rule.source if found.rule else None, storey, space, center, size, yaw, source))
    return DesignModel(path, str(f.schema), _storeys(f, scale), elements, ignored)
