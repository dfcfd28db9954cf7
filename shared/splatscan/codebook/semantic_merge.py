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
                   semantic: bool = True) -> list[CodebookObject]:
    """Build the codebook from masks given in processing order (view order, then mask id).

    For mask m, G(m) is compared with every object of the same label (every object when
    ``semantic`` is False: the ``--without semantic`` ablation) by GAGA's overlap
    I / (|G(m)| + I), I = |G(m) ∩ G_i|. The best object (largest I, first on ties) absorbs
    G(m) (G_i ← G_i ∪ G(m)) when its score exceeds ``tau_overlap``; otherwise m starts a new
    object with m's label. The codebook is updated after every mask, so masks later in the
    same view see objects created by earlier ones (as in GAGA; no one-to-one constraint).
    A mask without inlier Gaussians cannot be placed in 3D and joins no object.
    """
    bank = SetBank(n_gaussians)
    labels: list[str] = []
    members: list[list[int]] = []
    codes: dict[str, int] = {}
    label_of = np.zeros(64, np.int32)  # [capacity] label code per object
    for mi, m in enumerate(masks):
        g = m.gaussians
        if g.size == 0:
            continue
        best = -1
        if len(bank):
            inter = bank.overlaps(g)
            if semantic:
                inter[label_of[: inter.size] != codes.get(m.label, -1)] = 0
            cand = int(np.argmax(inter))  # the largest I (first on ties) has the best score
            if gaga_overlap(inter[cand], g.size) > tau_overlap:
                best = cand
        if best < 0:
            bank.new(g)
            if len(labels) >= label_of.size:
                label_of = np.concatenate([label_of, np.zeros_like(label_of)])
            label_of[len(labels)] = codes.setdefault(m.label, len(codes))
            labels.append(m.label)
            members.append([mi])
        else:
            bank.add(best, g)
            members[best].append(mi)
    return [CodebookObject(lab, mem, gs) for lab, mem, gs in zip(labels, members, bank.sets())]
