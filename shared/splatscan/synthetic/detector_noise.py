"""A simulated open-vocabulary 2D detector + segmenter: true instance masks in, noisy masks out.

It stands in for OWLv2 + SAM on synthetic scans, with failure modes of a chosen strength
(``NOISE_LEVELS``: clean, paper, harsh). Every random draw comes from a generator seeded by
(seed, view name), so a view's masks are the same whenever and wherever they are made.

Failure modes (each a field of ``NoiseConfig``):

- **Misses rising with distance and occlusion.** An instance is detected with probability
  ``recall * 1 / (1 + (d / miss_distance)^2) * (1 - occlusion_miss * occ) * a / (a + small_area)``
  where d is its median depth (m), occ the share of its outline that borders a nearer surface
  or the image edge, and a its visible area as a fraction of the image.
- **Label confusions between similar classes.** With probability ``confusion`` the label is
  replaced by one of its look-alikes (``CONFUSABLE``: door / window / cupboard, desk / table,
  monitor / television / laptop, ...); with ``random_label`` by any class of the scan.
- **Per-view ids.** Ids are a random permutation of 1..n in each view, unrelated across views.
- **Boundary erosion / dilation and jitter.** The signed distance to the true outline is
  offset by a per-mask shift (N(0, ``boundary_shift``) x image width; negative erodes) and
  perturbed by smooth noise of amplitude ``jitter`` x image width.
- **Bleeding at occlusion edges.** With probability ``bleed_prob`` the mask spills up to
  ``bleed`` x image width onto background pixels that lie behind the object (depth more than
  ``bleed_depth_gap`` m farther), as SAM does across depth edges.
- **False positives with low scores, more with a longer class list.** The paper (§3.3) observes
  that more candidate classes raise the false-positive rate, so the expected count per view is
  ``fp_per_view * len(classes) / FP_REFERENCE_CLASSES`` (``fp_per_view`` is the rate for the
  paper's 29-class office prompt; an 8-class prompt gets 8/29 of it). Poisson-many blobs (rectangles or ellipses
  of 2-25% of the image width) with a random scan class and a score in ``fp_score``; half of
  them sit on a true object's pixels with a wrong label.
- **Scores falling with distance and small area.** score = sigmoid(``score_bias`` +
  ``score_area`` * log10(a / small_area) - ``score_distance`` * d / miss_distance + N(0, ``score_noise``)),
  times ``confused_score`` when the label was swapped.
"""

from __future__ import annotations

import zlib
from dataclasses import asdict, dataclass

import numpy as np
from scipy import ndimage

from splatscan.errors import InputError
from splatscan.scene.masks import MaskRecord, ViewMasks

CONFUSABLE: list[tuple[str, ...]] = [
    ("door", "window", "cupboard"),
    ("cupboard", "file cabinet", "refrigerator"),
    ("desk", "table", "bench"),
    ("computer monitor", "television", "laptop"),
    ("computer keyboard", "laptop", "telephone"),
    ("computer mouse", "telephone", "headphones"),
    ("fire alarm", "exit sign"),
    ("fire extinguisher", "bottle", "trash can"),
    ("mug", "bottle"),
    ("microwave", "oven", "printer"),
    ("poster", "whiteboard", "window", "television"),
    ("lamp", "window"),
    ("chair", "bench"),
    ("sink", "drinking fountain"),
]


@dataclass(frozen=True)
class NoiseConfig:
    name: str
    recall: float  # detection probability of a near, large, unoccluded instance
    miss_distance: float  # metres at which distance alone halves the detection probability
    occlusion_miss: float  # relative recall lost at full occlusion
    small_area: float  # visible-area fraction of the image at which area alone halves recall
    confusion: float  # probability of a look-alike label
    random_label: float  # probability of an arbitrary label
    boundary_shift: float  # std of per-mask erosion/dilation, fraction of image width
    jitter: float  # boundary jitter amplitude, fraction of image width
    bleed_prob: float
    bleed: float  # fraction of image width
    bleed_depth_gap: float  # metres
    fp_per_view: float
    fp_score: tuple[float, float]
    score_bias: float
    score_area: float
    score_distance: float
    score_noise: float
    confused_score: float

    def to_dict(self) -> dict:
        return asdict(self)


FP_REFERENCE_CLASSES = 29  # the class count at which a level's fp_per_view applies as is

NOISE_LEVELS: dict[str, NoiseConfig] = {
    "clean": NoiseConfig("clean", recall=1.0, miss_distance=1e6, occlusion_miss=0.0, small_area=1e-9,
                         confusion=0.0, random_label=0.0, boundary_shift=0.0, jitter=0.0, bleed_prob=0.0,
                         bleed=0.0, bleed_depth_gap=0.3, fp_per_view=0.0, fp_score=(0.05, 0.3),
                         score_bias=3.0, score_area=0.0, score_distance=0.0, score_noise=0.0, confused_score=1.0),
    "paper": NoiseConfig("paper", recall=0.85, miss_distance=7.0, occlusion_miss=0.5, small_area=0.001,
                         confusion=0.15, random_label=0.04, boundary_shift=0.006, jitter=0.004, bleed_prob=0.35,
                         bleed=0.03, bleed_depth_gap=0.3, fp_per_view=1.2, fp_score=(0.05, 0.55),
                         score_bias=0.4, score_area=0.8, score_distance=0.8, score_noise=0.6, confused_score=0.75),
    "harsh": NoiseConfig("harsh", recall=0.6, miss_distance=4.5, occlusion_miss=0.7, small_area=0.005,
                         confusion=0.35, random_label=0.08, boundary_shift=0.012, jitter=0.008, bleed_prob=0.6,
                         bleed=0.05, bleed_depth_gap=0.3, fp_per_view=3.0, fp_score=(0.05, 0.7),
                         score_bias=0.0, score_area=0.6, score_distance=1.0, score_noise=0.9, confused_score=0.7),
}


def noise_config(level: str | NoiseConfig) -> NoiseConfig:
    if isinstance(level, NoiseConfig):
        return level
    if level not in NOISE_LEVELS:
        raise InputError(f"noise level '{level}' is not one of {list(NOISE_LEVELS)}")
    return NOISE_LEVELS[level]


def view_rng(seed: int, view: str, level: str) -> np.random.Generator:
    return np.random.default_rng([int(seed) & 0xFFFFFFFF, zlib.crc32(view.encode()), zlib.crc32(level.encode())])


@dataclass
class Instance:
    id: int  # true object id
    label: str
    mask: np.ndarray  # [H, W] bool


@dataclass
class NoisyResult:
    masks: ViewMasks  # per-view ids, with scores
    association: ViewMasks  # the same masks relabelled with true object ids, false positives dropped
    n_true: int
    n_missed: int
    n_false_positive: int
    n_confused: int


def _look_alikes(label: str, classes: list[str]) -> list[str]:
    out: list[str] = []
    for group in CONFUSABLE:
        if label in group:
            out += [c for c in group if c != label and c in classes and c not in out]
    return out


def _occlusion(mask: np.ndarray, depth: np.ndarray, d_obj: float) -> float:
    """Share of the outline bordering a nearer surface or the image edge."""
    sy, sx = _crop(mask, 2)
    m, dep = mask[sy, sx], depth[sy, sx]
    ring = ndimage.binary_dilation(m) & ~m
    n_edge = int(mask[0, :].sum() + mask[-1, :].sum() + mask[:, 0].sum() + mask[:, -1].sum())
    n_ring = int(ring.sum()) + n_edge
    if n_ring == 0:
        return 0.0
    nearer = int((ring & (dep < d_obj - 0.1)).sum())
    return (nearer + n_edge) / n_ring


def _crop(mask: np.ndarray, pad: int):
    ys, xs = np.nonzero(mask)
    y0, y1 = max(0, ys.min() - pad), min(mask.shape[0], ys.max() + pad + 1)
    x0, x1 = max(0, xs.min() - pad), min(mask.shape[1], xs.max() + pad + 1)
    return slice(y0, y1), slice(x0, x1)


def _perturb(mask: np.ndarray, depth: np.ndarray, d_obj: float, cfg: NoiseConfig, rng: np.random.Generator):
    h, w = mask.shape
    shift = rng.normal(0, cfg.boundary_shift) * w
    amp = cfg.jitter * w
    bleed = cfg.bleed * w if rng.random() < cfg.bleed_prob else 0.0
    if shift == 0 and amp == 0 and bleed == 0:
        return mask
    pad = int(np.ceil(abs(shift) + 2 * amp + bleed)) + 2
    sy, sx = _crop(mask, pad)
    m = mask[sy, sx]
    sdf = ndimage.distance_transform_edt(m) - ndimage.distance_transform_edt(~m)  # >0 inside, px
    field = sdf + shift
    if amp > 0:
        noise = ndimage.gaussian_filter(rng.normal(0, 1, m.shape), sigma=max(1.0, w * 0.01))
        noise /= max(noise.std(), 1e-9)
        field = field + amp * noise
    out = field > 0
    if bleed > 0:
        behind = ~np.isfinite(depth[sy, sx]) | (depth[sy, sx] > d_obj + cfg.bleed_depth_gap)
        out |= behind & (sdf > -bleed) & ~m
    full = np.zeros_like(mask)
    full[sy, sx] = out
    return full


def _fp_blob(h: int, w: int, rng: np.random.Generator) -> np.ndarray:
    bw, bh = rng.uniform(0.02, 0.25, 2) * w
    cx, cy = rng.uniform(0, w), rng.uniform(0, h)
    yy, xx = np.mgrid[0:h, 0:w] + 0.5
    if rng.random() < 0.5:
        return (np.abs(xx - cx) < bw / 2) & (np.abs(yy - cy) < bh / 2)
    return ((xx - cx) / (bw / 2)) ** 2 + ((yy - cy) / (bh / 2)) ** 2 < 1


def _sigmoid(x: float) -> float:
    return float(1.0 / (1.0 + np.exp(-x)))


def noisy_masks(view: str, instances: list[Instance], depth: np.ndarray, classes: list[str],
                cfg: NoiseConfig, rng: np.random.Generator) -> NoisyResult:
    """The simulated detector on one view. ``depth`` [H, W] view-space z (inf: no surface)."""
    h, w = depth.shape
    dets: list[tuple[int | None, str, float, np.ndarray]] = []  # (true id or None, label, score, mask)
    missed = confused = 0
    for inst in instances:
        if not inst.mask.any():
            continue
        dvals = depth[inst.mask]
        dvals = dvals[np.isfinite(dvals)]
        d_obj = float(np.median(dvals)) if len(dvals) else 1e3
        area = inst.mask.sum() / float(h * w)
        occ = _occlusion(inst.mask, depth, d_obj)
        p = (cfg.recall / (1.0 + (d_obj / cfg.miss_distance) ** 2) * (1.0 - cfg.occlusion_miss * occ)
             * area / (area + cfg.small_area))
        if rng.random() >= p:
            missed += 1
            continue
        label = inst.label
        swapped = False
        r = rng.random()
        if r < cfg.confusion:
            alikes = _look_alikes(label, classes)
            if alikes:
                label, swapped = alikes[rng.integers(len(alikes))], True
        elif r < cfg.confusion + cfg.random_label and len(classes) > 1:
            label = [c for c in classes if c != inst.label][rng.integers(len(classes) - 1)]
            swapped = True
        mask = _perturb(inst.mask, depth, d_obj, cfg, rng)
        if not mask.any():
            missed += 1
            continue
        z = (cfg.score_bias + cfg.score_area * np.log10(area / cfg.small_area)
             - cfg.score_distance * d_obj / cfg.miss_distance + rng.normal(0.0, cfg.score_noise))
        score = _sigmoid(z)
        if swapped:
            score *= cfg.confused_score
            confused += 1
        dets.append((inst.id, label, float(np.clip(score, 0.01, 0.99)), mask))
    fp_rate = cfg.fp_per_view * len(classes) / FP_REFERENCE_CLASSES
    n_fp = int(rng.poisson(fp_rate)) if fp_rate > 0 else 0
    for _ in range(n_fp):
        visible = [i for i in instances if i.mask.any()]
        if visible and rng.random() < 0.5:
            inst = visible[rng.integers(len(visible))]
            mask = _perturb(inst.mask, depth, 0.0, cfg, rng)
            wrong = [c for c in classes if c != inst.label]
            label = wrong[rng.integers(len(wrong))] if wrong else inst.label
        else:
            mask = _fp_blob(h, w, rng)
            label = classes[rng.integers(len(classes))]
        if mask.any():
            dets.append((None, label, float(rng.uniform(*cfg.fp_score)), mask))
    ids = rng.permutation(len(dets)) + 1
    out = ViewMasks(view, w, h)
    assoc = ViewMasks(view, w, h)
    for new_id, (true_id, label, score, mask) in sorted(zip(ids.tolist(), dets, strict=False), key=lambda x: x[0]):
        rec = MaskRecord.from_mask(new_id, label, mask, round(score, 4))
        out.masks.append(rec)
        if true_id is not None:
            assoc.masks.append(MaskRecord(true_id, label, rec.rle, rec.score))
    fp = sum(1 for d in dets if d[0] is None)
    return NoisyResult(out, assoc, len([i for i in instances if i.mask.any()]), missed, fp, confused)
