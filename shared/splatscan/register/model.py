"""The register's records and ``register.json`` (docs/register.md), read and written here only."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from splatscan.errors import FormatError, read_format_json

REGISTER_FORMAT = "splatscan-register/1"
REGISTER_DIR = "register"
UNASSIGNED = "unassigned"  # how exports and the API name "no room"
F64 = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Storey:
    id: str
    index: int
    elevation: float
    height: float
    floor: dict[str, Any] = field(default_factory=dict, compare=False)
    """What decided the floor (``splatscan.register.floor``): the chosen layer, the layers
    considered and why, the capture height over it."""


@dataclass(frozen=True)
class Room:
    id: str
    storey: str
    name: str
    polygon: tuple[tuple[float, float], ...]
    area_m2: float
    height: float

    @property
    def origin(self) -> tuple[float, float]:
        xy = np.asarray(self.polygon)
        return float(xy[:, 0].min()), float(xy[:, 1].min())


@dataclass(frozen=True)
class OrientedBox:
    center: tuple[float, float, float]
    size: tuple[float, float, float]  # length >= width, width, height
    yaw_deg: float  # length axis from building x, in [0, 180)

    def corners(self) -> F64:
        """[8, 3]: the bottom four counter-clockwise, then the top four."""
        c = np.asarray(self.center)
        length, width, height = self.size
        a = np.radians(self.yaw_deg)
        u, v = np.array([np.cos(a), np.sin(a)]), np.array([-np.sin(a), np.cos(a)])
        foot = [c[:2] + su * length / 2 * u + sv * width / 2 * v for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
        return np.array([[*p, c[2] + dz * height / 2] for dz in (-1, 1) for p in foot], np.float64)

    def footprint(self) -> F64:
        return self.corners()[:4, :2]

    def matrix(self) -> F64:
        """4x4 placement: the box's centre, x along its length, z up."""
        a = np.radians(self.yaw_deg)
        m = np.eye(4, dtype=np.float64)
        m[:3, :3] = [[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]]
        m[:3, 3] = self.center
        return m


@dataclass(frozen=True)
class Sighting:
    view: str
    mask: int
    bbox: tuple[float, float, float, float]
    score: float


@dataclass(frozen=True)
class BestView:
    view: str
    mask: int
    bbox: tuple[float, float, float, float]
    score: float
    crop: str | None  # relative to register/


@dataclass(frozen=True)
class SourceFrame:
    frame: str
    index: int
    time_s: float | None
    equirect_px: tuple[float, float]
    panorama_size: tuple[int, int]


@dataclass(frozen=True)
class RegisteredAsset:
    """``confidence``: the mean detector score of the asset's masks, in [0, 1];
    ``score_aggregate``: the paper's c_O = ln(n_masks) x that mean (``inventory.AssetRecord``)."""

    id: int
    label: str
    confidence: float
    storey: str | None
    room: str | None
    center: tuple[float, float, float]
    room_position: tuple[float, float, float] | None
    obox: OrientedBox
    global_id: str
    best_view: BestView | None
    sightings: tuple[Sighting, ...] = ()
    source_frame: SourceFrame | None = None
    score_aggregate: float = 0.0


@dataclass(frozen=True)
class Frame:
    building_from_world: tuple[tuple[float, ...], ...]  # 4x4
    scale: float
    scale_source: str  # "reference" | "capture-height" | "synthetic-metres" | "sfm"
    up_world: tuple[float, float, float]
    floor_inliers: int
    floor_rms_m: float
    floor_evidence: dict[str, Any] = field(default_factory=dict, compare=False)
    """What decided the lowest storey's floor, as ``Storey.floor``, and the plane fit's offset."""

    @property
    def matrix(self) -> F64:
        return np.asarray(self.building_from_world, np.float64)

    def to_building(self, points_world: npt.ArrayLike) -> F64:
        m = self.matrix
        out: F64 = np.asarray(points_world, np.float64) @ m[:3, :3].T + m[:3, 3]
        return out

    def to_world(self, points_building: npt.ArrayLike) -> F64:
        m = np.asarray(np.linalg.inv(self.matrix), np.float64)
        out: F64 = np.asarray(points_building, np.float64) @ m[:3, :3].T + m[:3, 3]
        return out


@dataclass(frozen=True)
class Register:
    scan: str
    frame: Frame
    storeys: tuple[Storey, ...]
    rooms: tuple[Room, ...]
    assets: tuple[RegisteredAsset, ...]
    timings_s: dict[str, float] = field(default_factory=dict)
    corrections: dict[str, int] | None = None  # a corrected result's counts (inventory.corrections_of)

    def room(self, room_id: str) -> Room | None:
        return next((r for r in self.rooms if r.id == room_id), None)

    def storey(self, storey_id: str) -> Storey | None:
        return next((s for s in self.storeys if s.id == storey_id), None)

    def assets_in(self, room_id: str | None) -> list[RegisteredAsset]:
        return [a for a in self.assets if a.room == room_id]

    def to_json(self) -> dict[str, Any]:
        doc = {"format": REGISTER_FORMAT, "scan": self.scan, "frame": asdict(self.frame),
               "storeys": [asdict(s) for s in self.storeys], "rooms": [asdict(r) for r in self.rooms],
               "assets": [asdict(a) for a in self.assets],
               "unassigned": {"assets": [a.id for a in self.assets if a.room is None],
                              "reason": "no room polygon contains the asset's footprint centre"},
               "timings_s": self.timings_s}
        if self.corrections is not None:
            doc["corrections"] = self.corrections
        out: dict[str, Any] = json.loads(json.dumps(doc))  # tuples -> lists
        return out

    def write(self, result_dir: str | Path) -> Path:
        path = Path(result_dir) / REGISTER_DIR / "register.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(json.dumps(self.to_json(), indent=1))
        tmp.replace(path)
        return path


def _confidences(a: dict[str, Any]) -> dict[str, float]:
    """``confidence`` and ``score_aggregate`` of a register.json asset. An older file has only
    ``confidence``, which there is the paper's aggregate: it becomes ``score_aggregate``, and the
    confidence is the mean score of the asset's sightings (its relabelled masks; 0 without any)."""
    if "score_aggregate" in a:
        conf = float(a["confidence"])
        if not 0.0 <= conf <= 1.0:
            raise ValueError(f"confidence {conf} is not in [0, 1]")
        return {"confidence": conf, "score_aggregate": float(a["score_aggregate"])}
    scores = [float(s["score"]) for s in a.get("sightings") or ()]
    mean = min(max(sum(scores) / len(scores), 0.0), 1.0) if scores else 0.0
    return {"confidence": round(mean, 6), "score_aggregate": float(a["confidence"])}


def register_path(result_dir: str | Path) -> Path:
    return Path(result_dir) / REGISTER_DIR / "register.json"


def has_register(result_dir: str | Path) -> bool:
    return register_path(result_dir).is_file()


def read_register(result_dir: str | Path) -> Register:
    """``OUT/register/register.json``, validated; a broken file is refused naming the field."""
    path = register_path(result_dir)
    doc = read_format_json(path, REGISTER_FORMAT, missing_hint="run `splatscan register SCAN RESULT` first")
    where = "frame"
    try:
        frame = Frame(**{k: doc["frame"][k] for k in Frame.__dataclass_fields__
                         if k != "floor_evidence" or k in doc["frame"]})
        if np.asarray(frame.building_from_world, float).shape != (4, 4):
            raise ValueError("building_from_world is not 4x4")
        where = "storeys"
        storeys = tuple(Storey(**s) for s in doc["storeys"])
        where = "rooms"
        rooms = tuple(Room(**{**r, "polygon": tuple(tuple(map(float, p)) for p in r["polygon"])}) for r in doc["rooms"])
        where = "assets"
        assets = []
        for i, a in enumerate(doc["assets"]):
            where = f"assets[{i}]"
            assets.append(RegisteredAsset(
                **{**a, **_confidences(a), "obox": OrientedBox(**a["obox"]),
                   "best_view": BestView(**a["best_view"]) if a.get("best_view") else None,
                   "sightings": tuple(Sighting(**s) for s in a.get("sightings", ())),
                   "source_frame": SourceFrame(**a["source_frame"]) if a.get("source_frame") else None,
                   "center": tuple(a["center"]),
                   "room_position": tuple(a["room_position"]) if a.get("room_position") else None}))
    except (KeyError, TypeError, ValueError) as exc:
        raise FormatError(path, f"malformed ({exc!r})", field=where,
                          expected="the layout of docs/register.md") from exc
    known_storeys = {s.id for s in storeys}
    known_rooms = {r.id for r in rooms}
    for i, a in enumerate(assets):
        if a.storey is not None and a.storey not in known_storeys:
            raise FormatError(path, f"storey {a.storey!r} is not in storeys", field=f"assets[{i}].storey")
        if a.room is not None and a.room not in known_rooms:
            raise FormatError(path, f"room {a.room!r} is not in rooms", field=f"assets[{i}].room")
    corrections = doc.get("corrections") if isinstance(doc.get("corrections"), dict) else None
    return Register(doc.get("scan", ""), frame, storeys, rooms, tuple(assets), doc.get("timings_s", {}), corrections)
