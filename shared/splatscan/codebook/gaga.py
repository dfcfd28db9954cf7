"""The GAGA baseline's mask association (Lyu et al., reference/gaga.md §1-2 and §7).

Selection (``inliers.front_percentage_inliers``): every Gaussian centre projected with the 3DGS
projection (znear = 0.01, GAGA's rounding), no occlusion test, per 32 x 32 patch the front 20 %
by count. Association: a memory bank of groups; the first view (or any view while the bank is
empty) seeds one group per mask; each later mask takes the group with the largest
I = |B_i ∩ G| and joins it when I / (|G| + I) >= 0.1, else founds a new group. A new group
gets all of G; a joined group gets only G minus the Gaussians already assigned anywhere
(A); A grows by G either way. Masks go in mask-id order, the bank is updated after each one,
several masks of a view may join one group. GAGA has no labels: each group's label is voted
from its masks (2F) so that detections can be scored.

Deviations, all forced by our inputs: masks may overlap (GAGA's come from one disjoint ID map)
and are used as given; a mask with no selected Gaussian would found an empty group that no
later mask can join, so it is dropped instead of becoming a singleton id.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from splatscan.codebook.bank import SetBank
from splatscan.codebook.objects import CodebookObject, MaskEntry
from splatscan.codebook.semantic_merge import gaga_overlap

# GAGA's near plane (the 3DGS projection's znear). Its other settings (-np, -fp, -ot) are the
# codebook parameters gaga_patches, gaga_front and gaga_tau.
ZNEAR = 0.01


def gaga_associate(masks: Sequence[MaskEntry], n_gaussians: int, *, tau: float = 0.1) -> list[CodebookObject]:
    """GAGA's memory-bank association over masks in processing order (view, then mask id)."""
    bank = SetBank(n_gaussians)
    assigned = np.zeros(n_gaussians, bool)  # A
    members: list[list[int]] = []
    i = 0
    while i < len(masks):
        j = i
        while j < len(masks) and masks[j].view == masks[i].view:
            j += 1
        seeding = len(bank) == 0
        for mi in range(i, j):
            g = masks[mi].gaussians
            if g.size == 0:
                continue
            if seeding:
                best = -1
            else:
                inter = bank.overlaps(g)
                best = int(np.argmax(inter))
                if gaga_overlap(inter[best], g.size) < tau:
                    best = -1
            if best < 0:
                bank.new(g)
                members.append([mi])
            else:
                bank.add(best, g[~assigned[g]])
                members[best].append(mi)
            assigned[g] = True
        i = j
    return [CodebookObject(masks[mem[0]].label, mem, gs) for mem, gs in zip(members, bank.sets(), strict=False)]
