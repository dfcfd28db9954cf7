"""The register stage's parameters."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from splatscan.errors import InputError


@dataclass(frozen=True)
class RegisterParams:
    reference: tuple[float, ...] | None = None
    """Scale from a known distance: (ax, ay, az, bx, by, bz, metres), two world points and the
    true distance between them. Wins over every other scale source."""
    capture_height: float | None = None
    """Scale from the drone's mean height above the floor in metres (when no reference)."""
    cell_m: float = 0.05
    """Occupancy grid resolution of the room partition, metres."""
    doorway_m: float = 1.3
    """The widest opening that still separates two rooms (doorways are closed below it)."""
    min_room_m2: float = 2.0
    """Free-space pieces smaller than this join their neighbour instead of being a room."""
    min_storey_height_m: float = 2.0
    """Two floors closer than this in height are one storey."""
    crop_px: int = 320
    """The longer side of each evidence crop, pixels."""

    def __post_init__(self) -> None:
        if self.reference is not None:
            object.__setattr__(self, "reference", tuple(float(v) for v in self.reference))

    def check(self) -> None:
        if self.reference is not None:
            if len(self.reference) != 7 or self.reference[6] <= 0:
                raise InputError("reference: expected ax,ay,az,bx,by,bz,metres with metres > 0")
            a, b = self.reference[:3], self.reference[3:6]
            if a == b:
                raise InputError("reference: the two points are the same point")
        if self.capture_height is not None and not self.capture_height > 0:
            raise InputError(f"capture_height {self.capture_height}: expected a height in metres > 0")
        for name in ("cell_m", "doorway_m", "min_room_m2", "min_storey_height_m"):
            if not getattr(self, name) > 0:
                raise InputError(f"{name} {getattr(self, name)}: expected a positive number")
        if not 32 <= self.crop_px <= 2048:
            raise InputError(f"crop_px {self.crop_px}: expected 32..2048")

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["reference"] = list(self.reference) if self.reference is not None else None
        return d
