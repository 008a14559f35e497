"""Work split over the machine's cores: row blocks and two spatial halves, run by a thread pool.

The KD-tree queries (pykdtree, SciPy's cKDTree) and NumPy's array kernels release the GIL, so
plain threads run them in parallel.  Normal estimation uses this to keep both cores busy for the
whole computation instead of only during the tree query: each worker takes a block of query rows
through its query, covariances and eigen-solve (a block's arrays stay in the cache), and the
radius search runs as two half-clouds.  Every row's result is computed by the same operations
as in one piece, so the split changes no bit of the output.

The pool is made on first use and kept (a forked child makes its own).  Its threads run pykdtree with one OpenMP thread each
(the pool is the parallelism); the calling thread keeps its own OpenMP setting.  ``OMP_NUM_THREADS``
caps the pool too, so ``OMP_NUM_THREADS=1`` runs everything in the calling thread.
"""

from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor
from typing import Callable, Sequence, TypeVar

import numpy as np

__all__ = ["n_workers", "run_parallel", "row_blocks", "split_halves"]

T = TypeVar("T")
R = TypeVar("R")

#: Most threads the pool uses (beyond a few, the memory bandwidth of these kernels is the limit).
_MAX_WORKERS = 8

_PREFIX = "graspkit-split"
_LOCK = threading.Lock()
_state: dict = {"pool": None, "size": 0}


def n_workers() -> int:
    """Threads available for a split: the usable cores, capped by ``OMP_NUM_THREADS`` and 8."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        cores = os.cpu_count() or 1
    env = os.environ.get("OMP_NUM_THREADS", "").split(",")[0].strip()
    if env.isdigit() and int(env) > 0:
        cores = min(cores, int(env))
    return max(1, min(cores, _MAX_WORKERS))


def _single_openmp_thread() -> None:
    """Pool initializer: this thread's OpenMP regions (pykdtree's query) use one thread."""
    try:
        from threadpoolctl import ThreadpoolController

        ThreadpoolController().select(user_api="openmp").limit(limits=1)
    except Exception:  # noqa: BLE001 - threadpoolctl missing or no OpenMP runtime: only speed
        pass


def _forget_pool() -> None:
    """In a forked child: the parent's pool threads do not exist there, so make a new pool."""
    global _LOCK
    _LOCK = threading.Lock()
    _state["pool"], _state["size"] = None, 0


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_pool)


def _pool(size: int) -> ThreadPoolExecutor:
    with _LOCK:
        if _state["pool"] is None or _state["size"] < size:
            if _state["pool"] is not None:
                _state["pool"].shutdown(wait=False)
            _state["pool"] = ThreadPoolExecutor(size, thread_name_prefix=_PREFIX,
                                                initializer=_single_openmp_thread)
            _state["size"] = size
        return _state["pool"]


def run_parallel(fn: Callable[[T], R], items: Sequence[T]) -> list[R]:
    """``[fn(x) for x in items]``, spread over the pool's threads when there is more than one item.

    Parameters
    ----------
    fn : callable
        A function that releases the GIL for most of its time (array kernels, tree queries).
    items : sequence
        Its arguments; results come back in this order.

    Returns
    -------
    list
        One result per item.
    """
    workers = n_workers()
    nested = threading.current_thread().name.startswith(_PREFIX)  # a pool thread would wait on itself
    if workers == 1 or len(items) <= 1 or nested:
        return [fn(x) for x in items]
    return list(_pool(workers).map(fn, items))


def row_blocks(n: int, per_row: int = 1, target: int = 131_072, min_rows: int = 1024) -> list[tuple[int, int]]:
    """Consecutive ``(start, stop)`` row ranges covering ``range(n)``.

    Parameters
    ----------
    n : int
        Rows.
    per_row : int
        Elements each row contributes to the block's largest array (e.g. ``k`` neighbours).
    target : int
        Elements per block aimed at (about 1 MB of float64: the block stays in the cache).
    min_rows : int
        Fewest rows in a block (below that the per-call overhead dominates).

    Returns
    -------
    list of (int, int)
        One range when there is one worker or few rows; otherwise at least two per worker, as
        many for each worker and of (nearly) equal sizes.
    """
    workers = n_workers()
    if workers == 1 or n < 2 * min_rows:
        return [(0, n)] if n else []
    size = max(min_rows, min(target // max(per_row, 1), -(-n // (2 * workers))))
    count = -(-n // size)
    count = workers * -(-count // workers)  # a multiple of the workers, of equal sizes: no straggler
    size = -(-n // count)
    return [(s, min(s + size, n)) for s in range(0, n, size)]


def split_halves(pts: np.ndarray, margin: float) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Two halves of a cloud along its longest axis, the first with a band of the second.

    Parameters
    ----------
    pts : (N, 3) float64
        Finite points in metres.
    margin : float
        Band width in metres: the second half's points within ``margin`` of the cut join the
        first half, so every pair closer than ``margin`` lies inside one of the two parts.

    Returns
    -------
    (first, band, second) of int arrays, or None
        Row indices: ``first`` (below the median), ``band`` (rows of ``second`` within
        ``margin`` of the cut) and ``second``; None when one worker is available or the band
        would hold more than a quarter of the points (a split would not pay).
    """
    n = len(pts)
    if n_workers() == 1 or n < 4096:
        return None
    axis = int(np.argmax(np.ptp(pts, axis=0)))
    coord = pts[:, axis]
    cut = float(np.median(coord))
    below = coord < cut
    first = np.flatnonzero(below)
    second = np.flatnonzero(~below)
    band = second[coord[second] <= cut + margin]
    if not len(first) or len(band) > n // 4:
        return None
    return first, band, second
