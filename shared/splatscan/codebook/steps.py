"""Steps 2B-3B on the collected masks: ``associate`` (2B-2F and each object's confidence, on one
set of views) and ``finish_objects`` (3A-3B, once on all the objects); a sharded run's merge
calls them as an unsharded run does."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any, ParamSpec, TypeVar

import numpy as np

from splatscan.codebook import gaga as gaga_mod
from splatscan.codebook.object_filter import (
    drop_single_mask_objects,
    filter_objects,
    median_masks,
    with_confidence,
)
from splatscan.codebook.objects import CodebookObject, MaskEntry
from splatscan.codebook.outliers import OutlierParams, remove_spatial_outliers
from splatscan.codebook.params import CodebookParams
from splatscan.codebook.rims import restore_rims
from splatscan.codebook.semantic_merge import semantic_merge
from splatscan.codebook.separation import same_label_only, separate_masks
from splatscan.codebook.spatial_merge import absorb_subsumed, gaussian_cells, spatial_merge
from splatscan.codebook.voting import vote_labels
from splatscan.codebook.weights import filter_low_weight


def associate(entries: list[MaskEntry], n_gaussians: int, params: CodebookParams,
              timings: dict[str, float], means: np.ndarray | None = None) -> list[CodebookObject]:
    """Steps 2B-2F (or GAGA's association + 2F) on the collected masks, with each object's
    confidence: the part of the codebook that works on one set of views (a shard's, or all)."""
    if params.method == "gaga":
        objs = _timed(timings, "merge", gaga_mod.gaga_associate, entries, n_gaussians, tau=params.gaga_tau)
        objs = _timed(timings, "voting", vote_labels, objs, entries)
        return with_confidence(objs, entries)
    skip = set(params.without)
    # one 2D IoU pass serves both: any-label separations for the folding, same-label for 2B/2D
    apart = _timed(timings, "separation", separate_masks, entries, max_iou=params.separate_max_iou,
                   same_label=False) if params.absorb_share > 0 else None
    if not params.separate_in_view:
        separate = None
    elif apart is not None:
        separate = _timed(timings, "separation", same_label_only, apart, entries)
    else:
        separate = _timed(timings, "separation", separate_masks, entries, max_iou=params.separate_max_iou)
    objs = _timed(timings, "merge", semantic_merge, entries, n_gaussians, tau_overlap=params.tau_overlap,
                  semantic="semantic" not in skip, separate=separate, nested_ratio=params.nested_ratio,
                  support_share=params.support_share, withhold_bridged=params.withhold_bridged)
    if "filter1" not in skip:
        objs = _timed(timings, "filter1", filter_low_weight, objs, entries, tau=params.tau_filter1)
    if "spatial" not in skip:
        objs = _timed(timings, "spatial", spatial_merge, objs, n_gaussians, tau_spatial=params.tau_spatial,
                      separate=separate, linkage=params.spatial_linkage)
    if "filter2" not in skip:
        objs = _timed(timings, "filter2", filter_low_weight, objs, entries, tau=params.tau_filter2)
    if apart is not None:
        # the fold's "same label" is the label 2F will give: a 2D merge keeps its first member's
        # label until then (an exit sign's views joined to one fire-alarm view read "fire alarm")
        objs = _timed(timings, "voting", vote_labels, objs, entries)
        cells = None
        if params.fold_cell > 0:
            if means is None:
                raise ValueError("fold_cell > 0: associate needs the Gaussians' means")
            cells = gaussian_cells(means, params.fold_cell)
        masks_of = {min(o.masks): len(o.masks) for o in objs if o.masks}
        objs = _timed(timings, "absorb", absorb_subsumed, objs, n_gaussians, apart, share=params.absorb_share,
                      support=params.absorb_support, same_label_share=params.absorb_same_label, cells=cells)
        if "filter2" not in skip:  # a folded object brings its spill: weigh the joined masks as 2E does
            # (only the joined ones: 2E's filter leaves an object it already filtered as it is)
            joined = [k for k, o in enumerate(objs) if o.masks and masks_of.get(min(o.masks)) != len(o.masks)]
            weighed = _timed(timings, "filter2", filter_low_weight, [objs[k] for k in joined], entries,
                             tau=params.tau_filter2)
            for k, o in zip(joined, weighed, strict=False):
                objs[k] = o
    objs = _timed(timings, "voting", vote_labels, objs, entries)
    objs = _timed(timings, "rims", restore_rims, objs, entries, tau=params.tau_filter2)
    return with_confidence(objs, entries)


def finish_objects(objs: list[CodebookObject], entries: list[MaskEntry], means: np.ndarray, n_classes: int,
                   params: CodebookParams, timings: dict[str, float],
                   choices: dict[str, Any] | None = None) -> list[CodebookObject]:
    """Steps 3A-3B on associated objects (once, on all of them); ``choices`` receives what the
    data-dependent settings resolved to ("object_filter")."""
    choices = choices if choices is not None else {}
    if params.method == "gaga":  # GAGA's published method has neither step
        return list(objs)
    skip = set(params.without)
    per_object = median_masks(objs)
    rule = params.object_filter_rule(n_classes, per_object)
    choices["object_filter"] = {"mode": params.object_filter, "rule": rule, "classes": n_classes,
                                "typical_object_masks": per_object}
    if rule == "tau_object":
        objs = _timed(timings, "object_filter", filter_objects, objs, entries, tau_object=params.tau_object)
    elif rule == "single_mask":
        objs = _timed(timings, "object_filter", drop_single_mask_objects, objs)
    if params.min_mask_share > 0 and per_object > 0:
        # a fragment of a long capture: a few masks where a typical object has a hundred
        least = math.floor(params.min_mask_share * per_object)
        before = len(objs)
        objs = [o for o in objs if len(o.masks) >= least]
        choices["object_filter"].update(min_masks=least, dropped_few_masks=before - len(objs))
    if "outliers" not in skip:
        op = OutlierParams(min_pts=params.min_pts, min_membership=params.min_membership,
                           knee_sensitivity=params.knee_sensitivity, max_points=params.outlier_max_points,
                           min_cluster_fraction=params.outlier_min_cluster_fraction, seed=params.seed)
        objs = _timed(timings, "outliers", remove_spatial_outliers, objs, means, op)
    return [o for o in objs if o.gaussians.size > 0]


def build_objects(entries: list[MaskEntry], means: np.ndarray, n_classes: int, params: CodebookParams,
                  timings: dict[str, float], choices: dict[str, Any] | None = None) -> list[CodebookObject]:
    """Steps 2B-3B (or GAGA's association + 2F): ``associate`` then ``finish_objects``."""
    objs = associate(entries, means.shape[0], params, timings, means)
    return finish_objects(objs, entries, means, n_classes, params, timings, choices)


_P = ParamSpec("_P")
_R = TypeVar("_R")


def _timed(timings: dict[str, float], name: str, fn: Callable[_P, _R], *a: _P.args, **kw: _P.kwargs) -> _R:
    t0 = time.perf_counter()
    out = fn(*a, **kw)
    timings[name] = timings.get(name, 0.0) + time.perf_counter() - t0
    return out

