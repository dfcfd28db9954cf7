"""A shard's depth pass from the Gaussians its views reach, walls included (docs/shards.md).

A shard's views look at a building from inside it: their frustums hold almost all of it (each
shard of the 6536-view office kept 98.9 % of its Gaussians by frustum), most of it behind walls.
The depth pass needs only what lies in front of each pixel's median: a median-only render
stops a pixel once its transmittance is under 0.5, and nothing behind that point changes it.
``render_visible`` finds those Gaussians without reading the others' geometry:

- the candidate rows (the frustums' Gaussians of the depth pass) are ordered by their distance
  to the shard's nearest camera centre and cut into shells (``SHELLS``: the nearest half, then
  the rest);
- the nearest shell is read (through the memory map) and every wanted tile rendered from it;
- each further shell is read in chunks and projected into every view (the renderer's own
  projection): one of its Gaussians is kept when its footprint reaches a 4 x 4 pixel block of
  a rendered tile whose *bound*, the largest median depth over the block's pixels (+inf where a
  pixel has not reached its median), is at least its depth. The tiles a kept Gaussian reaches
  so are rendered again from everything kept so far, which tightens their bounds for the next
  shell.

Exact: compositing a subset of the Gaussians leaves each pixel's transmittance at least as
high, so the subset's median depth bounds the whole splat's from above, and a Gaussian deeper
than the bound of every rendered tile it reaches comes after the stopping point of each pixel
it could touch. Each tile's last render is therefore the whole splat's, bit for bit (the rows
stay in the splat's order, so depth ties sort as in a full render).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Iterator
from functools import partial
from pathlib import Path
from typing import Any, TypeVar

import numba as nb
import numpy as np
import numpy.typing as npt

from splatscan.errors import FormatError
from splatscan.render.depth_tiles import tile_pixels
from splatscan.scene import Camera
from splatscan.scene.gaussians import GaussianScene

SHELLS = (0.5, 1.0)  # cumulative shares of the candidate rows, nearest first
READ_ROWS = 1 << 17  # rows of gaussians.ply mapped at once (32 MiB of an SH-3 file): its pages count in the RSS
BLOCK = 4  # pixels on a side of the blocks whose deepest median bounds what may show through them
TEST_ROWS = 1 << 19  # rows of a shell projected and tested at once (their covariances and cells: about 50 MiB)
T = TypeVar("T")
R = TypeVar("R")


class SplatRows:
    """gaussians.ply's geometry read by rows through a memory map, one chunk of the file
    mapped at a time (the colours are never read)."""

    def __init__(self, path: str | Path):
        from splatscan.scene.gaussians import open_ply

        vertex, _, _, _ = open_ply(Path(path), mmap=True)
        data = vertex.data
        self.path = Path(path)
        self.n = int(len(data))
        self._dtype, self._offset, self._file = data.dtype, int(data.offset), data.filename
        del vertex, data

    def _map(self, start: int, stop: int) -> np.memmap:
        return np.memmap(self._file, self._dtype, mode="r", offset=self._offset + start * self._dtype.itemsize,
                         shape=(stop - start,))

    def columns(self, names: list[str], rows: npt.NDArray[np.int64] | None = None) -> npt.NDArray[np.float32]:
        """float32 [M, len(names)] of ``rows`` (ascending; None: every row), finite-checked."""
        rows = None if rows is None else np.asarray(rows, np.int64)
        out = np.empty((self.n if rows is None else rows.size, len(names)), np.float32)
        for a in range(0, self.n, READ_ROWS):
            b = min(self.n, a + READ_ROWS)
            i0, i1 = (a, b) if rows is None else np.searchsorted(rows, (a, b))
            if i1 <= i0:
                continue
            m = self._map(a, b)
            for j, name in enumerate(names):
                col = m[name]
                out[i0:i1, j] = col if rows is None else col[rows[i0:i1] - a]
            del m
        bad = ~np.isfinite(out).all(axis=1)
        if bad.any():
            first = int(np.flatnonzero(bad)[0]) if rows is None else int(rows[np.flatnonzero(bad)[0]])
            raise FormatError(self.path, f"Gaussian(s) with NaN/Inf values, first at row {first}",
                              field="/".join(names), expected="finite float32 values")
        return out

    def opacities(self) -> npt.NDArray[np.float32]:
        """[N] every Gaussian's opacity, as ``GaussianScene.opacities``."""
        logits = self.columns(["opacity"])[:, 0]
        return np.asarray(1.0 / (1.0 + np.exp(-logits)), np.float32)

    def scene(self, rows: npt.NDArray[np.int64]) -> GaussianScene:
        """The Gaussians ``rows`` (ascending) without colours."""
        names = ["x", "y", "z", *(f"rot_{i}" for i in range(4)), *(f"scale_{i}" for i in range(3)), "opacity"]
        g = self.columns(names, rows)
        return GaussianScene(means=np.ascontiguousarray(g[:, 0:3]), quats=np.ascontiguousarray(g[:, 3:7]),
                             log_scales=np.ascontiguousarray(g[:, 7:10]), opacity_logits=np.ascontiguousarray(g[:, 10]),
                             sh=np.zeros((g.shape[0], 1, 3), np.float32))


@nb.njit(cache=True, nogil=True)
def reach_test(rows: np.ndarray, bbox: np.ndarray, depth: np.ndarray, bound: np.ndarray, block: int,  # pragma: no cover
               nbx: int, tile: int, ntx: int, passed: np.ndarray, hit: np.ndarray) -> None:
    """For each projected Gaussian (``rows`` [M] its row in ``passed``, ``bbox`` [M, 4] pixel
    x0 x1 y0 y1 inclusive, x0 > x1 where not drawn, ``depth`` [M]): passed[row] is set when
    some ``block`` x ``block`` pixel block of its footprint has ``depth <= bound[block]``
    (``block_bound``: -inf outside the rendered tiles), and hit[tile] for the tiles of every such block."""
    for g in range(rows.shape[0]):
        x0, x1, y0, y1 = bbox[g, 0], bbox[g, 1], bbox[g, 2], bbox[g, 3]
        if x0 > x1 or y0 > y1:
            continue
        z = depth[g]
        for by in range(y0 // block, y1 // block + 1):
            for bx in range(x0 // block, x1 // block + 1):
                if z <= bound[by * nbx + bx]:
                    passed[rows[g]] = True
                    hit[(by * block // tile) * ntx + bx * block // tile] = True


def block_bound(depth: np.ndarray, tiles: np.ndarray, tile: int, block: int = BLOCK) -> npt.NDArray[np.float32]:
    """[(nty * tile / block) * (ntx * tile / block)] float32: each ``block`` x ``block`` pixel
    block's largest median depth (+inf where one of its pixels has none), -inf outside the
    rendered ``tiles`` [nty, ntx]."""
    h, w = depth.shape
    nty, ntx = tiles.shape
    pad = np.full((nty * tile, ntx * tile), -np.inf, np.float32)
    pad[:h, :w] = np.where(np.isnan(depth), np.inf, depth)
    pad[~tile_pixels(tiles, pad.shape, tile)] = -np.inf
    nby, nbx = nty * tile // block, ntx * tile // block
    out: npt.NDArray[np.float32] = pad.reshape(nby, block, nbx, block).max(axis=(1, 3)).ravel().astype(np.float32)
    return out


def _views_side_by_side(fn: Callable[[T], R], items: Iterable[T]) -> Iterator[R]:
    """``fn`` over ``items`` on ``worker_threads()`` threads of one numba thread each, in order."""
    import numba

    from splatscan.threads import ordered_map, worker_threads

    n = worker_threads()
    if n < 2 or numba.threading_layer() not in ("omp", "tbb"):  # type: ignore[attr-defined]
        yield from map(fn, items)
        return

    def one(item: T) -> R:
        numba.set_num_threads(1)
        return fn(item)

    yield from ordered_map(one, items, n)


def _reach(prep: Any, cam: Camera, bound: np.ndarray, tiles: np.ndarray, config: Any,
           passed: np.ndarray) -> npt.NDArray[np.bool_]:
    """One view's test of one chunk (``prep``: its ``PreparedScene``): marks ``passed``, returns
    the tiles [nty * ntx] a kept Gaussian reaches in front of their bound."""
    from splatscan.render.cpu_backend import camera_arrays, project_gaussians, tile_table
    from splatscan.render.prepare import CULL_MIN_GAUSSIANS

    f32 = np.float32
    w, h, ts = int(cam.width), int(cam.height), int(config.tile_size)
    live = tiles
    hit = np.zeros(tiles.size, bool)
    if not live.any():
        return hit
    if len(prep) >= CULL_MIN_GAUSSIANS:
        ty, tx = np.flatnonzero(live.any(axis=1)), np.flatnonzero(live.any(axis=0))
        rect = (int(tx[0]) * ts, min(w, (int(tx[-1]) + 1) * ts) - 1,
                int(ty[0]) * ts, min(h, (int(ty[-1]) + 1) * ts) - 1)
        rows = prep.cells.rows_in_view(cam.R, cam.t, cam.fx, cam.fy, cam.cx, cam.cy, w, h, config.near,
                                       config.jacobian_clamp, rect)
    else:
        rows = np.arange(len(prep))
    R_, t_, tan_x, tan_y = camera_arrays(cam)
    depth, _, _, bbox = project_gaussians(prep.means, prep.cov3d, rows, R_, t_, f32(cam.fx), f32(cam.fy), f32(cam.cx),
                                          f32(cam.cy), w, h, f32(tan_x), f32(tan_y), f32(config.near),
                                          f32(config.jacobian_clamp), f32(config.lowpass), f32(config.sigma_extent),
                                          tile_table(live), ts)
    reach_test(rows.astype(np.int64), bbox, depth, bound, BLOCK, tiles.shape[1] * ts // BLOCK, ts, tiles.shape[1],
               passed, hit)
    return hit


def _reach_view(prep: Any, cameras: dict[str, Camera], bounds: dict[str, np.ndarray], wanted: dict[str, np.ndarray],
                config: Any, passed: np.ndarray, view: str) -> npt.NDArray[np.bool_]:
    return _reach(prep, cameras[view], bounds[view], wanted[view], config, passed)


def shells_by_distance(means: np.ndarray, rows: np.ndarray, centres: np.ndarray,
                       shells: tuple[float, ...] = SHELLS) -> list[npt.NDArray[np.int64]]:
    """``rows`` cut into shells of growing distance to the nearest of ``centres`` [C, 3] (each
    shell's rows ascending; the first holds the nearest ``shells[0]`` of them, and so on)."""
    from scipy.spatial import cKDTree

    rows = np.asarray(rows, np.int64)
    if rows.size == 0:
        return []
    dist, _ = cKDTree(np.asarray(centres, np.float64)).query(means[rows])
    order = rows[np.argsort(dist, kind="stable")]
    cuts = [0] + [min(rows.size, math.ceil(f * rows.size)) for f in shells]
    return [np.sort(order[a:b]) for a, b in zip(cuts[:-1], cuts[1:], strict=False) if b > a]


class _DepthStore:
    """The views' depth while it is made, on disk (one view's image in memory at a time)."""

    def __init__(self, out_dir: Path, views: list[str]):
        out_dir.mkdir(parents=True, exist_ok=True)
        self.paths = {v: out_dir / f"{i:06d}.npy" for i, v in enumerate(views)}

    def save(self, view: str, depth: np.ndarray) -> None:
        np.save(self.paths[view], depth)

    def load(self, view: str) -> np.ndarray:
        depth: np.ndarray = np.load(self.paths[view])
        return depth


def render_visible(splat: SplatRows, means: np.ndarray, rows: np.ndarray, cameras: dict[str, Camera],
                   wanted: dict[str, np.ndarray], centres: np.ndarray, out_dir: Path, *, config: Any = None,
                   shells: tuple[float, ...] = SHELLS, backend: str = "cpu",
                   ) -> tuple[dict[str, Path], npt.NDArray[np.int64], dict[str, Any]]:
    """Median depth of each view's ``wanted`` tiles (bool [ceil(H/16), ceil(W/16)]), equal to a
    render of every Gaussian of ``rows`` (ascending: the cleaned, opacity-filtered splat's rows
    the views may see), from the rows they reach only (module docstring). ``means``: [N, 3] the
    splat's centres; ``centres``: the shard's camera centres; ``backend``: another renderer than
    "cpu" sorts by its own depths, so it renders from every row at once. -> (view -> .npy under
    ``out_dir`` of its depth [H, W] float32, NaN outside its tiles; the rows read; a summary)."""
    from splatscan.render.config import DEFAULT_CONFIG
    from splatscan.render.prepare import prepare_scene
    from splatscan.render.rasterize import rasterize_batch

    config = config or DEFAULT_CONFIG
    ts = int(config.tile_size)
    t0 = time.perf_counter()
    views = [v for v, m in wanted.items() if m.any()]
    if backend != "cpu":
        shells = (1.0,)
    store = _DepthStore(out_dir, views)
    parts = shells_by_distance(means, rows, centres, shells)
    held = parts[0] if parts else np.zeros(0, np.int64)
    bounds: dict[str, np.ndarray] = {}
    passes: list[dict[str, Any]] = []

    def render(todo: dict[str, np.ndarray]) -> None:  # the tiles ``todo`` of each view, from ``held``
        scene = splat.scene(held)
        outs = rasterize_batch(scene, (cameras[v] for v in todo), outputs=("median_depth",), backend=backend,
                               config=config, tiles=iter(todo.values()))
        for (view, tiles), out in zip(todo.items(), outs, strict=False):
            depth = out["median_depth"]
            if view in bounds:  # a later pass: only these tiles change
                old = store.load(view)
                px = tile_pixels(tiles, depth.shape, ts)
                old[px] = depth[px]
                depth = old
            store.save(view, depth)
            bounds[view] = block_bound(depth, wanted[view], ts)

    render({v: wanted[v] for v in views})
    passes.append({"rows": int(held.size), "tiles": int(sum(wanted[v].sum() for v in views))})
    for shell in parts[1:]:
        passed = np.zeros(splat.n, bool)
        hits = {v: np.zeros(wanted[v].size, bool) for v in views}
        for a in range(0, shell.size, TEST_ROWS):
            chunk = shell[a:a + TEST_ROWS]
            prep = prepare_scene(splat.scene(chunk))
            local = np.zeros(chunk.size, bool)
            test = partial(_reach_view, prep, cameras, bounds, wanted, config, local)
            for view, hit in zip(views, _views_side_by_side(test, views), strict=False):
                hits[view] |= hit
            passed[chunk[local]] = True
            del prep
        new = np.flatnonzero(passed)
        redo = {v: h.reshape(wanted[v].shape) for v, h in hits.items() if h.any()}
        passes.append({"rows": int(shell.size), "kept": int(new.size),
                       "tiles": int(sum(m.sum() for m in redo.values()))})
        if new.size:
            passed[held] = True  # the rows held so far and the new ones, ascending
            held = np.flatnonzero(passed)
            render(redo)
    summary = {"candidates": int(np.asarray(rows).size), "read": int(held.size), "passes": passes,
               "seconds": round(time.perf_counter() - t0, 3)}
    return dict(store.paths), held, summary
