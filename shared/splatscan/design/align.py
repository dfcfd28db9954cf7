"""The design's frame against the register's building frame.

Vertically, the design's storey elevations are shifted onto the register's (the shift that
puts most design storeys nearest a register storey; the residual is the largest remaining
gap). Horizontally, a rigid 2D transform (rotation and translation; both frames are metres) is
fitted robustly to the positions of elements and assets of the same class: hypotheses from two
same-class pairs whose distances agree, scored by how many design elements then have an asset
of their class within ``align_inlier_m``, the best refined by robust (Cauchy-weighted) least
squares on its pairs.
The fit is *trusted* only with enough agreeing pairs, a small residual, a register in metres
and no second, different transform that explains about as many pairs (a symmetric building);
otherwise the check says so and compares nothing."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from splatscan.design.params import DesignParams

MAX_HYPOTHESES = 4000
Z_TOLERANCE_M = 0.6
AMBIGUOUS_SHARE = 0.85  # a different transform with this share of the best's pairs: ambiguous
REFINE_ROUNDS = 10
REFINE_MIN_SCALE_M = 0.02  # centres of assets agree with the design to a few cm at best
CAUCHY_C = 2.385


@dataclass
class Alignment:
    building_from_design: np.ndarray  # 4x4
    status: str  # trusted | untrusted | given
    pairs: int = 0
    candidates: int = 0
    rms_m: float | None = None
    storey_residual_m: float | None = None
    rotation_deg: float = 0.0
    reasons: list[str] = field(default_factory=list)

    def to_building(self, points: np.ndarray) -> np.ndarray:
        m = self.building_from_design
        return np.asarray(points, np.float64) @ m[:3, :3].T + m[:3, 3]

    @property
    def trusted(self) -> bool:
        return self.status in ("trusted", "given")

    def to_json(self) -> dict:
        return {"status": self.status, "building_from_design": np.round(self.building_from_design, 6).tolist(),
                "rotation_deg": round(self.rotation_deg, 3), "pairs": self.pairs, "candidate_pairs": self.candidates,
                "rms_m": None if self.rms_m is None else round(self.rms_m, 4),
                "storey_residual_m": None if self.storey_residual_m is None else round(self.storey_residual_m, 4),
                "reasons": self.reasons}


def storey_shift(design_z: list[float], register_z: list[float]) -> tuple[float, float | None]:
    """(dz, residual): the shift of the design's storey elevations onto the register's."""
    if not design_z or not register_z:
        return 0.0, None
    best: tuple[tuple[int, float], float, float] | None = None
    for d in design_z:
        for r in register_z:
            dz = r - d
            gaps = sorted(min(abs(z + dz - q) for q in register_z) for z in design_z)
            gaps = gaps[:min(len(design_z), len(register_z))]
            key = (sum(g < 0.3 for g in gaps), -sum(gaps))
            if best is None or key > best[0]:
                best = (key, dz, max(gaps))
    assert best is not None  # both lists hold an elevation
    return float(best[1]), float(best[2])


def _rigid_2d(src: np.ndarray, dst: np.ndarray, weights: np.ndarray | None = None) -> tuple[float, np.ndarray]:
    """(Weighted) least-squares rotation angle and translation taking src [N, 2] onto dst [N, 2]."""
    w = np.full(len(src), 1.0 / len(src)) if weights is None else np.asarray(weights, float) / np.sum(weights)
    cs, cd = w @ src, w @ dst
    a, b = src - cs, dst - cd
    angle = np.arctan2(w @ (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]), w @ (a * b).sum(1))
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    return float(angle), cd - rot @ cs


def _apply(angle: float, t: np.ndarray, xy: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return xy @ np.array([[c, s], [-s, c]]) + t


def _pairs(angle, t, d_xy, a_xy, allowed, tol) -> list[tuple[int, int, float]]:
    """One-to-one nearest same-class pairs within ``tol`` after the transform."""
    dist = np.linalg.norm(_apply(angle, t, d_xy)[:, None, :] - a_xy[None], axis=2)
    dist = np.where(allowed, dist, np.inf)
    out: list[tuple[int, int, float]] = []
    used_a = set()
    for i, j in sorted(np.argwhere(dist < tol).tolist(), key=lambda p: dist[p[0], p[1]]):
        if all(i != k for k, _, _ in out) and j not in used_a:
            out.append((i, j, float(dist[i, j])))
            used_a.add(j)
    return out


def _score(angle, t, d_xy, a_xy, allowed, tol) -> int:
    dist = np.linalg.norm(_apply(angle, t, d_xy)[:, None, :] - a_xy[None], axis=2)
    return int(((dist < tol) & allowed).any(1).sum())


def _hypotheses(d_xy, a_xy, allowed, rng):
    cand = np.argwhere(allowed)
    if len(cand) < 2:
        return
    for _ in range(MAX_HYPOTHESES):
        (i1, j1), (i2, j2) = cand[rng.choice(len(cand), 2, replace=False)]
        if i1 == i2 or j1 == j2:
            continue
        dd, da = d_xy[i2] - d_xy[i1], a_xy[j2] - a_xy[j1]
        if np.linalg.norm(dd) < 1.0 or abs(np.linalg.norm(dd) - np.linalg.norm(da)) > 0.3:
            continue
        yield _rigid_2d(np.stack([d_xy[i1], d_xy[i2]]), np.stack([a_xy[j1], a_xy[j2]]))


def _distinct(h1, h2, centroid) -> bool:
    (a1, t1), (a2, t2) = h1, h2
    turn = abs((np.degrees(a1 - a2) + 180) % 360 - 180)
    shift = np.linalg.norm(_apply(a1, t1, centroid[None])[0] - _apply(a2, t2, centroid[None])[0])
    return bool(turn > 15 or shift > 1.0)


def _refine(angle, t, d_xy, a_xy, allowed, tol: float) -> tuple[float, np.ndarray]:
    """The hypothesis refined on its one-to-one pairs within ``tol``, re-paired each round, by
    least squares that weighs a pair down as its residual grows past the pairs' typical one
    (Cauchy weights, scale 1.4826 x the median residual, at least ``REFINE_MIN_SCALE_M``): a
    large asset the detector saw in part, or a pair of neighbours swapped, sits 0.2-0.5 m off
    and would turn a long building by a degree or two (office small seed 1: 1.7 degrees, 0.38 m
    at the far end; robust: 0.003 m)."""
    for _ in range(REFINE_ROUNDS):
        pairs = _pairs(angle, t, d_xy, a_xy, allowed, tol)
        if len(pairs) < 2:
            break
        r = np.array([d for _, _, d in pairs])
        scale = max(REFINE_MIN_SCALE_M, 1.4826 * float(np.median(r)))
        weights = 1.0 / (1.0 + (r / (CAUCHY_C * scale)) ** 2)
        angle, t = _rigid_2d(d_xy[[i for i, _, _ in pairs]], a_xy[[j for _, j, _ in pairs]], weights)
    return angle, t


def fit_2d(d_xy, d_cls, d_z, a_xy, a_cls, a_z, tol: float):
    """(angle, t, pairs, candidates, runner_up_score, best_score) of the robust fit, or None."""
    allowed = (np.asarray(d_cls)[:, None] == np.asarray(a_cls)[None]) & \
              (np.abs(np.asarray(d_z)[:, None] - np.asarray(a_z)[None]) < Z_TOLERANCE_M)
    scored = []
    for angle, t in _hypotheses(d_xy, a_xy, allowed, np.random.default_rng(0)):
        scored.append((_score(angle, t, d_xy, a_xy, allowed, tol), angle, t))
    if not scored:
        return None
    scored.sort(key=lambda s: -s[0])
    best_score, angle, t = scored[0]
    angle, t = _refine(angle, t, d_xy, a_xy, allowed, tol)
    pairs = _pairs(angle, t, d_xy, a_xy, allowed, tol)
    centroid = d_xy.mean(0)
    runner_up = next((s for s, a2, t2 in scored[1:] if _distinct((angle, t), (a2, t2), centroid)), 0)
    return angle, t, pairs, int(allowed.sum()), runner_up, best_score


def _matrix(angle: float, t: np.ndarray, dz: float) -> np.ndarray:
    m = np.eye(4)
    c, s = np.cos(angle), np.sin(angle)
    m[:2, :2] = [[c, -s], [s, c]]
    m[:2, 3] = t
    m[2, 3] = dz
    return m


def align(design, register, params: DesignParams) -> Alignment:
    """The transform from the design's frame to ``register``'s building frame, with its evidence."""
    d_z = [s.elevation for s in design.storeys]
    r_z = [s.elevation for s in register.storeys]
    if params.frame == "building":
        out = Alignment(np.eye(4), "given",
                        reasons=["the design is taken to be in the building frame (--frame building)"])
        out.storey_residual_m = storey_shift(d_z, r_z)[1] if d_z and r_z else None
        return out
    dz, storey_residual = storey_shift(d_z, r_z)
    els, assets = design.elements, register.assets
    reasons = []
    if register.frame.scale_source == "sfm":
        reasons.append("the register is in the reconstruction's arbitrary units (scale_source 'sfm'): rerun "
                       "`splatscan register` with --reference or --capture-height")
    fit = None
    if els and assets:
        fit = fit_2d(np.array([e.center[:2] for e in els]), [e.scan_class for e in els],
                     [e.center[2] + dz for e in els], np.array([a.center[:2] for a in assets]),
                     [a.label for a in assets], [a.center[2] for a in assets], params.align_inlier_m)
    if fit is None:
        return Alignment(_matrix(0.0, np.zeros(2), dz), "untrusted", storey_residual_m=storey_residual,
                         reasons=reasons + ["no two design elements and assets of the same class to fit the frames"])
    angle, t, pairs, candidates, runner_up, best = fit
    rms = float(np.sqrt(np.mean([d * d for _, _, d in pairs]))) if pairs else None
    need = max(params.align_min_pairs, int(np.ceil(params.align_min_share * min(len(els), len(assets)))))
    if len(pairs) < need:
        reasons.append(f"only {len(pairs)} same-class pairs agree on the fit (needs {need})")
    if rms is not None and rms > params.align_max_rms_m:
        reasons.append(f"the pairs' RMS residual is {rms:.2f} m (at most {params.align_max_rms_m} m)")
    if best and runner_up >= AMBIGUOUS_SHARE * best and best - runner_up < 3:
        reasons.append(f"a different transform explains {runner_up} pairs against the best's {best} "
                       "(a symmetric layout): the frames cannot be told apart")
    if storey_residual is not None and storey_residual > 0.3:
        reasons.append(f"the storey elevations differ by up to {storey_residual:.2f} m after the shift")
    return Alignment(_matrix(angle, t, dz), "untrusted" if reasons else "trusted", len(pairs), candidates, rms,
                     storey_residual, float(np.degrees(angle)), reasons)
