"""Run independent, seeded tasks on one core, many cores or a Dask cluster.

>>> from graspkit.parallel import run_tasks, task_seeds
>>> def draw(scale, seed):
...     import numpy as np
...     return float(np.random.default_rng(seed).normal(scale=scale))
>>> a = run_tasks(draw, task_seeds(0, 4), shared=2.0)                     # this process
>>> b = run_tasks(draw, task_seeds(0, 4), shared=2.0, workers=2)          # doctest: +SKIP
>>> c = run_tasks(draw, task_seeds(0, 4), shared=2.0, scheduler="tcp://host:8786")  # doctest: +SKIP

``a``, ``b`` and ``c`` are equal: a task's result depends on its own seed, never on where it ran.
Results stream to an append-only JSONL journal (``journal=``) as tasks finish, and ``resume=True``
skips the tasks already in it.  See ``docs/scaling.md``.
"""

from .executor import check_workers, run_tasks, task_rngs, task_seeds
from .journal import Journal, read_journal

__all__ = ["run_tasks", "task_seeds", "task_rngs", "check_workers", "Journal", "read_journal"]
