"""What an asset's own Gaussians say about which object it is: shape and colour descriptors.

A moved object keeps its shape, its size and its colours; another object of the same class
usually differs in one of them (another table's size, another poster's print, a chair of
another colour). Before a removal and an addition of one class are paired as a move, their
descriptors must agree as closely as the descriptors of the objects that stayed agree between
the two captures.

A descriptor (``describe``): the asset's robust box extents (the 2nd-98th percentile box of its
Gaussians, the two horizontal extents sorted so that a turn about the vertical does not change
them), the mean colour and a soft 4x4x4 RGB histogram of its opaque Gaussians, and their median
size (the geometric mean of a Gaussian's three scales, base units). ``compare`` gives one
distance per part:

- ``extent``: mean |log ratio| of the sorted extents;
- ``colour``: RGB distance of the mean colours (0..1 channels);
- ``histogram``: 1 - the histograms' intersection (0: the same colour mix, 1: none shared);
- ``gaussian_size``: |log ratio| of the median Gaussian sizes.

``calibrate`` measures each distance over the assets that stayed (same label, each still in the
other splat, centres closer than ``moved_min_m``, mutually nearest): a part's tolerance is the
``descriptor_quantile`` of those distances times ``descriptor_margin``, never under its floor
(the ``*_tolerance_min`` parameters: what a reconstruction changes in an object that did not
change); with fewer than ``descriptor_min_pairs`` such pairs the floors are the tolerances.
Two assets are ``alike`` when every part is within its tolerance.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from splatscan.compare.params import CompareParams

if TYPE_CHECKING:
    from splatscan.compare.match import Asset

PARTS = ("extent", "colour", "histogram", "gaussian_size")
BINS = 4  # per RGB channel
FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Descriptor:
    """An asset's colour statistics and Gaussian size (its extents are its box, ``Asset.lo``/``hi``)."""

    n: int  # opaque Gaussians described
    colour_sum: FloatArray  # [3] sum of their RGB
    histogram: FloatArray  # [BINS**3] soft counts (sums to n)
    gaussian_size: float  # median Gaussian size, base units

    @property
    def colour(self) -> FloatArray:
        return self.colour_sum / max(self.n, 1)

    def merged(self, other: Descriptor) -> Descriptor:
        """The descriptor of both assets' Gaussians together (an object the codebook split)."""
        n = self.n + other.n
        size = (self.gaussian_size * self.n + other.gaussian_size * other.n) / max(n, 1)
        return Descriptor(n, self.colour_sum + other.colour_sum, self.histogram + other.histogram, float(size))


def soft_histogram(colors: FloatArray) -> FloatArray:
    """[BINS**3] trilinear-weighted counts of RGB colours in 0..1 (no jump at a bin edge)."""
    c = np.clip(np.asarray(colors, np.float64), 0.0, 1.0) * (BINS - 1)
    lo = np.minimum(np.floor(c).astype(np.int64), BINS - 2)
    w1 = c - lo
    out = np.zeros(BINS ** 3)
    for dr in (0, 1):
        for dg in (0, 1):
            for db in (0, 1):
                d = np.array([dr, dg, db])
                w = np.prod(np.where(d == 1, w1, 1.0 - w1), axis=1)
                idx = ((lo[:, 0] + dr) * BINS + lo[:, 1] + dg) * BINS + lo[:, 2] + db
                out += np.bincount(idx, weights=w, minlength=BINS ** 3)
    return out


def describe(colors: npt.ArrayLike, scales: npt.ArrayLike) -> Descriptor | None:
    """The descriptor of an asset's opaque Gaussians (``colors`` [N, 3] in 0..1, ``scales`` [N, 3]
    in base units); None without Gaussians."""
    colors = np.asarray(colors, np.float64).reshape(-1, 3)
    if len(colors) == 0:
        return None
    size = float(np.median(np.cbrt(np.prod(np.maximum(np.asarray(scales, np.float64).reshape(-1, 3), 1e-9), axis=1))))
    return Descriptor(len(colors), colors.sum(axis=0), soft_histogram(colors), size)


def sorted_extent(lo: FloatArray, hi: FloatArray) -> FloatArray:
    """(smaller horizontal, larger horizontal, vertical) extents of a box; z is up."""
    e = np.maximum(np.asarray(hi, np.float64) - np.asarray(lo, np.float64), 1e-3)
    return np.array([min(e[0], e[1]), max(e[0], e[1]), e[2]])


def compare(a: Asset, b: Asset, da: Descriptor | None = None, db: Descriptor | None = None) -> dict[str, float] | None:
    """The four distances between two assets (their own descriptors unless ``da`` / ``db`` are
    given: a split object's merged one); None when either has no descriptor."""
    da = a.descriptor if da is None else da
    db = b.descriptor if db is None else db
    if da is None or db is None:
        return None
    ha, hb = da.histogram / max(da.n, 1), db.histogram / max(db.n, 1)
    return {"extent": float(np.mean(np.abs(np.log(sorted_extent(a.lo, a.hi) / sorted_extent(b.lo, b.hi))))),
            "colour": float(np.linalg.norm(da.colour - db.colour)),
            "histogram": float(1.0 - np.minimum(ha, hb).sum()),
            "gaussian_size": float(abs(np.log(max(da.gaussian_size, 1e-9) / max(db.gaussian_size, 1e-9))))}


def floors(params: CompareParams) -> dict[str, float]:
    return {"extent": params.extent_tolerance_min, "colour": params.colour_tolerance_min,
            "histogram": params.histogram_tolerance_min, "gaussian_size": params.gaussian_size_tolerance_min}


def stayed_pairs(base: Sequence[Asset], new: Sequence[Asset], base_here: Mapping[int, bool | None],
                 new_before: Mapping[int, bool | None], near: float) -> list[tuple[int, int]]:
    """Index pairs of the assets that stayed: same label, both still in the other splat, mutually
    nearest and closer than ``near``."""
    bi = [i for i, a in enumerate(base) if base_here.get(a.id) is True and a.descriptor is not None]
    nj = [j for j, a in enumerate(new) if new_before.get(a.id) is True and a.descriptor is not None]
    if not bi or not nj:
        return []
    d = np.array([[np.linalg.norm(base[i].center - new[j].center) if base[i].label == new[j].label else np.inf
                   for j in nj] for i in bi])
    out = []
    for r, i in enumerate(bi):
        c = int(np.argmin(d[r]))
        if d[r, c] < near and int(np.argmin(d[:, c])) == r:
            out.append((i, nj[c]))
    return out


@dataclass(frozen=True)
class Tolerances:
    """Per part, the largest distance of one object seen in both captures; how it was found."""

    values: dict[str, float]
    pairs: int  # stayed pairs measured
    source: str  # "stayed pairs" or "floors"
    measured: dict[str, float]  # the quantile of each part over the stayed pairs (empty with "floors")

    def alike(self, dist: Mapping[str, float]) -> bool:
        return all(dist[k] <= self.values[k] for k in PARTS)

    def score(self, dist: Mapping[str, float]) -> float:
        """Mean of each part's distance over its tolerance (1: at the tolerances)."""
        return float(np.mean([dist[k] / max(self.values[k], 1e-12) for k in PARTS]))

    def beyond(self, dist: Mapping[str, float]) -> list[str]:
        """The parts over their tolerance, as text."""
        return [f"{k} {dist[k]:.3f} > {self.values[k]:.3f}" for k in PARTS if dist[k] > self.values[k]]

    def to_dict(self) -> dict[str, Any]:
        return {"tolerance": {k: round(v, 4) for k, v in self.values.items()}, "stayed_pairs": self.pairs,
                "source": self.source, "measured": {k: round(v, 4) for k, v in self.measured.items()}}


def calibrate(base: Sequence[Asset], new: Sequence[Asset], base_here: Mapping[int, bool | None],
              new_before: Mapping[int, bool | None], params: CompareParams) -> Tolerances:
    """Each part's tolerance from the assets that stayed (module doc)."""
    fl = floors(params)
    pairs = stayed_pairs(base, new, base_here, new_before, params.moved_min_m)
    dists = [d for i, j in pairs if (d := compare(base[i], new[j])) is not None]
    if len(dists) < max(1, params.descriptor_min_pairs):
        return Tolerances(dict(fl), len(dists), "floors", {})
    measured = {k: float(np.quantile([d[k] for d in dists], params.descriptor_quantile)) for k in PARTS}
    values = {k: max(fl[k], params.descriptor_margin * measured[k]) for k in PARTS}
    return Tolerances(values, len(dists), "stayed pairs", measured)


def describe_assets(assets: Sequence[Asset], points: Callable[[int], tuple[npt.ArrayLike, npt.ArrayLike]]) -> None:
    """Give each asset its descriptor (in place); ``points(id)`` -> (colours [N, 3], scales [N, 3] in
    base units) of the asset's opaque Gaussians."""
    for a in assets:
        colors, scales = points(a.id)
        a.descriptor = describe(colors, scales)
