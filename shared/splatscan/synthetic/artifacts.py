"""Artifacts a trained 3DGS leaves, added to clean synthetic Gaussians.

Our generator lays every surface Gaussian on its surface. A 3DGS optimised from a drone's
frames does not (see docs/artifacts.md for the sources behind each kind and its rate):

- **near-camera floaters**: small semi-transparent Gaussians 0.2-1.6 m in front of the camera
  path, part of them in front of bright or low-texture surfaces, where the photometric loss
  has little to hold on to;
- **haze**: large faint blobs in the open space between cameras and surfaces;
- **doubled / thickened surfaces**: a second, half-opaque layer a few centimetres off a
  surface, and centres spread along the normal;
- **oversized flat blobs** on textureless walls (few large Gaussians instead of many small);
- **low-opacity fringes** around edges, where colour changes sharply;
- **a coarse surface**: an optimiser that stops densifying covers a surface with a fraction of
  the Gaussians, each grown along the surface to cover what the dropped ones did.

Everything is computed from the Gaussians and the camera centres only, so an existing scan
(``bench/robustness.py --artifacts``) gets exactly what ``splatscan synth --artifacts`` gives.
The 2D side (images, masks, ground truth) is untouched: these artifacts are what a trained
splat gets wrong, not what the camera saw.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from splatscan.errors import InputError
from splatscan.scene import GaussianScene

SURFACE_OPACITY = 0.5  # Gaussians at least this opaque are "surface" ones the artifacts derive from


FLOATER_PLACEMENTS = ("volume", "distance", "lens")


@dataclass(frozen=True)
class ArtifactSpec:
    """Rates of each artifact; counts are fractions of the surface Gaussians. The ranges
    (low, high) are drawn uniformly; sizes are a blob's visible extent (2 sigma) in metres."""

    name: str
    floaters: float = 0.0  # near-camera floaters, 0.2-1.6 m from a camera
    glare_share: float = 0.4  # share of the floaters put in front of bright / low-texture surfaces
    # where along its ray a floater sits: "volume" uniform in the volume around the camera,
    # "distance" uniform in distance, "lens" log-uniform in distance (crowding the lens)
    floater_placement: str = "volume"
    floater_opacity: tuple[float, float] = (0.05, 0.6)
    floater_size: tuple[float, float] = (0.01, 0.08)
    haze: float = 0.0  # faint large blobs in the open space between cameras and surfaces
    haze_opacity: tuple[float, float] = (0.01, 0.05)
    haze_size: tuple[float, float] = (0.15, 0.6)
    doubled: float = 0.0  # share of surface Gaussians copied off the surface
    doubled_offset: tuple[float, float] = (0.02, 0.04)  # metres, either side
    doubled_opacity: float = 0.5  # the copy's opacity, times its source's
    thickness: float = 0.0  # std (m) of the centres' spread along the surface normal
    oversized: float = 0.0  # share of low-texture surface Gaussians stretched 3-6x, opacity x0.6
    fringe: float = 0.0  # share of edge Gaussians given a faint copy 1-3 cm off the edge
    coarsen: float = 1.0  # share of the Gaussians kept, the surface ones grown along it by 1/sqrt(share)
    coarse_scale: float = 1.0  # the kept ones grown that much more (an optimiser's blobs overlap)

    def __post_init__(self) -> None:
        if self.floater_placement not in FLOATER_PLACEMENTS:
            raise InputError(f"artifacts {self.name!r}: floater_placement {self.floater_placement!r} is not one of "
                             f"{', '.join(FLOATER_PLACEMENTS)}")
        for key in ("floater_opacity", "floater_size", "haze_opacity", "haze_size", "doubled_offset"):
            lo, hi = getattr(self, key)
            if not 0 <= lo <= hi:
                raise InputError(f"artifacts {self.name!r}: {key} ({lo}, {hi}) must satisfy 0 <= low <= high")
        if not 0 < self.coarsen <= 1 or self.coarse_scale <= 0:
            raise InputError(f"artifacts {self.name!r}: coarsen must lie in (0, 1] and coarse_scale be > 0, got "
                             f"{self.coarsen}, {self.coarse_scale}")
        for key in ("floaters", "haze", "doubled", "oversized", "fringe", "thickness"):
            if getattr(self, key) < 0:
                raise InputError(f"artifacts {self.name!r}: {key} must be >= 0, got {getattr(self, key)}")
        if not 0 < self.floater_opacity[1] < 1 or not 0 < self.doubled_opacity <= 1:
            raise InputError(f"artifacts {self.name!r}: opacities must lie in (0, 1)")

    def to_dict(self) -> dict:
        return asdict(self)


LEVELS: dict[str, ArtifactSpec] = {
    "none": ArtifactSpec("none"),
    # the realistic default for benchmarks: what a converged 3DGS of an indoor flight holds
    "trained": ArtifactSpec("trained", floaters=0.03, haze=0.002, doubled=0.10, thickness=0.005,
                            oversized=0.02, fringe=0.03),
    # refitted to a splat the project's trainer made (corridor medium s0, 107k Gaussians, 31.5 dB;
    # bench/fit_artifacts.py, docs/artifacts.md): a coarse surface under a thick shell, no lens floaters
    "fitted": ArtifactSpec("fitted", floater_placement="distance", doubled=0.26, doubled_offset=(0.02, 0.18),
                           doubled_opacity=0.6, thickness=0.03, coarsen=0.175, coarse_scale=1.7),
    # a stress level: an under-trained or badly lit capture
    "heavy": ArtifactSpec("heavy", floaters=0.08, haze=0.02, doubled=0.15, thickness=0.01,
                          oversized=0.05, fringe=0.06),
}


def artifact_spec(level: str) -> ArtifactSpec:
    if level not in LEVELS:
        raise InputError(f"--artifacts {level!r}: choose one of {', '.join(LEVELS)}")
    return LEVELS[level]


class _Surface:
    """What every artifact derives from: the surface Gaussians, their normals, texture and
    brightness, and a tree over them for the camera rays."""

    def __init__(self, gs: GaussianScene, camera_centres: np.ndarray) -> None:
        self.gs = gs
        self.index = np.flatnonzero(gs.opacities >= SURFACE_OPACITY)
        if self.index.size < 16:
            raise InputError(f"only {self.index.size} Gaussians are at least {SURFACE_OPACITY} opaque: "
                             f"artifacts derive from a scene's surfaces and this one has too few")
        self.centres = np.asarray(camera_centres, np.float64).reshape(-1, 3)
        self.means = gs.means.astype(np.float64)
        self.normals = _normals(gs)
        self.texture, self.brightness = _local_texture(gs, self.index)
        self.n = self.index.size
        self._tree: cKDTree | None = None

    @property
    def tree(self) -> cKDTree:
        if self._tree is None:
            self._tree = cKDTree(self.means[self.index])
        return self._tree


def add_artifacts(gs: GaussianScene, camera_centres: np.ndarray, spec: ArtifactSpec, rng: np.random.Generator,
                  objects: np.ndarray | None = None) -> tuple[GaussianScene, np.ndarray | None, dict]:
    """``gs`` with the artifacts of ``spec`` added (and its surface thickened in place).

    camera_centres: [C, 3]; objects: optional [N] int32 object id per Gaussian (-1 none),
    thinned with the splat when ``spec.coarsen`` < 1 and extended for the added Gaussians (a
    doubled copy or an oversized blob keeps its source's id; floaters, haze and fringes get -1).
    Returns (scene, objects, counts of what was added).
    """
    counts = {"floaters": 0, "haze": 0, "doubled": 0, "oversized": 0, "fringe": 0}
    if spec.name == "none" or len(gs) == 0:
        return gs, objects, counts
    objects = None if objects is None else np.asarray(objects, np.int32)
    if spec.coarsen < 1 or spec.coarse_scale != 1:
        gs, objects, counts["coarsened_away"] = _coarsened(gs, objects, spec.coarsen, spec.coarse_scale, rng)
    surf = _Surface(gs, camera_centres)
    base = _reshaped_surface(surf, spec, rng, counts)
    parts: list[tuple[GaussianScene, np.ndarray]] = []
    for make in (_doubled_layer, _edge_fringes, _floaters, _haze):
        part = make(surf, base, spec, rng, counts)
        if part is not None:
            parts.append(part)
    out = base
    out_obj = objects
    for extra, source in parts:
        out = out.concatenated(extra)
        if out_obj is not None and objects is not None:  # out_obj is None exactly when objects is
            ids = np.where(source >= 0, objects[np.maximum(source, 0)], -1) if source.size else source
            out_obj = np.concatenate([out_obj, ids.astype(np.int32)])
    return out, out_obj, counts


def _coarsened(gs: GaussianScene, objects: np.ndarray | None, share: float, scale: float,
               rng: np.random.Generator) -> tuple[GaussianScene, np.ndarray | None, int]:
    """A random ``share`` of the Gaussians (so the faint ones keep their share of the splat), the
    surface ones grown by ``scale``/sqrt(share) along their two longer axes so that the surface
    stays covered."""
    surface = gs.opacities >= SURFACE_OPACITY
    keep = rng.random(len(gs)) < share
    grown = gs.log_scales.copy()
    axis = np.argmin(gs.log_scales, axis=1)
    grow = np.full(grown.shape, np.log(scale) - 0.5 * np.log(share), np.float32)
    grow[np.arange(len(gs)), axis] = 0.0
    grown[surface] += grow[surface]
    out = GaussianScene(gs.means, gs.quats, grown, gs.opacity_logits, gs.sh, extra=dict(gs.extra)).subset(
        np.flatnonzero(keep))
    return out, None if objects is None else objects[keep], int((~keep).sum())


def _reshaped_surface(surf: _Surface, spec: ArtifactSpec, rng: np.random.Generator, counts: dict) -> GaussianScene:
    """The splat itself, its surface thickened and its plain walls' Gaussians oversized."""
    gs, surface = surf.gs, surf.index
    base_means = surf.means.copy()
    log_scales = gs.log_scales.copy()
    logits = gs.opacity_logits.copy()
    if spec.thickness > 0:
        base_means[surface] += surf.normals[surface] * rng.normal(0.0, spec.thickness, (surf.n, 1))
    flat_walls = surface[surf.texture <= np.quantile(surf.texture, 0.3)]
    if spec.oversized > 0 and flat_walls.size:
        pick = rng.choice(flat_walls, size=min(flat_walls.size, int(round(spec.oversized * surf.n))), replace=False)
        axis = np.argmin(gs.log_scales[pick], axis=1)
        grow = np.log(rng.uniform(3.0, 6.0, (pick.size, 1))).astype(np.float32) * np.ones((1, 3), np.float32)
        grow[np.arange(pick.size), axis] = 0.0  # stretched along the surface, not off it
        log_scales[pick] += grow
        logits[pick] = _logit(gs.opacities[pick] * 0.6)
        counts["oversized"] = int(pick.size)
    return GaussianScene(base_means, gs.quats, log_scales, logits, gs.sh, extra=dict(gs.extra))


def _doubled_layer(surf: _Surface, base: GaussianScene, spec: ArtifactSpec, rng: np.random.Generator,
                   counts: dict) -> tuple[GaussianScene, np.ndarray] | None:
    if spec.doubled <= 0:
        return None
    pick = rng.choice(surf.index, size=int(round(spec.doubled * surf.n)), replace=False)
    offset = rng.uniform(*spec.doubled_offset, (pick.size, 1)) * rng.choice([-1.0, 1.0], (pick.size, 1))
    copy = base.subset(pick)
    copy.means = (copy.means + surf.normals[pick] * offset).astype(np.float32)
    copy.opacity_logits = _logit(surf.gs.opacities[pick] * spec.doubled_opacity)
    counts["doubled"] = int(pick.size)
    return copy, pick


def _edge_fringes(surf: _Surface, base: GaussianScene, spec: ArtifactSpec, rng: np.random.Generator,
                  counts: dict) -> tuple[GaussianScene, np.ndarray] | None:
    edges = surf.index[surf.texture >= np.quantile(surf.texture, 0.9)]
    if spec.fringe <= 0 or not edges.size:
        return None
    pick = rng.choice(edges, size=min(edges.size, int(round(spec.fringe * surf.n))), replace=False)
    rot = Rotation.from_quat(surf.gs.rotations[pick][:, [1, 2, 3, 0]]).as_matrix()
    tangent = rot[:, :, 0] * rng.normal(size=(pick.size, 1)) + rot[:, :, 1] * rng.normal(size=(pick.size, 1))
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-9)
    copy = base.subset(pick)
    copy.means = (copy.means + tangent * rng.uniform(0.01, 0.03, (pick.size, 1))).astype(np.float32)
    copy.opacity_logits = _logit(rng.uniform(0.05, 0.2, pick.size))
    counts["fringe"] = int(pick.size)
    return copy, np.full(pick.size, -1)


def floater_distances(placement: str, count: int, rng: np.random.Generator, near: float = 0.2,
                      far: float = 1.6) -> np.ndarray:
    """Distances from the camera of ``count`` floaters between ``near`` and ``far`` metres."""
    if placement == "volume":  # uniform in the volume around the camera
        return np.cbrt(rng.uniform(near ** 3, far ** 3, count))
    if placement == "distance":
        return rng.uniform(near, far, count)
    return near * (far / near) ** rng.uniform(0.0, 1.0, count)  # "lens": log-uniform, crowding the lens


def _floaters(surf: _Surface, base: GaussianScene, spec: ArtifactSpec, rng: np.random.Generator,
              counts: dict) -> tuple[GaussianScene, np.ndarray] | None:
    n_float = int(round(spec.floaters * surf.n))
    if not n_float:
        return None
    gs, surface = surf.gs, surf.index
    n_glare = int(round(spec.glare_share * n_float))
    glare = np.zeros(len(gs), bool)
    glare[surface[(surf.brightness >= np.quantile(surf.brightness, 0.7))
                  | (surf.texture <= np.quantile(surf.texture, 0.2))]] = True
    origin, direction, hit_dist, hit = _camera_rays(surf.centres, surf.tree, surface, n_float, rng,
                                                    prefer=glare, n_prefer=n_glare)
    # the default, uniform in the volume: a fog at the lens would spoil every training view,
    # which an optimiser converging to a good PSNR does not leave (docs/artifacts.md)
    dist = np.minimum(floater_distances(spec.floater_placement, n_float, rng), 0.9 * hit_dist)
    pts = origin + direction * dist[:, None]
    on_glare = glare[hit]  # floaters before bright walls carry that wall's colour (glare)
    cols = np.where(on_glare[:, None], gs.base_colors[hit] * rng.uniform(0.9, 1.2, (n_float, 1)),
                    rng.uniform(0.3, 0.95, (n_float, 1)) * np.ones((1, 3)))
    counts["floaters"] = n_float
    return (_isotropic(pts, rng.uniform(*spec.floater_size, n_float) / 2, rng.uniform(*spec.floater_opacity, n_float),
                       np.clip(cols, 0, 1), gs.sh_degree), np.full(n_float, -1))


def _haze(surf: _Surface, base: GaussianScene, spec: ArtifactSpec, rng: np.random.Generator,
          counts: dict) -> tuple[GaussianScene, np.ndarray] | None:
    n_haze = int(round(spec.haze * surf.n))
    if not n_haze:
        return None
    origin, direction, hit_dist, _ = _camera_rays(surf.centres, surf.tree, surf.index, n_haze, rng)
    pts = origin + direction * (hit_dist * rng.uniform(0.15, 0.85, n_haze))[:, None]
    counts["haze"] = n_haze
    return (_isotropic(pts, rng.uniform(*spec.haze_size, n_haze) / 2, rng.uniform(*spec.haze_opacity, n_haze),
                       rng.uniform(0.5, 0.9, (n_haze, 1)) * np.ones((1, 3)), surf.gs.sh_degree),
            np.full(n_haze, -1))


def _logit(alpha: np.ndarray) -> np.ndarray:
    a = np.clip(np.asarray(alpha, np.float64), 1e-4, 1 - 1e-4)
    return np.log(a / (1 - a)).astype(np.float32)


def _normals(gs: GaussianScene) -> np.ndarray:
    """[N, 3] each Gaussian's shortest axis in world coordinates (the normal of a flat disc)."""
    rot = Rotation.from_quat(gs.rotations[:, [1, 2, 3, 0]]).as_matrix()
    axis = np.argmin(gs.log_scales, axis=1)
    return rot[np.arange(len(gs)), :, axis]


def _local_texture(gs: GaussianScene, surface: np.ndarray, k: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """Per surface Gaussian: the colour spread of its k nearest surface neighbours (low on a
    plain wall, high on an edge) and its brightness."""
    pts = gs.means[surface]
    cols = gs.base_colors[surface]
    _, nn = cKDTree(pts).query(pts, k=min(k, len(pts)), workers=-1)
    texture = cols[nn].std(axis=1).mean(axis=1)
    return texture, cols.mean(axis=1)


def _camera_rays(centres, tree: cKDTree, surface: np.ndarray, count: int, rng: np.random.Generator, *,
                 prefer: np.ndarray | None = None, n_prefer: int = 0, max_dist: float = 8.0):
    """``count`` rays from random camera centres in random directions that hit a surface
    Gaussian within ``max_dist``, the first ``n_prefer`` of them hitting one where ``prefer``
    is set (as far as such hits come in a few rounds). Returns (origin [M, 3], direction
    [M, 3], hit distance [M], index of the Gaussian hit [M])."""
    got: list[tuple] = []
    need = {"prefer": n_prefer, "any": count - n_prefer}
    for round_ in range(16):
        if round_ == 8 and need["prefer"] > 0:  # few preferred surfaces in sight: any will do
            need = {"prefer": 0, "any": need["any"] + need["prefer"]}
        if need["prefer"] <= 0 and need["any"] <= 0:
            break
        m = 4 * need["prefer"] + 2 * need["any"] + 16
        origin = centres[rng.integers(len(centres), size=m)]
        direction = rng.normal(size=(m, 3))
        direction /= np.linalg.norm(direction, axis=1, keepdims=True)
        dist, row = _sphere_trace(origin, direction, tree, max_dist)
        ok = np.isfinite(dist) & (dist > 0.25)
        hit = np.where(ok, surface[row], -1)
        preferred = ok & prefer[np.maximum(hit, 0)] if prefer is not None else np.zeros(m, bool)
        for key, sel in (("prefer", preferred), ("any", ok & ~preferred if need["prefer"] > 0 else ok)):
            idx = np.flatnonzero(sel)[: max(need[key], 0)]
            if idx.size:
                got.append((origin[idx], direction[idx], dist[idx], hit[idx], key))
                need[key] -= idx.size
    order = sorted(got, key=lambda g: g[4] != "prefer")
    cat = [np.concatenate([g[i] for g in order])[:count] for i in range(4)]
    if cat[0].shape[0] < count:
        raise InputError(f"could not place {count} artifacts: too few camera rays meet a surface within "
                         f"{max_dist} m (is the scene empty around its cameras?)")
    return tuple(cat)


def _sphere_trace(origin, direction, tree: cKDTree, max_dist: float, hit_radius: float = 0.03):
    """Distance along each ray to the first point within ``hit_radius`` of a surface Gaussian
    (inf when none within ``max_dist``), and that Gaussian's row in the tree."""
    t = np.zeros(len(origin))
    dist = np.full(len(origin), np.inf)
    hit = np.zeros(len(origin), np.int64)
    active = np.arange(len(origin))
    for _ in range(200):
        if active.size == 0:
            break
        d, i = tree.query(origin[active] + direction[active] * t[active, None], workers=-1)
        done = d <= hit_radius
        dist[active[done]] = t[active[done]]
        hit[active[done]] = i[done]
        t[active] += np.maximum(d - hit_radius * 0.5, 0.01)
        active = active[~done & (t[active] < max_dist)]
    return dist, hit


def _isotropic(pts, sigma, opacity, colors, sh_degree) -> GaussianScene:
    """Round Gaussians of scale ``sigma`` (a blob's visible size is about 2 sigma across)."""
    n = len(pts)
    return GaussianScene.from_activated(pts, np.repeat(np.asarray(sigma)[:, None], 3, axis=1),
                                        np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)), opacity, colors, sh_degree=sh_degree)


FURNITURE_TOPS = ("desk", "table", "bench", "cupboard", "file cabinet")


def floor_mostly_hidden(scene, gaussians: GaussianScene, g_obj: np.ndarray, keep: float = 0.1,
                        seed: int = 0) -> GaussianScene:
    """What a trained splat of a working office holds of its floor: nothing under the furniture,
    and of the floor between it only a ``keep`` share (seen at grazing angles), so that the desk
    tops outnumber it. ``g_obj``: each Gaussian's object id, -1 for structure."""
    m = gaussians.means
    floor = (g_obj == -1) & (np.abs(m[:, 2]) < 0.01)
    under = np.zeros(len(m), bool)
    for o in scene.objects:
        if o.label in FURNITURE_TOPS:
            p = scene.caster.prims[o.prims]
            lo, hi = p[:, 1:4].min(axis=0), p[:, 4:7].max(axis=0)
            under |= (m[:, 0] > lo[0]) & (m[:, 0] < hi[0]) & (m[:, 1] > lo[1]) & (m[:, 1] < hi[1])
    thin = np.random.default_rng(seed).random(len(m)) > keep
    return gaussians.subset(~(floor & (under | thin)))
