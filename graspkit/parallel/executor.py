"""Map independent, seeded tasks over one process, a local process pool or a Dask cluster.

:func:`run_tasks` calls ``fn(shared, task)`` for every task and returns the results in task order.

* ``workers=1`` (default): a plain loop in this process.
* ``workers=N``: ``N`` local processes (``concurrent.futures`` with the ``forkserver`` start method,
  or ``spawn`` where there is none: tasks must be picklable, as on every platform).  ``shared`` goes to
  each worker once, as the pool initializer's argument.  A killed worker breaks the pool; the tasks that had not
  finished are resubmitted to a new pool.
* ``scheduler="tcp://host:8786"``, ``"local"`` (a :class:`~dask.distributed.LocalCluster` of
  ``workers`` processes) or a :class:`dask.distributed.Client`: a Dask cluster.  ``shared`` is one
  task of the graph, fetched once by each worker that needs it; a worker lost mid-task is replaced
  and its task rerun by the scheduler, and a task that raises is retried ``retries`` times.

A task's result depends only on ``shared`` and the task itself (each task carries its own seed, see
:func:`task_seeds`), never on the worker that ran it or the order tasks finish, so every executor
returns the same results.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import pickle
import uuid
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Callable, Iterator, Sequence

import numpy as np

from ..errors import InvalidParameterError, MissingDependencyError
from .journal import Journal

__all__ = ["run_tasks", "task_seeds", "task_rngs", "check_workers"]

_SHARED: dict[str, Any] = {}  # worker side: the shared input of each pool, by token


def task_seeds(seed: int | np.random.SeedSequence, n: int) -> list[np.random.SeedSequence]:
    """Independent seed sequences for ``n`` tasks: ``SeedSequence(seed).spawn(n)``.

    The ``i``-th child depends only on ``seed`` and ``i`` (not on ``n``), so a longer run
    repeats the tasks of a shorter one.
    """
    if not isinstance(n, (int, np.integer)) or n < 0:
        raise InvalidParameterError(f"n must be a non-negative integer, got {n!r}")
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    return ss.spawn(int(n))


def task_rngs(seed: np.random.SeedSequence, n: int) -> list[np.random.Generator]:
    """``n`` generators of one task: those of ``seed.spawn(n)``, without changing ``seed``.

    ``seed.spawn`` counts the children it gave, so calling it twice on one task's sequence (in
    this process, where the task is not a copy) would give other children; this does not.
    """
    if not isinstance(seed, np.random.SeedSequence):
        raise InvalidParameterError(f"seed must be a numpy.random.SeedSequence, got {type(seed).__name__}")
    return [np.random.default_rng(np.random.SeedSequence(seed.entropy, spawn_key=(*seed.spawn_key, j)))
            for j in range(int(n))]


def _positive_int(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise InvalidParameterError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def check_workers(workers: Any) -> int:
    """``workers`` as a positive int, or :class:`~graspkit.errors.InvalidParameterError`."""
    return _positive_int("workers", workers)


def _init_worker(token: str, shared: Any) -> None:
    _SHARED.clear()
    _SHARED[token] = shared


def _call_pooled(fn: Callable[[Any, Any], Any], token: str, task: Any) -> Any:
    return fn(_SHARED[token], task)


def _call_dask(fn: Callable[[Any, Any], Any], shared: Any, chunk: list[Any]) -> list[Any]:
    return [fn(shared, task) for task in chunk]


def _identity(obj: Any) -> Any:
    return obj


def _serial(fn: Callable, shared: Any, tasks: Sequence, todo: list[int], finish: Callable) -> None:
    for i in todo:
        finish(i, fn(shared, tasks[i]))


def _mp_context(fn: Callable) -> multiprocessing.context.BaseContext:
    """``forkserver`` where there is one (workers fork from a server that has imported graspkit once),
    else ``spawn``; never plain ``fork`` (unsafe with threads).  Both need picklable tasks."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    ctx = multiprocessing.get_context("forkserver")
    mod = getattr(fn, "__module__", None)
    ctx.set_forkserver_preload([__name__] + ([mod] if mod and mod != "__main__" else []))
    return ctx


def _processes(fn: Callable, shared: Any, tasks: Sequence, todo: list[int], finish: Callable, *, workers: int,
               retries: int) -> None:
    try:
        # fail early, with a message, rather than in a worker (the pool pickles them itself)
        pickle.dumps(shared, protocol=pickle.HIGHEST_PROTOCOL)
        pickle.dumps(fn, protocol=pickle.HIGHEST_PROTOCOL)
    except (pickle.PicklingError, AttributeError, TypeError) as exc:
        raise InvalidParameterError(
            f"the task function and its shared inputs must be picklable for workers > 1 (module-level "
            f"functions, no lambdas or closures): {exc}") from None
    token = uuid.uuid4().hex
    ctx = _mp_context(fn)
    pending = list(todo)
    fruitless = 0  # pool breaks in a row with no task finished
    while pending:
        pool = ProcessPoolExecutor(max_workers=min(workers, len(pending)), mp_context=ctx,
                                   initializer=_init_worker, initargs=(token, shared))
        futures = {pool.submit(_call_pooled, fn, token, tasks[i]): i for i in pending}
        finished: set[int] = set()
        broken = False
        try:
            waiting = set(futures)
            while waiting and not broken:
                done, waiting = wait(waiting, return_when=FIRST_COMPLETED)
                for f in done:
                    if isinstance(f.exception(), BrokenProcessPool):
                        broken = True
                        continue
                    finish(futures[f], f.result())
                    finished.add(futures[f])
            if broken:  # results that arrived before the pool broke are kept
                for f in waiting:
                    if f.done() and not f.exception():
                        finish(futures[f], f.result())
                        finished.add(futures[f])
        finally:
            pool.shutdown(wait=not broken, cancel_futures=True)
        pending = [i for i in pending if i not in finished]
        fruitless = 0 if finished else fruitless + 1
        if broken and fruitless > retries:
            raise BrokenProcessPool(f"a worker process died {fruitless} times in a row with no task finished "
                                    f"({len(pending)} tasks left); a task probably kills its worker")


@contextlib.contextmanager
def _dask_client(scheduler: Any, workers: int) -> Iterator[Any]:
    try:
        from dask import distributed
    except ImportError as exc:
        raise MissingDependencyError(
            f"scheduler={scheduler!r} needs Dask: pip install 'graspkit[distributed]' ({exc})") from None
    if isinstance(scheduler, distributed.Client):
        yield scheduler
        return
    if not isinstance(scheduler, str) or not scheduler.strip():
        raise InvalidParameterError(
            f"scheduler must be None, 'local', an address such as 'tcp://host:8786' or a dask.distributed.Client, "
            f"got {scheduler!r}")
    with contextlib.ExitStack() as stack:
        if scheduler.strip().lower() == "local":
            cluster = stack.enter_context(distributed.LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None))
            client = stack.enter_context(distributed.Client(cluster))
        else:
            client = stack.enter_context(distributed.Client(scheduler.strip()))
        yield client


def _dask(fn: Callable, shared: Any, tasks: Sequence, todo: list[int], finish: Callable, *, client: Any,
          retries: int, chunksize: int) -> None:
    from dask.distributed import as_completed

    token = uuid.uuid4().hex[:12]
    name = getattr(fn, "__name__", "task")
    # ``shared`` as a task (not scattered data): a lost copy is recomputed from the graph.
    shared_f = client.submit(_identity, shared, key=f"graspkit-shared-{token}", pure=False)
    chunks = [todo[j:j + chunksize] for j in range(0, len(todo), chunksize)]
    futures = {client.submit(_call_dask, fn, shared_f, [tasks[i] for i in c], key=f"graspkit-{name}-{token}-{c[0]}",
                             pure=False, retries=retries): c for c in chunks}
    try:
        for f, results in as_completed(list(futures), with_results=True):
            for i, result in zip(futures[f], results):
                finish(i, result)
            f.release()
    finally:
        client.cancel([*futures, shared_f])


def run_tasks(
    fn: Callable[[Any, Any], Any],
    tasks: Sequence[Any],
    *,
    shared: Any = None,
    keys: Sequence[str] | None = None,
    workers: int = 1,
    scheduler: Any = None,
    retries: int = 2,
    chunksize: int = 1,
    journal: Any = None,
    resume: bool = False,
    fingerprint: str = "",
    encode: Callable[[Any], Any] | None = None,
    decode: Callable[[Any], Any] | None = None,
    progress: bool = False,
    desc: str | None = None,
    unit: str = "task",
    on_done: Callable[[int, Any], None] | None = None,
) -> list[Any]:
    """``[fn(shared, task) for task in tasks]``, on the executor chosen by ``workers`` / ``scheduler``.

    Parameters
    ----------
    fn : callable
        ``fn(shared, task) -> result``; a module-level function when it runs in other processes.
    tasks : sequence
        One small, picklable description per task (with its own seed or deterministic key).
    shared : object, optional
        The large input every task reads (models, meshes, parameters): sent once per worker.
    keys : sequence of str, optional
        Unique, stable task names for the journal (default: the task indices).
    workers : int
        1: this process.  N > 1: N local processes (or the size of ``scheduler="local"``).
    scheduler : None, str or dask.distributed.Client
        A Dask scheduler address (``"tcp://host:8786"``), ``"local"`` or a client.
    retries : int
        Dask: reruns of a task that raised.  Process pool: pool breaks in a row without progress
        that are tolerated.
    chunksize : int
        Dask: tasks per Dask task.  Larger chunks divide the scheduler's per-task cost; a lost
        worker then loses its whole running chunk.
    journal : path-like, optional
        Append-only JSONL: one line per finished task, written as it finishes.
    resume : bool
        Skip the tasks already in ``journal`` (their results are read back through ``decode``).
    fingerprint : str
        What the results depend on besides the key; a journal of another fingerprint is not resumed.
    encode, decode : callable, optional
        Result to JSON value and back (default: the identity).  ``decode(encode(r))`` must equal ``r``.
    progress : bool
        A tqdm bar counting finished tasks (of all workers).
    desc, unit : str
        Label and unit of the bar.
    on_done : callable, optional
        ``on_done(index, result)``, called in this process as each task finishes (an outer progress
        bar, a log line); not called for the tasks read back from the journal.

    Returns
    -------
    list
        The results, in the order of ``tasks``.

    Raises
    ------
    InvalidParameterError
        Bad ``workers``, ``retries`` or ``keys``; unpicklable inputs for worker processes.
    MissingDependencyError
        A ``scheduler`` without Dask installed.
    """
    from tqdm.auto import tqdm

    workers = check_workers(workers)
    if isinstance(retries, bool) or not isinstance(retries, (int, np.integer)) or retries < 0:
        raise InvalidParameterError(f"retries must be a non-negative integer, got {retries!r}")
    chunks = _positive_int("chunksize", chunksize)
    tasks = list(tasks)
    n = len(tasks)
    names = [str(i) for i in range(n)] if keys is None else [str(k) for k in keys]
    if len(names) != n or len(set(names)) != n:
        raise InvalidParameterError(f"keys must be {n} unique names (one per task), got {len(names)} "
                                    f"({len(set(names))} unique)")
    enc = encode or _identity
    dec = decode or _identity
    results: list[Any] = [None] * n
    with contextlib.ExitStack() as stack:
        jr = stack.enter_context(Journal(journal, fingerprint=fingerprint, resume=resume)) if journal else None
        todo = []
        for i, k in enumerate(names):
            if jr is not None and k in jr.done:
                results[i] = dec(jr.done[k])
            else:
                todo.append(i)
        bar = stack.enter_context(tqdm(total=n, initial=n - len(todo), disable=not progress, desc=desc, unit=unit))

        def finish(i: int, result: Any) -> None:
            results[i] = result
            if jr is not None:
                jr.append(names[i], enc(result))
            bar.update(1)
            if on_done is not None:
                on_done(i, result)

        if not todo:
            return results
        if scheduler is not None:
            client = stack.enter_context(_dask_client(scheduler, workers))
            _dask(fn, shared, tasks, todo, finish, client=client, retries=int(retries), chunksize=chunks)
        elif workers > 1 and len(todo) > 1:
            _processes(fn, shared, tasks, todo, finish, workers=workers, retries=int(retries))
        else:
            _serial(fn, shared, tasks, todo, finish)
    return results
