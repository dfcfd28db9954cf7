"""The floor of each storey: the lowest large horizontal surface under the cameras that the
walls stand on.

Desk tops, counters, benches and table tops are horizontal planes too, and in a dense office
the camera sees more desk top than floor around it, so neither "the largest plane" nor "the
nearest layer under each camera" finds the floor. What tells a floor apart is the walls:
wall surface rises from just above a floor and none continues just below it; walls (and
furniture sides, legs, chair backs) run past a desk top on both sides of it; and the walls of
the storey underneath end at a ceiling from below. A *layer* is a peak of the horizontal
surface area by height; each layer is classified by the vertical surface in two thin bands
just above and just below it, over the floor area the layer covers. A floor is then the layer
the cameras fly above at a capture height (0.3-3.5 m over it, each camera its nearest such
floor below), so a storey's floor is found even where its ceiling of the storey below lies a
slab's thickness under it."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from splatscan.register.frame import SurfaceSamples

F64 = npt.NDArray[np.float64]

FLOOR, FURNITURE, CEILING, BARE, SMALL = "floor", "furniture", "ceiling", "no walls near it", "small"
MIN_FLOOR_SHARE = 0.1  # a floor holds at least this share of the largest layer's area
BAND_M = (0.03, 0.3)  # the bands just above and below a layer in which its walls are looked for
MIN_CAPTURE_M, MAX_CAPTURE_M = 0.3, 3.5  # how high a capture flies over its floor
CAMERA_RADIUS_M = 1.5  # a layer is under a camera when its surface lies within this of its vertical line
FLOOR_MAX_BELOW_SHARE = 0.25  # walls below / (above + below) of a floor at most
CEILING_MIN_BELOW_SHARE = 0.75  # ... of a ceiling at least


@dataclass(frozen=True)
class Layer:
    """One horizontal layer of surface: its height along up, area, and the wall evidence."""

    height: float
    area_m2: float
    samples: int
    walls_above_m2: float
    walls_below_m2: float
    walls_bottom: float | None  # the lowest wall surface over the layer's area (2nd percentile)
    kind: str  # FLOOR | FURNITURE | CEILING | BARE | SMALL

    @property
    def below_share(self) -> float:
        total = self.walls_above_m2 + self.walls_below_m2
        return self.walls_below_m2 / total if total > 0 else float("nan")

    def to_json(self, cameras: int | None = None) -> dict[str, Any]:
        d: dict[str, Any] = {"height": round(self.height, 3), "area_m2": round(self.area_m2, 2), "kind": self.kind,
             "walls_above_m2": round(self.walls_above_m2, 3), "walls_below_m2": round(self.walls_below_m2, 3),
             "walls_bottom": None if self.walls_bottom is None else round(self.walls_bottom, 3)}
        if cameras is not None:
            d["cameras_above"] = int(cameras)
        return d


def _plane_coords(points: F64, up: F64) -> F64:
    from splatscan.register.frame import plane_basis

    coords: F64 = points @ plane_basis(up).T
    return coords


def _peaks(h: F64, w: F64, bin_m: float, min_share: float) -> list[float]:
    """Heights of the local maxima of the area-by-height histogram holding at least
    ``min_share`` of the largest one (3 bins smoothed), highest area first."""
    edges = np.arange(h.min() - 2 * bin_m, h.max() + 3 * bin_m, bin_m)
    counts, _ = np.histogram(h, edges, weights=w)
    smooth = np.convolve(counts, [0.25, 0.5, 0.25], mode="same")
    k = np.arange(1, len(smooth) - 1)
    is_peak = (smooth[k] >= smooth[k - 1]) & (smooth[k] > smooth[k + 1])
    k = k[is_peak & (smooth[k] >= min_share * smooth.max())]
    order = k[np.argsort(-smooth[k])]
    return [float(0.5 * (edges[i] + edges[i + 1])) for i in order]


def find_layers(samples: SurfaceSamples, up: F64, centres: F64, *, bin_m: float = 0.02, min_share: float = 0.03,
                cell_m: float = 0.25) -> list[Layer]:
    """The horizontal layers below the highest camera, bottom to top, each classified by its walls."""
    from scipy import ndimage

    from splatscan.register.frame import horizontal, vertical

    hz = horizontal(samples, up)
    h_all = samples.means @ up
    top = float((centres @ up).max())
    sel = hz & (h_all < top)
    if sel.sum() < 30:
        return []
    h, w = h_all[sel], samples.areas[sel]
    xy = _plane_coords(samples.means[sel], up)
    vt = vertical(samples, up)
    vh, vw = h_all[vt], samples.areas[vt]
    vxy = _plane_coords(samples.means[vt], up)
    lo = np.minimum(xy.min(axis=0), vxy.min(axis=0) if len(vxy) else xy.min(axis=0)) - cell_m
    hi = np.maximum(xy.max(axis=0), vxy.max(axis=0) if len(vxy) else xy.max(axis=0)) + cell_m
    shape = tuple(np.ceil((hi - lo) / cell_m).astype(int) + 1)
    vij = np.floor((vxy - lo) / cell_m).astype(np.int64)
    chosen: list[float] = []
    for z in _peaks(h, w, bin_m, min_share):
        if all(abs(z - c) > 3 * bin_m for c in chosen):
            chosen.append(z)
    layers = []
    for z in sorted(chosen):
        near = np.abs(h - z) < 1.5 * bin_m
        if near.sum() < 20:
            continue
        height = float(np.average(h[near], weights=w[near]))
        ij = np.floor((xy[near] - lo) / cell_m).astype(np.int64)
        occ = np.zeros(shape, bool)
        occ[ij[:, 0], ij[:, 1]] = True
        occ = ndimage.binary_dilation(occ, iterations=2)
        over = occ[vij[:, 0], vij[:, 1]] if len(vij) else np.zeros(0, bool)
        d = vh - height
        above = float(vw[over & (d > BAND_M[0]) & (d < BAND_M[1])].sum())
        below = float(vw[over & (d < -BAND_M[0]) & (d > -BAND_M[1])].sum())
        walls_here = vh[over & (d > -BAND_M[1]) & (d < 3.0)]
        bottom = float(np.percentile(walls_here, 2)) if len(walls_here) >= 20 else None
        layers.append(Layer(height, float(w[near].sum()), int(near.sum()), above, below, bottom,
                            _kind(above, below)))
    largest = max((x.area_m2 for x in layers), default=0.0)
    return [replace(x, kind=SMALL) if x.kind == FLOOR and x.area_m2 < MIN_FLOOR_SHARE * largest else x
            for x in layers]


def _kind(above: float, below: float) -> str:
    total = above + below
    if total <= 1e-9:
        return BARE
    share = below / total
    if share <= FLOOR_MAX_BELOW_SHARE:
        return FLOOR
    if share >= CEILING_MIN_BELOW_SHARE:
        return CEILING
    return FURNITURE


def cameras_over(samples: SurfaceSamples, up: F64, centres: F64, layer: Layer,
                 bin_m: float = 0.02) -> npt.NDArray[np.bool_]:
    """[C] bool: the cameras with the layer's surface under them (within ``CAMERA_RADIUS_M`` of
    their vertical line) at a capture height above it."""
    from scipy.spatial import cKDTree

    from splatscan.register.frame import horizontal

    h_all = samples.means @ up
    mine = horizontal(samples, up) & (np.abs(h_all - layer.height) < 1.5 * bin_m)
    if mine.sum() < 5:
        return np.zeros(len(centres), bool)
    tree = cKDTree(_plane_coords(samples.means[mine], up))
    counts = np.array([len(n) for n in tree.query_ball_point(_plane_coords(centres, up), CAMERA_RADIUS_M)])
    rise: F64 = centres @ up - layer.height
    return (counts >= 5) & (rise >= MIN_CAPTURE_M) & (rise <= MAX_CAPTURE_M)


@dataclass(frozen=True)
class FloorChoice:
    """Per camera, the floor it flies over (index into ``floors``, -1 none), and what decided."""

    floors: list[Layer]
    camera_floor: npt.NDArray[np.intp]  # [C]
    layers: list[Layer]

    def heights(self) -> F64:
        """[C] the height of each camera's floor (NaN where none)."""
        hs = np.array([f.height for f in self.floors] + [np.nan], np.float64)
        return hs[self.camera_floor]

    def evidence(self, floor: Layer) -> dict[str, Any]:
        """What decided ``floor``: the layers considered and why the others are not it."""
        k = self.floors.index(floor)
        return {"rule": "the lowest large horizontal layer under the cameras that the walls stand on "
                        f"(wall surface within {BAND_M[0]:g}-{BAND_M[1]:g} m above it, at most "
                        f"{FLOOR_MAX_BELOW_SHARE:.0%} of it within as much below)",
                "chosen": floor.to_json(int((self.camera_floor == k).sum())),
                "layers_considered": [x.to_json() for x in self.layers]}


def choose_floors(samples: SurfaceSamples, up: F64, centres: F64) -> FloorChoice:
    """The floor layers and, per camera, the highest of them that it flies over at a capture height."""
    layers = find_layers(samples, up, centres)
    floors = [x for x in layers if x.kind == FLOOR]
    camera_floor = np.full(len(centres), -1, np.int64)
    best = np.full(len(centres), -np.inf)
    for k, f in enumerate(floors):
        over = cameras_over(samples, up, centres, f)
        take = over & (f.height > best)
        camera_floor[take] = k
        best[take] = f.height
    return FloorChoice(floors, camera_floor, layers)


def explain_no_floor(layers: list[Layer]) -> str:
    """Why no layer is a floor, in words (for the error)."""
    if not layers:
        return "no horizontal layer of surface lies under the cameras"
    parts = []
    for x in layers[:6]:
        why = {FURNITURE: "walls continue below it (a desk, counter or bench top)",
               CEILING: "walls end at it from below (a ceiling or a furniture top)", BARE: "no wall near it",
               SMALL: f"under {MIN_FLOOR_SHARE:.0%} of the largest layer's area",
               FLOOR: "no camera flies over it at a capture height"}[x.kind]
        parts.append(f"{x.height:.2f} m: {why}")
    return "; ".join(parts)
