"""Step 2B: semantic-constrained merging of masks into codebook objects, in view order."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from splatscan.codebook.bank import SetBank
from splatscan.codebook.objects import CodebookObject, MaskEntry


def gaga_overlap(intersection: np.ndarray, query_size: int) -> np.ndarray:
    """GAGA's overlap score I / (|G(m)| + I) (bounded by 0.5)."""
    inter = np.asarray(intersection, np.float64)
    return inter / (query_size + inter + 1e-8)


def semantic_merge(masks: Sequence[MaskEntry], n_gaussians: int, *, tau_overlap: float = 0.2,
                   semantic: bool = True, separate: Sequence[np.ndarray] | None = None,
                   nested_ratio: float = 0.0, support_share: float = 0.0,
                   withhold_bridged: bool = False) -> list[CodebookObject]:
    """Build the codebook from masks given in processing order (view order, then mask id).

    For mask m, G(m) is compared with every object of the same label (every object when
    ``semantic`` is False: the ``--without semantic`` ablation) by GAGA's overlap
    I / (|G(m)| + I), I = |G(m) ∩ G_i|. The best object (largest I, first on ties) absorbs
    G(m) (G_i ← G_i ∪ G(m)) when its score exceeds ``tau_overlap``; otherwise m starts a new
    object with m's label. The codebook is updated after every mask, so masks later in the
    same view see objects created by earlier ones (as in GAGA; no one-to-one constraint).
    A mask without inlier Gaussians cannot be placed in 3D and joins no object.

    ``separate`` (``separation.separate_masks``; None: the paper's rule) gives each mask the
    masks of its view that are separate detections: then a view's masks go strongest claim
    first, and no mask joins an object holding a mask separate from it.

    ``support_share`` (ours; 0 = the paper's I): I counts only the Gaussians of G_i that at
    least this share of the object's masks (and at least one) selected, so that a mask does not
    join an object through the spill that a few of its masks brought in (a wall or ceiling
    between two lamps, at full resolution thousands of Gaussians).
    """
    bank = SetBank(n_gaussians, counted=support_share > 0)
    labels: list[str] = []
    members: list[list[int]] = []
    codes: dict[str, int] = {}
    label_of = np.zeros(64, np.int32)  # [capacity] label code per object
    owner = np.full(len(masks), -1, np.int64)  # object of each mask

    sizes = np.array([m.gaussians.size for m in masks], np.int64)
    apart: set[tuple[int, int]] = set()  # objects holding separate masks of one view

    def candidates(m: MaskEntry, mi: int) -> np.ndarray:
        if support_share > 0:
            n_masks = np.fromiter((len(x) for x in members), np.int64, len(members))
            inter = bank.overlaps(m.gaussians, np.maximum(1, np.ceil(support_share * n_masks - 1e-9)).astype(np.int64))
        else:
            inter = bank.overlaps(m.gaussians)
        if semantic:
            inter[label_of[: inter.size] != codes.get(m.label, -1)] = 0
        if separate is not None and separate[mi].size:
            taken = owner[separate[mi]]
            inter[taken[taken >= 0]] = 0
        if nested_ratio > 0:
            for i in np.flatnonzero(gaga_overlap(inter, m.gaussians.size) > tau_overlap):
                if m.gaussians.size < nested_ratio * np.median(sizes[members[i]]):
                    inter[i] = 0
        return inter

    for order in _view_batches(masks):
        if separate is not None and len(bank) and len(order) > 1:
            claim = {mi: float(gaga_overlap(candidates(masks[mi], mi).max(initial=0), masks[mi].gaussians.size))
                     for mi in order if masks[mi].gaussians.size}
            order = sorted(order, key=lambda mi: -claim.get(mi, 0.0))  # stable: mask-id order on ties
        for mi in order:
            m = masks[mi]
            g = m.gaussians
            if g.size == 0:
                continue
            best = -1
            if len(bank):
                inter = candidates(m, mi)
                cand = int(np.argmax(inter))  # the largest I (first on ties) has the best score
                if gaga_overlap(inter[cand], g.size) > tau_overlap:
                    best = cand
            if best < 0:
                best = len(labels)
                bank.new(g)
                if len(labels) >= label_of.size:
                    label_of = np.concatenate([label_of, np.zeros_like(label_of)])
                label_of[len(labels)] = codes.setdefault(m.label, len(codes))
                labels.append(m.label)
                members.append([mi])
            else:
                if withhold_bridged:
                    g = _without_the_other(bank, inter, best, g, tau_overlap, apart)
                bank.add(best, g)
                members[best].append(mi)
            owner[mi] = best
            if withhold_bridged and separate is not None:  # objects a view detected side by side are two things
                for n in separate[mi]:
                    o = int(owner[n])
                    if o >= 0 and o != best:
                        apart.add((min(o, best), max(o, best)))
    return [CodebookObject(lab, sorted(mem), gs) for lab, mem, gs in zip(labels, members, bank.sets(), strict=False)]


def _without_the_other(bank: SetBank, inter: np.ndarray, best: int, g: np.ndarray, tau: float,
                       apart: set[tuple[int, int]]) -> np.ndarray:
    """``g`` less the Gaussians of a second object the mask would also join (a mask bridging two
    neighbours of its label: a desk's mask bleeding onto the next desk) that ``best`` does not
    hold yet, when some view detected the two side by side (``apart``): the mask joins its best
    object without carrying the other's surface into it. Two pieces of one thing (never apart)
    keep what bridges them, which 2D needs to join them."""
    other = inter.copy()
    other[best] = 0
    second = int(np.argmax(other))
    if other[second] == 0 or gaga_overlap(other[second], g.size) <= tau:
        return g
    if (min(best, second), max(best, second)) not in apart:
        return g
    used = np.arange(bank.slots.shape[1])[None, :] < bank.fill[g][:, None]
    rows = bank.slots[g]
    in_second = ((rows == second) & used).any(axis=1)
    in_best = ((rows == best) & used).any(axis=1)
    kept: np.ndarray = g[~in_second | in_best]
    return kept


def _view_batches(masks: Sequence[MaskEntry]) -> list[list[int]]:
    """Mask indices grouped by consecutive view."""
    out: list[list[int]] = []
    for i, m in enumerate(masks):
        if out and masks[out[-1][0]].view == m.view:
            out[-1].append(i)
        else:
            out.append([i])
    return out
