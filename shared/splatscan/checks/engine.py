"""The checks themselves: each rule kind is one function of (rule, Site) returning a
``RuleResult`` with one item per subject (or per uncovered area); the statuses are ``pass``,
``fail`` and ``cannot_decide`` (the measurement's uncertainty straddles the limit, or the
measured object is not shaped like what it is said to be)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from splatscan.checks.kinds import check_kind, kinds
from splatscan.checks.rules import Rule
from splatscan.checks.walkable import WalkGrid, box_mask, geodesic, mask_polygons

if TYPE_CHECKING:
    from splatscan.checks.front import WallSamples
    from splatscan.register.model import OrientedBox

PASS, FAIL, UNDECIDED = "pass", "fail", "cannot_decide"
STATUSES = (PASS, FAIL, UNDECIDED)


@dataclass(frozen=True)
class Subject:
    """An asset as the checks see it: its box in the building frame and, for the height
    rules, the uncertainty of its top and bottom (metres, one-sided spread of the box)."""

    id: int
    label: str
    storey: str | None
    room: str | None
    obox: OrientedBox
    top_sigma: float = 0.0
    bottom_sigma: float = 0.0
    evidence: str | None = None  # the evidence crop, relative to the result directory
    confidence: float = 1.0
    points: np.ndarray | None = field(default=None, compare=False, repr=False)
    """[M, 3] its Gaussians' centres (building frame): what it physically occupies, for the
    obstruction and visibility tests (its box when None: the true scene's exact boxes)."""
    seen_from: np.ndarray | None = field(default=None, compare=False, repr=False)
    """[K, 3] the camera centres of its sightings (building frame): the side it was seen from."""

    @property
    def bottom(self) -> float:
        return self.obox.center[2] - self.obox.size[2] / 2

    @property
    def top(self) -> float:
        return self.obox.center[2] + self.obox.size[2] / 2


# The sizes an asset of a class can have (box length, height in metres): outside them the box is
# a merge with something else or a part seen, and what the rule measures on it cannot be decided.
SHAPES = {"fire extinguisher": {"length": (0.08, 0.45), "height": (0.25, 1.0)},
          "fire alarm": {"length": (0.04, 0.4), "height": (0.05, 0.4)},
          "exit sign": {"length": (0.15, 0.7), "height": (0.08, 0.5)},
          "door": {"length": (0.5, 2.6), "height": (1.6, 3.2)}}


def shape_problem(s: Subject) -> str | None:
    lim = SHAPES.get(s.label)
    if lim is None:
        return None
    length, _, h = s.obox.size
    (l0, l1), (h0, h1) = lim["length"], lim["height"]
    if l0 <= length <= l1 and h0 <= h <= h1:
        return None
    return (f"its box ({length:.2f} m long, {h:.2f} m high) is not the shape of a {s.label} "
            f"({l0:g}-{l1:g} m long, {h0:g}-{h1:g} m high): merged with something or seen in part")


def _footprint_overlap(a: Subject, b: Subject) -> float:
    """The volume (m³) the two boxes share (footprints' intersection x their heights' overlap)."""
    from shapely.geometry import Polygon

    dz = min(a.top, b.top) - max(a.bottom, b.bottom)
    if dz <= 0:
        return 0.0
    return float(Polygon(a.obox.footprint()).intersection(Polygon(b.obox.footprint())).area) * dz


def _volume(s: Subject) -> float:
    length, width, height = s.obox.size
    return float(length * width * height)


STRAY_SHARE = 0.5  # a box under this share of its class's smallest length or height is a piece
SMALL_UNITS = ("fire extinguisher", "fire alarm", "exit sign")  # a door seen in part is still a door


def stray_problem(s: Subject, subjects: list[Subject]) -> str | None:
    """Why ``s`` is a stray piece rather than a unit (None when it is not), for the classes of
    ``SHAPES``: a box under half the size of any of its class (a part the codebook split off;
    for the small wall-mounted units only: a door seen in part, its lower half hidden, is a door),
    or one lying mostly inside the box of a larger asset of its class shaped like one (a piece
    or a second detection of that one). A box only somewhat off its class's shape is a unit seen in part or merged:
    ``shape_problem``, judged ``cannot_decide`` by each rule."""
    lim = SHAPES.get(s.label)
    if lim is None:
        return None
    length, _, h = s.obox.size
    if s.label in SMALL_UNITS and (length < STRAY_SHARE * lim["length"][0] or h < STRAY_SHARE * lim["height"][0]):
        return (f"a stray piece: its box ({length:.2f} m long, {h:.2f} m high) is under half the size of any "
                f"{s.label} ({lim['length'][0]:g} m long, {lim['height'][0]:g} m high at least)")
    vol = _volume(s)
    if vol <= 0:  # a flat box (a door panel's coplanar Gaussians) holds no share of another
        return None
    for o in subjects:
        if o.id == s.id or o.label != s.label or o.storey != s.storey or (_volume(o), o.id) <= (vol, s.id) \
                or shape_problem(o) is not None:
            continue  # a merged box (not its class's shape) holds everything near it: no host
        share = _footprint_overlap(s, o) / vol
        if share > 0.5:
            return (f"a stray piece of {o.label} {o.id} (a second detection of it): {share:.0%} of its box lies "
                    f"inside that one's, which is larger")
    return None


@dataclass
class Site:
    storeys: list  # [Storey] (id, elevation, height)
    rooms: list  # [(room id, storey id, polygon [[x, y], ...])]
    subjects: list[Subject]
    grids: dict[str, WalkGrid]
    floor_sigma: float = 0.0  # the floor plane's own uncertainty (register frame floor_rms_m)
    min_confidence: float = 0.0  # subjects below it are unconfirmed detections: no finding rests on them
    walls: WallSamples | None = None  # the splat's vertical surfaces (None: none known)

    def storey(self, sid):
        return next((s for s in self.storeys if s.id == sid), None)

    def grid(self, sid: str | None) -> WalkGrid | None:
        """The walkable grid of storey ``sid`` (None: no such storey, or no storey)."""
        return self.grids.get(sid) if sid is not None else None

    def strays(self, labels=None) -> dict[int, str]:
        """{asset id: why it is a stray piece} of the confirmed subjects (of ``labels``, if given)."""
        if not hasattr(self, "_strays"):
            self._strays = {s.id: p for s in self.subjects if s.confidence >= self.min_confidence
                            and (p := stray_problem(s, self.subjects)) is not None}
        return {k: v for k, v in self._strays.items()
                if labels is None or next(x.label for x in self.subjects if x.id == k) in labels}

    def rooms_at(self, storey: str | None, xy: np.ndarray, within: float = 0.35) -> list[str]:
        from shapely.geometry import MultiPoint, Point, Polygon

        pts = np.atleast_2d(xy)
        geom = Point(*pts[0]) if len(pts) == 1 else MultiPoint([tuple(p) for p in pts])
        out = []
        for rid, sid, poly in self.rooms:
            if sid == storey and len(poly) >= 3 and Polygon(poly).distance(geom) <= within:
                out.append(rid)
        return out


@dataclass
class Item:
    status: str
    assets: list[int]
    rooms: list[str]
    storey: str | None
    measured: dict
    reason: str
    limit: dict = field(default_factory=dict)
    where: list[float] | None = None  # building x, y (, z) of the finding
    polygons: list | None = None  # an area finding's outline(s), building x, y
    cells: np.ndarray | None = field(default=None, repr=False, compare=False)
    """[K, 2] an area finding's grid cells (for the pictures and the ground truth; not in json)."""

    def to_json(self) -> dict:
        d: dict[str, Any] = {"status": self.status, "assets": self.assets, "rooms": self.rooms, "storey": self.storey,
             "measured": self.measured, "limit": self.limit, "reason": self.reason}
        if self.where is not None:
            d["where"] = [round(float(v), 3) for v in self.where]
        if self.polygons is not None:
            d["polygons"] = self.polygons
        return d


@dataclass
class RuleResult:
    rule: Rule
    items: list[Item]
    storeys: list[dict] = field(default_factory=list)  # per storey summaries (travel distance)
    unconfirmed: list[int] = field(default_factory=list)  # subjects under the confidence threshold
    strays: list[int] = field(default_factory=list)  # stray pieces: named once (Site.strays), not judged
    grids: dict = field(default_factory=dict)  # storey -> distance field (for the heat maps; not in json)

    @property
    def status(self) -> str:
        st = {i.status for i in self.items}
        return FAIL if FAIL in st else UNDECIDED if UNDECIDED in st else PASS

    def counts(self) -> dict:
        return {s: sum(1 for i in self.items if i.status == s) for s in STATUSES}


def _r(v, nd=3):
    return None if v is None else round(float(v), nd)


def _applies(rule: Rule, site: Site, res: RuleResult | None = None) -> list[Subject]:
    """The confirmed subjects of the rule; the unconfirmed go to ``res.unconfirmed`` and those
    whose box has no plausible shape get a cannot-decide item in ``res``."""
    out = []
    strays = site.strays(rule.applies_to)
    for s in site.subjects:
        if s.label not in rule.applies_to:
            continue
        if s.confidence < site.min_confidence:
            if res is not None:
                res.unconfirmed.append(s.id)
            continue
        if s.id in strays:
            if res is not None:
                res.strays.append(s.id)
            continue
        problem = shape_problem(s)
        if problem is not None:
            if res is not None:
                res.items.append(Item(UNDECIDED, [s.id], [s.room] if s.room else [], s.storey,
                                      {"size_m": [_r(x) for x in s.obox.size], "confidence": _r(s.confidence)},
                                      problem, {}, list(s.obox.center)))
            continue
        out.append(s)
    return out


# ------------------------------------------------------------------------------------ travel distance
def sources(grid: WalkGrid, s: Subject, reach: float = 0.6) -> np.ndarray:
    """The walkable cells from which one takes the extinguisher off its wall: within ``reach``
    of its footprint; else the nearest walkable cell within 1.5 m."""
    near = box_mask(grid.walkable.shape, grid.lo, grid.cell, s.obox.footprint(), grow=reach) & grid.walkable
    ij = np.argwhere(near)
    if len(ij):  # on the extinguisher's side of its wall: a free line to it (but for its own wall)
        ij = ij[_wall_free(grid, grid.centres(ij), np.asarray(s.obox.center[:2], np.float64), stop=0.25)]
    if len(ij):
        return ij
    w = np.argwhere(grid.walkable)
    if not len(w):
        return w
    d = np.linalg.norm(grid.centres(w) - np.asarray(s.obox.center[:2]), axis=1)
    k = int(np.argmin(d))
    return w[k:k + 1] if d[k] <= 1.5 else np.zeros((0, 2), np.int64)


def _gross_misfit(s: Subject) -> bool:
    """Far from its class's shape (a door-high "extinguisher"): another thing mislabelled, not
    a unit seen badly."""
    lim = SHAPES.get(s.label)
    return lim is not None and (s.obox.size[2] > 1.5 * lim["height"][1] or s.obox.size[0] > 3 * lim["length"][1])


@check_kind("travel_distance", max_travel="length", min_region_area="area")
def travel_distance(rule: Rule, site: Site) -> RuleResult:
    from scipy import ndimage

    limit = rule.value("max_travel")
    min_area = rule.value("min_region_area")
    res = RuleResult(rule, [])
    confirmed = _applies(rule, site, res)
    res.items = []  # an implausible extinguisher is no finding of this rule: it only cannot be relied on
    # coverage rests on confirmed detections only; a confirmed one not shaped like an extinguisher
    # can neither be relied on nor dismissed: what only it covers cannot be decided
    weak = [s for s in site.subjects if s.label in rule.applies_to and s not in confirmed
            and s.confidence >= site.min_confidence and not _gross_misfit(s)]
    for sid, grid in site.grids.items():
        ext = [s for s in confirmed if s.storey == sid]
        src = [ij for s in ext if len(ij := sources(grid, s))]
        none = np.zeros((0, 2), np.int64)
        dist = geodesic(grid.walkable, grid.cell, np.concatenate(src) if src else none)
        weak_here = [s for s in weak if s.storey == sid]
        wsrc = [ij for s in weak_here if len(ij := sources(grid, s))]
        dist_any = (np.minimum(dist, geodesic(grid.walkable, grid.cell, np.concatenate(wsrc))) if wsrc else dist)
        # the distance's own uncertainty: two cells of position, and the 16-neighbour metric's
        # 2.7 % overestimate at worst
        tol = 2 * grid.cell + 0.027 * limit
        walk = grid.walkable
        over = walk & (dist > limit)
        sure = walk & (dist > limit + tol) & (dist_any > limit + tol)
        lab, n = ndimage.label(over, structure=np.ones((3, 3)))
        area_cell = grid.cell_area
        uncovered = float(over.sum() * area_cell)
        walk_area = float(walk.sum() * area_cell)
        regions = []
        for k in range(1, n + 1):
            piece = lab == k
            area = float(piece.sum() * area_cell)
            if area < min_area:
                continue
            ij = np.argwhere(piece)
            xy = grid.centres(ij)
            finite = dist[piece][np.isfinite(dist[piece])]
            dmax = float(finite.max()) if len(finite) else None
            unreachable = float((~np.isfinite(dist[piece])).sum() * area_cell)
            sure_area = float((piece & sure).sum() * area_cell)
            weak_cover = float((piece & (dist_any <= limit)).sum() * area_cell)
            status = FAIL if sure_area >= min_area else UNDECIDED
            c = xy.mean(axis=0)
            if status == UNDECIDED and weak_cover >= 0.5 * area:
                reason = (f"{area:.1f} m² is covered only by extinguisher(s) "
                          f"{', '.join(str(s.id) for s in weak_here)} whose detection is unconfirmed or not "
                          f"extinguisher-shaped")
            elif not ext:
                reason = f"no {', '.join(rule.applies_to)} on storey {sid}: {area:.1f} m² of floor is not covered"
            elif unreachable > 0.5 * area:
                reason = f"{area:.1f} m² of floor cannot be walked to from any extinguisher"
            elif status == FAIL:
                reason = f"{area:.1f} m² of floor lies beyond {limit:.2f} m walking distance of every extinguisher"
            else:
                reason = (f"{area:.1f} m² lies just beyond {limit:.2f} m (within the distance's uncertainty "
                          f"±{tol:.2f} m)")
            item = Item(status, sorted(s.id for s in ext), site.rooms_at(sid, xy[:: max(1, len(xy) // 50)], 0.05),
                        sid, {"area_m2": _r(area, 2), "beyond_limit_for_sure_m2": _r(sure_area, 2),
                              "unreachable_m2": _r(unreachable, 2), "max_distance_m": _r(dmax, 2),
                              "distance_uncertainty_m": _r(tol, 2)},
                        reason, {"max_travel_m": limit}, [float(c[0]), float(c[1])])
            item.cells = ij
            item.polygons = mask_polygons(piece, grid.lo, grid.cell)
            regions.append(item)
        res.items += regions
        res.storeys.append({"storey": sid, "walkable_m2": _r(walk_area, 2), "uncovered_m2": _r(uncovered, 2),
                            "uncovered_share": _r(uncovered / walk_area, 4) if walk_area else None,
                            "extinguishers": len(ext), "serving": len(src),
                            "max_distance_m": _r(float(dist[walk & np.isfinite(dist)].max()), 2)
                            if (walk & np.isfinite(dist)).any() else None})
        res.grids[sid] = dist
    return res


# ------------------------------------------------------------------------------------ mounting height
@check_kind("mounting_height", max_top_light="length", max_top_heavy="length", light_mass_limit="mass",
            min_bottom="length", heavy_if_taller_than="length")
def mounting_height(rule: Rule, site: Site) -> RuleResult:
    res = RuleResult(rule, [])
    light_top, heavy_top = rule.value("max_top_light"), rule.value("max_top_heavy")
    min_bottom, heavy_h = rule.value("min_bottom"), rule.value("heavy_if_taller_than")
    for s in _applies(rule, site, res):
        st = site.storey(s.storey)
        rooms = [s.room] if s.room else []
        if st is None:
            res.items.append(Item(UNDECIDED, [s.id], rooms, None, {},
                                  "the asset is in no storey: no floor to measure from"))
            continue
        h = s.obox.size[2]
        top, bottom = s.top - st.elevation, s.bottom - st.elevation
        su = float(np.hypot(s.top_sigma, site.floor_sigma))
        sb = float(np.hypot(s.bottom_sigma, site.floor_sigma))
        heavy = h > heavy_h
        max_top = heavy_top if heavy else light_top
        measured = {"top_m": _r(top), "top_uncertainty_m": _r(su), "bottom_m": _r(bottom),
                    "bottom_uncertainty_m": _r(sb), "height_m": _r(h),
                    "mass_class": f"> {rule.value('light_mass_limit'):.1f} kg (taller than {heavy_h:.2f} m)" if heavy
                    else f"<= {rule.value('light_mass_limit'):.1f} kg (by its size)"}
        limit = {"max_top_m": max_top, "min_bottom_m": min_bottom}
        where = list(s.obox.center)
        fails, unsure = [], []
        if top - su > max_top:
            fails.append(f"top {top:.2f} ± {su:.2f} m is above {max_top:.2f} m")
        elif top + su > max_top:
            unsure.append(f"top {top:.2f} ± {su:.2f} m straddles {max_top:.2f} m")
        if bottom + sb < min_bottom:
            fails.append(f"bottom {bottom:.2f} ± {sb:.2f} m is below {min_bottom:.2f} m")
        elif bottom - sb < min_bottom:
            unsure.append(f"bottom {bottom:.2f} ± {sb:.2f} m straddles {min_bottom:.2f} m")
        status = FAIL if fails else UNDECIDED if unsure else PASS
        reason = "; ".join(fails or unsure) or (f"top {top:.2f} ± {su:.2f} m <= {max_top:.2f} m and bottom "
                                                f"{bottom:.2f} ± {sb:.2f} m >= {min_bottom:.2f} m")
        res.items.append(Item(status, [s.id], rooms, s.storey, measured, reason, limit, where))
    return res


# ------------------------------------------------------------------------------------ obstruction
def _axes(obox) -> tuple[np.ndarray, np.ndarray]:
    a = np.radians(obox.yaw_deg)
    return np.array([np.cos(a), np.sin(a)]), np.array([-np.sin(a), np.cos(a)])


def facing(grid: WalkGrid | None, s: Subject, depth: float = 0.9, half_width: float = 0.25) -> np.ndarray | None:
    """The unit direction (x, y) the wall-mounted asset faces. Of its box's axes and the
    building's (both ways), the one whose ``depth`` x 2·``half_width`` strip in front of the
    asset is most free floor, when the 0.35 m behind it are mostly solid (its wall); None when
    no direction qualifies (free-standing, in a corner, off the seen floor)."""
    if grid is None:
        return None
    u, v = _axes(s.obox)
    c = np.asarray(s.obox.center[:2])
    cands = [u, -u, v, -v, np.array([1.0, 0]), np.array([-1.0, 0]), np.array([0, 1.0]), np.array([0, -1.0])]
    b = np.linspace(-half_width, half_width, 7)

    def free_share(d, reach=depth):
        a = np.arange(0.1, reach + 1e-9, grid.cell / 2)
        side = np.array([-d[1], d[0]])
        pts = (c + d * a[:, None, None] + side * b[None, :, None]).reshape(-1, 2)
        ij = grid.index(pts)
        ok = grid.inside(ij)
        free = np.zeros(len(pts), bool)
        free[ok] = ~grid.solid[ij[ok, 0], ij[ok, 1]]
        return float(free.mean())

    best, best_share = None, 0.5
    for d in cands:
        share = free_share(d)
        if share > best_share and free_share(-d, 0.35) <= 0.3:  # a wall right behind (a room may follow)
            best, best_share = d, share
    return best


def _footprint_poly(obox):
    from shapely.geometry import Polygon

    return Polygon(obox.footprint())


MIN_POINTS = 5  # Gaussians of another object inside the clear space that make it an obstruction


def _in_zone(o: Subject, zone, z0: float, z1: float, c: np.ndarray, front: np.ndarray, reach: float):
    """(how much of ``o`` is inside the zone polygon between heights z0..z1: points or m²,
    its nearest distance in front of the face)."""
    from shapely import contains_xy

    if o.points is not None:
        p = o.points
        p = p[(p[:, 2] > z0) & (p[:, 2] < z1)]
        if not len(p):
            return 0, None
        inside = contains_xy(zone, p[:, 0], p[:, 1])
        if not inside.any():
            return 0, None
        return int(inside.sum()), float(max(0.0, ((p[inside, :2] - c) @ front).min() - reach))
    if o.top < z0 or o.bottom > z1:
        return 0, None
    fp = _footprint_poly(o.obox)
    inter = fp.intersection(zone)
    if inter.is_empty or inter.area <= 1e-4:
        return 0, None
    pts = np.asarray(inter.exterior.coords) if inter.geom_type == "Polygon" else np.asarray(fp.exterior.coords)
    return float(inter.area), float(max(0.0, ((pts - c) @ front).min() - reach))


WALL_MOUNTED = ("door", "window", "exit sign", "fire alarm", "poster", "whiteboard", "television",
                "fire extinguisher")
FLUSH_M = 0.3  # a wall-mounted asset whose box stays this close to the unit's wall is flush on it


def _flush_beside(o: Subject, c: np.ndarray, front: np.ndarray, back: float) -> bool:
    """A wall-mounted asset (door, window, sign, alarm...) on the unit's own wall: its box never
    reaches further than ``FLUSH_M`` out of the wall plane; it cannot stand in front of it."""
    if o.label not in WALL_MOUNTED:
        return False
    out = (o.obox.footprint() - c) @ front - back  # how far each corner is out of the wall plane
    return bool(out.max() <= FLUSH_M and out.min() >= -0.25)


def _clear_volume(s: Subject, front: np.ndarray, depth: float, tol: float):
    """(zone polygon, inner polygon, unit centre, reach of its front face, back face offset)."""
    from shapely.geometry import Polygon

    c = np.asarray(s.obox.center[:2])
    side = np.array([-front[1], front[0]])
    corners = s.obox.footprint() - c
    reach, back = float((corners @ front).max()), float((corners @ front).min())
    half_w = float(np.abs(corners @ side).max()) + tol

    def rect(a, b, w):
        return Polygon([c + front * a + side * w, c + front * b + side * w,
                        c + front * b - side * w, c + front * a - side * w])

    return rect(reach, reach + depth, half_w), rect(reach + tol, reach + depth - tol, max(half_w - tol, 0.02)), \
        c, reach, back


@check_kind("obstruction", clear_depth="length", clear_height="length", tolerance="length")
def obstruction(rule: Rule, site: Site) -> RuleResult:
    """The clear space in front of a unit: ``clear_depth`` deep from its front face, its width
    plus the tolerance either side, floor to ``clear_height``. An asset obstructs where it is
    inside that space by more than the tolerance (its Gaussians, or its box); flush wall-mounted
    assets beside the unit never do (``_flush_beside``)."""
    from splatscan.checks.front import front_of

    depth, clear_h, tol = rule.value("clear_depth"), rule.value("clear_height"), rule.value("tolerance")
    res = RuleResult(rule, [])
    for s in _applies(rule, site, res):
        st = site.storey(s.storey)
        rooms = [s.room] if s.room else []
        front, how = front_of(s, site.walls, site.grid(s.storey)) if st is not None else (None, {})
        if st is None or front is None:
            reason = ("no floor of its storey to measure from" if st is None else
                      "no wall found behind it, no camera side and no free floor in front: which side is its "
                      "front cannot be told")
            res.items.append(Item(UNDECIDED, [s.id], rooms, s.storey, how, reason, {}, list(s.obox.center)))
            continue
        zone, inner, c, reach, back = _clear_volume(s, front, depth, tol)
        z0, z1 = st.elevation + tol, st.elevation + clear_h
        blockers, marginal, flush = [], [], []
        for o in site.subjects:
            if o.id == s.id or o.storey != s.storey:
                continue
            if _flush_beside(o, c, front, back):
                flush.append(o.id)
                continue
            amount, dist = _in_zone(o, inner, z0, z1, c, front, reach)
            solid = amount >= MIN_POINTS if o.points is not None else amount > 1e-4
            if solid:
                blockers.append((o, amount, dist))
            elif _in_zone(o, zone, st.elevation, st.elevation + clear_h + tol, c, front, reach)[0]:
                marginal.append(o)
        half_w = float(np.abs((s.obox.footprint() - c) @ np.array([-front[1], front[0]])).max())
        measured = {"facing": [_r(front[0]), _r(front[1])], **how,
                    "zone_m": [_r(depth), _r(2 * (half_w + tol))],
                    "blocking": [{"asset": o.id, "label": o.label, "inside": _r(a, 3), "distance_m": _r(d, 2)}
                                 for o, a, d in blockers]}
        if flush:
            measured["flush_beside"] = sorted(flush)
        where = list(s.obox.center)
        limit = {"clear_depth_m": depth, "clear_height_m": clear_h}
        if blockers:
            names = ", ".join(f"{o.label} {o.id} at {d:.2f} m" for o, _, d in blockers)
            res.items.append(Item(FAIL, [s.id] + [o.id for o, _, _ in blockers], rooms, s.storey, measured,
                                  f"{names} within {depth:.2f} m in front of it", limit, where))
        elif marginal:
            measured["touching"] = [o.id for o in marginal]
            res.items.append(Item(UNDECIDED, [s.id] + [o.id for o in marginal], rooms, s.storey, measured,
                                  f"{', '.join(f'{o.label} {o.id}' for o in marginal)} only touches the clear space "
                                  f"(within the {tol:.2f} m tolerance)", limit, where))
        else:
            res.items.append(Item(PASS, [s.id], rooms, s.storey, measured,
                                  f"nothing detected within {depth:.2f} m in front of it", limit, where))
    return res


# ------------------------------------------------------------------------------------ exit signs
@check_kind("exit_sign_at_door", sign_classes="classes", max_above="length", max_beside="length",
            max_off_wall="length", exempt_doors="ids")
def exit_sign_at_door(rule: Rule, site: Site) -> RuleResult:
    classes = rule.value("sign_classes")
    all_signs = [s for s in site.subjects if s.label in classes]
    good = [s for s in all_signs if s.confidence >= site.min_confidence and shape_problem(s) is None]
    weak = [s for s in all_signs if s not in good]
    above, beside, off_wall = rule.value("max_above"), rule.value("max_beside"), rule.value("max_off_wall")
    exempt = set(rule.value("exempt_doors"))
    res = RuleResult(rule, [])
    for d in _applies(rule, site, res):
        if d.id in exempt:
            continue
        rooms = [d.room] if d.room else []
        where = list(d.obox.center)
        limit = {"max_above_m": above, "max_beside_m": beside, "max_off_wall_m": off_wall}
        best = _sign_for(d, good, above, beside, off_wall)
        if best is not None:
            _, s, along, up, how = best
            res.items.append(Item(PASS, [d.id, s.id], rooms, d.storey,
                                  {"sign": s.id, "position": how, "beyond_edge_m": _r(max(along, 0.0)),
                                   "above_top_m": _r(up)}, f"exit sign {s.id} {how} it", limit, where))
            continue
        maybe = _sign_for(d, weak, above, beside, off_wall)
        if maybe is not None:
            s = maybe[1]
            res.items.append(Item(UNDECIDED, [d.id, s.id], rooms, d.storey,
                                  {"sign": s.id, "confidence": _r(s.confidence)},
                                  f"the only sign at it ({s.id}) is an unconfirmed or not sign-shaped detection",
                                  limit, where))
            continue
        # something sign-sized where its sign would be, detected as another class (a detector
        # confusing a sign with an alarm box): its class decides, and it is not certain
        lookalike = [o for o in site.subjects if o.id != d.id and o.label not in classes
                     and o.label not in ("door", "window") and o.confidence >= site.min_confidence
                     and 0.15 <= o.obox.size[0] <= 0.7 and 0.06 <= o.obox.size[2] <= 0.5]
        maybe = _sign_for(d, lookalike, above, beside, off_wall)
        if maybe is not None and maybe[4] == "above":
            o = maybe[1]
            res.items.append(Item(UNDECIDED, [d.id, o.id], rooms, d.storey, {"lookalike": o.id, "label": o.label},
                                  f"no exit sign, but {o.label} {o.id}, sign-sized, is where its sign would be: "
                                  f"its class decides", limit, where))
            continue
        res.items.append(Item(FAIL, [d.id], rooms, d.storey, {"nearest_sign": _nearest(d, good)},
                              "no exit sign above or beside this door", limit, where))
    return res


def _sign_for(d: Subject, signs: list[Subject], above: float, beside: float, off_wall: float):
    u, v = _axes(d.obox)
    c = np.asarray(d.obox.center)
    length = d.obox.size[0]
    best = None
    for s in signs:
        if s.storey != d.storey:
            continue
        p = np.asarray(s.obox.center)
        along = abs(float((p[:2] - c[:2]) @ u)) - length / 2  # beyond the door's edge (<= 0: over it)
        off = abs(float((p[:2] - c[:2]) @ v))
        up = s.bottom - d.top  # the sign's bottom above the door's top
        ok_above = along <= 0.3 and -0.15 <= up <= above
        ok_beside = along <= beside and s.bottom >= d.bottom + 1.2 and up <= above
        if off <= off_wall and (ok_above or ok_beside):
            score = max(along, 0.0) + max(up, 0.0)
            if best is None or score < best[0]:
                best = (score, s, along, up, "above" if ok_above else "beside")
    return best


def _nearest(d: Subject, signs: list[Subject]) -> dict | None:
    same = [s for s in signs if s.storey == d.storey]
    if not same:
        return None
    dist = [float(np.linalg.norm(np.asarray(s.obox.center) - np.asarray(d.obox.center))) for s in same]
    k = int(np.argmin(dist))
    return {"asset": same[k].id, "distance_m": _r(dist[k], 2)}


def _segments_hit_box(p0: np.ndarray, p1: np.ndarray, obox, pad: float = 0.0) -> np.ndarray:
    """[N] whether each segment p0[i] -> p1 (3D) passes through the oriented box (slab test)."""
    c = np.asarray(obox.center, np.float64)
    a = np.radians(obox.yaw_deg)
    rot = np.array([[np.cos(a), np.sin(a), 0], [-np.sin(a), np.cos(a), 0], [0, 0, 1]])
    half = np.asarray(obox.size, np.float64) / 2 + pad
    q0 = (p0 - c) @ rot.T
    q1 = (np.asarray(p1, np.float64) - c) @ rot.T
    d = q1 - q0
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = (-half - q0) / d
        t1 = (half - q0) / d
    lo = np.where(np.isnan(t0), -np.inf, np.minimum(t0, t1))
    hi = np.where(np.isnan(t1), np.inf, np.maximum(t0, t1))
    inside = np.abs(q0) <= half
    lo = np.where(d == 0, np.where(inside, -np.inf, np.inf), lo)
    hi = np.where(d == 0, np.where(inside, np.inf, -np.inf), hi)
    enter = np.maximum(lo.max(axis=1), 0.0)
    leave = np.minimum(hi.min(axis=1), 1.0)
    return enter < leave


def _wall_free(grid: WalkGrid, starts: np.ndarray, end: np.ndarray, stop: float = 0.3) -> np.ndarray:
    """[N] whether the floor-plan line from each start to ``end`` crosses no solid cell (up to
    ``stop`` metres before the end, where the sign's own wall is)."""
    vec = end[None] - starts
    length = np.linalg.norm(vec, axis=1)
    n = int(np.ceil(length.max() / (grid.cell / 2))) + 1 if len(length) else 1
    t = np.linspace(0, 1, n)[None, :]
    frac = np.clip(1 - stop / np.maximum(length, 1e-9), 0, 1)[:, None]
    pts = starts[:, None, :] + vec[:, None, :] * (t * frac)[..., None]
    ij = grid.index(pts.reshape(-1, 2))
    ok = grid.inside(ij)
    solid = np.ones(len(ij), bool)
    solid[ok] = grid.solid[ij[ok, 0], ij[ok, 1]]
    return np.asarray(~solid.reshape(len(starts), n).any(axis=1))


VOXEL_M = 0.1  # the occupancy voxels of the visibility test


def _voxels(points: np.ndarray) -> np.ndarray:
    """Sorted keys of the voxels holding at least two of the points (a lone Gaussian hides nothing)."""
    k = np.floor(points / VOXEL_M).astype(np.int64) + (1 << 20)
    keys = (k[:, 0] << 42) | (k[:, 1] << 21) | k[:, 2]
    u, n = np.unique(keys, return_counts=True)
    return u[n >= 2]


def _keys(points: np.ndarray) -> np.ndarray:
    k = np.floor(points / VOXEL_M).astype(np.int64) + (1 << 20)
    return (k[..., 0] << 42) | (k[..., 1] << 21) | k[..., 2]


@check_kind("exit_sign_visible", view_distance="length", eye_height="length", max_hidden_share="ratio",
            sample_spacing="length")
def exit_sign_visible(rule: Rule, site: Site) -> RuleResult:
    view, eye = rule.value("view_distance"), rule.value("eye_height")
    max_hidden, spacing = rule.value("max_hidden_share"), rule.value("sample_spacing")
    res = RuleResult(rule, [])
    vox = {o.id: _voxels(o.points) for o in site.subjects if o.points is not None and len(o.points)}
    for s in _applies(rule, site, res):
        rooms = [s.room] if s.room else []
        grid = site.grid(s.storey)
        st = site.storey(s.storey)
        where = list(s.obox.center)
        limit = {"max_hidden_share": max_hidden, "view_distance_m": view}
        if grid is None or st is None:
            res.items.append(Item(UNDECIDED, [s.id], rooms, s.storey, {}, "no walkable floor of its storey",
                                  limit, where))
            continue
        step = max(1, int(round(spacing / grid.cell)))
        ij = np.argwhere(grid.walkable)
        ij = ij[(ij[:, 0] % step == 0) & (ij[:, 1] % step == 0)]
        xy = grid.centres(ij)
        target = np.asarray(s.obox.center, np.float64)
        xy = xy[np.linalg.norm(xy - target[:2], axis=1) <= view]
        if len(xy):
            xy = xy[_wall_free(grid, xy, target[:2])]
        if not len(xy):
            res.items.append(Item(UNDECIDED, [s.id], rooms, s.storey, {"points": 0},
                                  f"no walkable point within {view:.1f} m has a wall-free line of sight to it",
                                  limit, where))
            continue
        eyes = np.column_stack([xy, np.full(len(xy), st.elevation + eye)])
        # stop short of the sign: what it is mounted on or hangs from is not in the way
        gap = np.linalg.norm(eyes - target[None], axis=1)
        ends = target[None] + (eyes - target[None]) * np.minimum(1.0, (0.15 + 0.5 * s.obox.size[0]) /
                                                                 np.maximum(gap, 1e-9))[:, None]
        n_t = int(np.ceil(gap.max() / (VOXEL_M / 2))) + 1
        t = np.linspace(0.0, 1.0, n_t)
        line_keys = _keys(eyes[:, None, :] + (ends - eyes)[:, None, :] * t[None, :, None])  # [P, T]
        hidden = np.zeros(len(xy), bool)
        by: dict[int, int] = {}
        for o in site.subjects:
            if o.id == s.id or o.storey != s.storey:
                continue
            if _segments_hit_box(target[None], target[None] + 1e-3, o.obox, 0.1)[0]:
                continue  # touching the sign (its mount, the wall item it sits on) does not hide it
            if o.id in vox:
                if not len(vox[o.id]):
                    continue
                hit = np.isin(line_keys, vox[o.id]).any(axis=1)
            elif o.points is None:
                hit = _segments_hit_box(eyes, ends, o.obox)
            else:
                continue
            if hit.any():
                by[o.id] = int(hit.sum())
                hidden |= hit
        share = float(hidden.mean())
        measured = {"points": int(len(xy)), "hidden_share": _r(share, 3),
                    "hidden_by": [{"asset": k, "points": v} for k, v in sorted(by.items(), key=lambda kv: -kv[1])]}
        if share > max_hidden:
            res.items.append(Item(FAIL, [s.id] + sorted(by, key=lambda k: -by[k])[:5], rooms, s.storey, measured,
                                  f"hidden from {share:.0%} of the walking area that faces it", limit, where))
        else:
            res.items.append(Item(PASS, [s.id], rooms, s.storey, measured,
                                  f"visible from {1 - share:.0%} of the walking area that faces it", limit, where))
    return res


def evaluate_rules(rules, site: Site) -> list[RuleResult]:
    """Each rule's result: the function of its check kind (``splatscan.checks.kinds``) on the site."""
    known = kinds()
    return [known[r.check].function(r, site) for r in rules]
