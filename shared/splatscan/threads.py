"""Views side by side on threads: ``ordered_map`` runs a function over many views at once and
gives the results in order. The per-view work of the depth pass and of 2A is numba kernels
that release the GIL, with little Python between them, so threads use every core without the
memory of a second process. ``SPLATSCAN_THREADS`` sets how many (default: one per core numba
uses; 1 runs everything in the calling thread)."""

from __future__ import annotations

import os
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from typing import TYPE_CHECKING, TypeVar

from splatscan.errors import InputError

if TYPE_CHECKING:
    from concurrent.futures import Future

THREADS_ENV = "SPLATSCAN_THREADS"
T = TypeVar("T")
R = TypeVar("R")


def worker_threads() -> int:
    """``SPLATSCAN_THREADS``, else the number of threads numba may use (the machine's cores)."""
    raw = os.environ.get(THREADS_ENV, "").strip()
    if not raw:
        import numba

        return max(1, int(numba.config.NUMBA_NUM_THREADS))  # type: ignore[attr-defined]  # set at import
    try:
        n = int(raw)
    except ValueError:
        n = 0
    if n < 1:
        raise InputError(f"{THREADS_ENV} = {raw!r}: expected a positive integer (views processed at once)")
    return n


def ordered_map(fn: Callable[[T], R], items: Iterable[T], threads: int) -> Iterator[R]:
    """``fn(item)`` for every item, ``threads`` at a time, yielded in the items' order. At most
    2 x threads results wait to be taken (outputs are not piled up); an exception is raised
    where its item's result would have been yielded."""
    if threads < 2:
        for item in items:
            yield fn(item)
        return
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(threads, thread_name_prefix="splatscan-view") as pool:
        pending: deque[Future[R]] = deque()
        for item in items:
            pending.append(pool.submit(fn, item))
            if len(pending) >= 2 * threads:
                yield pending.popleft().result()
        while pending:
            yield pending.popleft().result()
