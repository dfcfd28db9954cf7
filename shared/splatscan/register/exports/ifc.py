"""The register as IFC4 (docs/register.md, "Exports"), through ifcopenshell.api.

IfcProject (metres; a 3D "Model" context with a "Body" subcontext) → IfcSite → IfcBuilding →
IfcBuildingStorey per storey → IfcSpace per room (its polygon extruded to the room's height).
Each asset is the entity of ``ifc_classes.IFC_CLASSES``, contained in its IfcSpace (its
storey when it has no room, the building when it has no storey), placed at its oriented
box's centre rotated by its yaw, with a box body, a "SplatScan classes" classification
reference and Pset_ConstructionOccurence (TagNumber = asset id, AssetIdentifier = GlobalId).
Every GlobalId is derived from the scan name (``register.ids.stable_global_id``) or is the
asset's ``global_id``: the same register always exports the same ids.

A re-scan's export (``changes`` from ``compare.ids.carry_forward_changes``) gives each asset the
comparison's property set ``CHANGE_PSET``: Change (IfcLabel, the class), BaselineAssetId
(IfcInteger; absent for added) and, for a moved asset, Displacement (IfcLengthMeasure, the
length) and DisplacementX/Y/Z (IfcLengthMeasure, building frame). An asset the comparison does
not name gets none; without a comparison no element has it. These psets are made after every
other entity, so the other entities' derived GlobalIds are those of the plain export."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from splatscan.errors import FormatError
from splatscan.register.exports.changes import AssetChange, Changes
from splatscan.register.ids import is_global_id, stable_global_id
from splatscan.register.ifc_classes import ifc_class_of
from splatscan.register.model import Register, RegisteredAsset, register_path

if TYPE_CHECKING:
    import ifcopenshell

    Entity = ifcopenshell.entity_instance

CLASSIFICATION = "SplatScan classes"
CHANGE_PSET = "SplatScan_Change"
MIN_SIZE_M = 0.001  # IFC lengths of a body must be > 0: a flat box gets 1 mm


def _check_ids(register: Register, source: Path | None) -> None:
    seen: dict[str, int] = {}
    where = source or "register.json"
    for i, a in enumerate(register.assets):
        if not is_global_id(a.global_id):
            raise FormatError(where, f"global_id {a.global_id!r} of asset {a.id} is not an IFC GlobalId",
                              field=f"assets[{i}].global_id", expected="22 characters of IFC base 64",
                              hint="rerun `splatscan register`")
        if a.global_id in seen:
            raise FormatError(where, f"global_id {a.global_id!r} is used by assets {seen[a.global_id]} and {a.id}",
                              field=f"assets[{i}].global_id", expected="one GlobalId per asset")
        seen[a.global_id] = a.id
    for kind, ids in (("storeys", [s.id for s in register.storeys]), ("rooms", [r.id for r in register.rooms])):
        dup = sorted({i for i in ids if ids.count(i) > 1})
        if dup:
            raise FormatError(where, f"ids {dup} occur more than once", field=kind, expected="unique ids")
    storeys = {s.id for s in register.storeys}
    for i, r in enumerate(register.rooms):
        if r.storey not in storeys:
            raise FormatError(where, f"room {r.id}'s storey {r.storey!r} is not in storeys",
                              field=f"rooms[{i}].storey")


def _extruded(f: ifcopenshell.file, profile: Entity, depth: float, z0: float = 0.0) -> Entity:
    position = f.createIfcAxis2Placement3D(f.createIfcCartesianPoint((0.0, 0.0, float(z0))), None, None)
    return f.createIfcExtrudedAreaSolid(profile, position, f.createIfcDirection((0.0, 0.0, 1.0)), float(depth))


def _body(f: ifcopenshell.file, context: Entity, solid: Entity) -> Entity:
    return f.createIfcShapeRepresentation(context, "Body", "SweptSolid", [solid])


def change_properties(f: ifcopenshell.file, c: AssetChange | None) -> dict[str, Any]:
    """The ``CHANGE_PSET`` properties of one asset's ``AssetChange`` (empty: none to write)."""
    if c is None or c.change is None:
        return {}
    props: dict[str, Any] = {"Change": c.change}
    if c.baseline_asset_id is not None:
        props["BaselineAssetId"] = int(c.baseline_asset_id)
    if c.displacement_m is not None:
        props["Displacement"] = f.createIfcLengthMeasure(float(c.distance_m or 0.0))
        for k, v in zip("XYZ", c.displacement_m, strict=False):
            props[f"Displacement{k}"] = f.createIfcLengthMeasure(float(v))
    return props


def _placement(z: float = 0.0) -> npt.NDArray[np.float64]:
    m = np.eye(4, dtype=np.float64)
    m[2, 3] = z
    return m


class _IfcBuilder:
    """The steps of ``build_ifc``, in the order the entities are created (the derived GlobalIds
    of relationships and property sets follow that order)."""

    def __init__(self, register: Register, source: Path | None) -> None:
        import ifcopenshell.api.context
        import ifcopenshell.api.project
        import ifcopenshell.api.unit

        self.register = register
        self.source = source
        self.scan = register.scan or "scan"
        self.fixed: set[int] = set()  # entities whose GlobalId was set on purpose
        self.f: ifcopenshell.file = ifcopenshell.api.project.create_file(version="IFC4")
        self.project = self.rooted("IfcProject", "project", self.scan, name=self.scan)
        ifcopenshell.api.unit.assign_unit(self.f, length={"is_metric": True, "raw": "METERS"})
        model = ifcopenshell.api.context.add_context(self.f, context_type="Model")
        self.body = ifcopenshell.api.context.add_context(self.f, context_type="Model", context_identifier="Body",
                                                         target_view="MODEL_VIEW", parent=model)
        self.storeys: dict[str, Entity] = {}
        self.spaces: dict[str, Entity] = {}
        self.elements: list[Entity] = []

    def gid(self, kind: str, key: str | int) -> str:
        return stable_global_id(self.scan, kind, key)

    def rooted(self, ifc_class: str, kind: str, key: str | int, name: str | None = None,
               predefined: str | None = None) -> Entity:
        import ifcopenshell.api.root

        el = ifcopenshell.api.root.create_entity(self.f, ifc_class=ifc_class, name=name, predefined_type=predefined)
        el.GlobalId = self.gid(kind, key)
        self.fixed.add(el.id())
        return el

    def site_and_building(self) -> None:
        import ifcopenshell.api.aggregate
        import ifcopenshell.api.geometry

        site = self.rooted("IfcSite", "site", self.scan, name=self.scan)
        self.building = self.rooted("IfcBuilding", "building", self.scan, name=self.scan)
        ifcopenshell.api.aggregate.assign_object(self.f, products=[site], relating_object=self.project)
        ifcopenshell.api.aggregate.assign_object(self.f, products=[self.building], relating_object=site)
        for el in (site, self.building):
            ifcopenshell.api.geometry.edit_object_placement(self.f, product=el, matrix=np.eye(4))

    def add_storeys(self) -> None:
        import ifcopenshell.api.aggregate
        import ifcopenshell.api.geometry

        for s in self.register.storeys:
            st = self.rooted("IfcBuildingStorey", "storey", s.id, name=s.id)
            st.Elevation = float(s.elevation)
            st.Description = f"storey {s.index}, floor to ceiling {s.height:.2f} m"
            ifcopenshell.api.aggregate.assign_object(self.f, products=[st], relating_object=self.building)
            ifcopenshell.api.geometry.edit_object_placement(self.f, product=st, matrix=_placement(s.elevation))
            self.storeys[s.id] = st

    def add_spaces(self) -> None:
        import ifcopenshell.api.aggregate
        import ifcopenshell.api.geometry

        f = self.f
        for k, r in enumerate(self.register.rooms):
            storey = self.register.storey(r.storey)
            sp = self.rooted("IfcSpace", "space", r.id, name=r.id, predefined="SPACE")
            sp.LongName = r.name
            ifcopenshell.api.aggregate.assign_object(f, products=[sp], relating_object=self.storeys[r.storey])
            ifcopenshell.api.geometry.edit_object_placement(f, product=sp,
                                                            matrix=_placement(storey.elevation if storey else 0.0))
            pts = [f.createIfcCartesianPoint((float(x), float(y))) for x, y in r.polygon]
            if len(pts) < 3:
                raise FormatError(self.source or "register.json", f"room {r.id} has {len(pts)} polygon vertices",
                                  field=f"rooms[{k}].polygon", expected="at least 3 vertices")
            profile = f.createIfcArbitraryClosedProfileDef("AREA", r.name, f.createIfcPolyline(pts + [pts[0]]))
            height = r.height if r.height > 0 else (storey.height if storey else 0.0)
            solid = _extruded(f, profile, max(height, MIN_SIZE_M))
            ifcopenshell.api.geometry.assign_representation(f, product=sp, representation=_body(f, self.body, solid))
            self.spaces[r.id] = sp

    def add_asset(self, a: RegisteredAsset) -> Entity:
        import ifcopenshell.api.geometry
        import ifcopenshell.api.pset
        import ifcopenshell.api.root
        import ifcopenshell.api.spatial

        f = self.f
        cls = ifc_class_of(a.label)
        el = ifcopenshell.api.root.create_entity(f, ifc_class=cls.entity, name=f"{a.label} {a.id}")
        el.GlobalId = a.global_id
        self.fixed.add(el.id())
        el.PredefinedType = cls.predefined_type
        el.ObjectType = cls.object_type
        el.Tag = str(a.id)
        el.Description = a.label
        container = self.spaces.get(a.room) if a.room else None
        if container is None:
            container = self.storeys.get(a.storey, self.building) if a.storey else self.building
        ifcopenshell.api.spatial.assign_container(f, products=[el], relating_structure=container)
        ifcopenshell.api.geometry.edit_object_placement(f, product=el, matrix=a.obox.matrix())
        length, width, height = (max(float(v), MIN_SIZE_M) for v in a.obox.size)
        profile = f.createIfcRectangleProfileDef("AREA", None, None, length, width)
        solid = _extruded(f, profile, height, -height / 2)
        ifcopenshell.api.geometry.assign_representation(f, product=el, representation=_body(f, self.body, solid))
        pset = ifcopenshell.api.pset.add_pset(f, product=el, name="Pset_ConstructionOccurence")
        ifcopenshell.api.pset.edit_pset(f, pset=pset, properties={"TagNumber": str(a.id),
                                                                  "AssetIdentifier": a.global_id})
        ours = ifcopenshell.api.pset.add_pset(f, product=el, name="SplatScan_Asset")
        ifcopenshell.api.pset.edit_pset(f, pset=ours, properties={
            "Class": a.label, "Confidence": float(a.confidence),
            "Room": a.room or "unassigned", "Storey": a.storey or "unassigned"})
        return el

    def classify(self) -> None:
        import ifcopenshell.api.classification

        by_class: dict[str, list[Entity]] = {}
        for a, el in zip(self.register.assets, self.elements, strict=True):
            by_class.setdefault(a.label, []).append(el)
        if not by_class:
            return
        classification = ifcopenshell.api.classification.add_classification(self.f, classification=CLASSIFICATION)
        classification.Source = "SplatScan"
        classification.Description = "the detector classes of the scan (docs/register.md)"
        for label in sorted(by_class):
            ifcopenshell.api.classification.add_reference(self.f, products=by_class[label], identification=label,
                                                          name=label, classification=classification)

    def add_changes(self, changes: Changes) -> None:
        import ifcopenshell.api.pset

        for a, el in zip(self.register.assets, self.elements, strict=False):
            props = change_properties(self.f, changes.get(a.id))
            if props:
                pset = ifcopenshell.api.pset.add_pset(self.f, product=el, name=CHANGE_PSET)
                ifcopenshell.api.pset.edit_pset(self.f, pset=pset, properties=props)

    def derive_ids(self) -> None:
        """Relationships and property sets got random ids from the API: derive them in creation order."""
        for el in sorted(self.f.by_type("IfcRoot"), key=lambda e: e.id()):
            if el.id() not in self.fixed:
                el.GlobalId = self.gid("entity", el.id())


def build_ifc(register: Register, *, source: Path | None = None, changes: Changes | None = None) -> ifcopenshell.file:
    """The ``ifcopenshell.file`` of ``register``. ``source`` names register.json in errors;
    ``changes``: {asset id: ``compare.ids.AssetChange``} of a re-scan, or None."""
    _check_ids(register, source)
    b = _IfcBuilder(register, source)
    b.site_and_building()
    b.add_storeys()
    b.add_spaces()
    b.elements = [b.add_asset(a) for a in register.assets]
    b.classify()
    if changes is not None:  # last, so the entities above keep the ids of the plain export
        b.add_changes(changes)
    b.derive_ids()
    return b.f


def write_ifc(register: Register, path: str | Path, *, source: Path | None = None,
              changes: Changes | None = None) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    f = build_ifc(register, source=source, changes=changes)
    f.header.file_name.name = path.name
    f.header.file_name.originating_system = "SplatScan asset register"
    tmp = path.with_name(path.name + ".tmp")
    f.write(str(tmp), format=".ifc")
    tmp.replace(path)
    return path


def export_ifc(register: Register, result_dir: str | Path, out: str | Path,
               changes: Changes | None = None) -> list[Path]:
    return [write_ifc(register, out, source=register_path(result_dir), changes=changes)]
