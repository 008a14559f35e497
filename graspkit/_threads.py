"""Thread-safety primitives: the lock of lazy model loads and a process-wide BLAS thread limit.

The planners keep no mutable state between calls except caches of read-only objects (shipped
models, feature sets, robot models).  Their lazy loads take :data:`LOAD_LOCK`, so each is loaded
once even when several threads ask at the same time.

BLAS thread limits are process-global (OpenBLAS and MKL have one thread-count setting for the
whole process), so a plain ``threadpoolctl`` limit in each thread races: a thread leaving its
limit restores the original count while another thread still relies on the limit, and two
overlapping limits can leave the process at the limited count for good.  :func:`blas_limit`
counts the threads inside it: the first one in applies the limit, the last one out restores the
original.  The thread count never changes results (graspkit's kernels give the same bits with 1
or 2 BLAS threads), only speed.

References
----------
DESIGN.md "Determinism"; docs/conventions.md "Thread safety".
"""

from __future__ import annotations

import contextlib
import threading
from typing import Any, Iterator

__all__ = ["LOAD_LOCK", "blas_limit"]

#: Held while a shared cache (shipped models, feature sets, robot models) is filled.
LOAD_LOCK = threading.RLock()

_LIMIT_LOCK = threading.Lock()
_state: dict[str, Any] = {"depth": 0, "limiter": None, "controller": None, "looked_up": False}


def _controller() -> Any:
    """The one ``threadpoolctl.ThreadpoolController`` (None without threadpoolctl); call under the lock."""
    if not _state["looked_up"]:
        try:
            from threadpoolctl import ThreadpoolController

            _state["controller"] = ThreadpoolController()
        except ImportError:  # threadpoolctl is a dependency; without it limits are a no-op
            _state["controller"] = None
        _state["looked_up"] = True
    return _state["controller"]


@contextlib.contextmanager
def blas_limit(n: int | None) -> Iterator[None]:
    """Limit BLAS to ``n`` threads while any thread is inside this context.

    Parameters
    ----------
    n : int or None
        Thread count; ``None`` changes nothing.  While a limit is active, a later request with
        another ``n`` joins the active limit (the count is a speed setting, never a result one).
    """
    if n is None:
        yield
        return
    with _LIMIT_LOCK:
        if _state["depth"] == 0:
            ctrl = _controller()
            _state["limiter"] = None if ctrl is None else ctrl.limit(limits=int(n), user_api="blas")
        _state["depth"] += 1
    try:
        yield
    finally:
        with _LIMIT_LOCK:
            _state["depth"] -= 1
            if _state["depth"] == 0 and _state["limiter"] is not None:
                _state["limiter"].restore_original_limits()
                _state["limiter"] = None
