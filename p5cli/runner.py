"""Running an experiment's trials: in this process or in a pool of worker processes.

A trial is a top-level function of one picklable task (a dict holding the plant
parameters, the trial's own seed and its settings) that builds its own plant, so results
depend on the task alone, never on which worker ran it or in what order.  Results come
back in task order.
"""

from __future__ import annotations

import multiprocessing as mp
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any, Callable, Sequence


def run_tasks(fn: Callable[[dict], Any], tasks: Sequence[dict], workers: int = 1,
              progress: Callable[[int], None] | None = None) -> list[Any]:
    """``[fn(t) for t in tasks]``, on ``workers`` processes when > 1; ``progress(1)`` per
    finished task."""
    if workers <= 1 or len(tasks) <= 1:
        out = []
        for t in tasks:
            out.append(fn(t))
            if progress:
                progress(1)
        return out
    results: list[Any] = [None] * len(tasks)
    # spawn: a fresh interpreter per worker, so no PyBullet state or thread is inherited
    with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn")) as pool:
        futures = {pool.submit(fn, t): i for i, t in enumerate(tasks)}
        for fut in as_completed(futures):
            results[futures[fut]] = fut.result()
            if progress:
                progress(1)
    return results
