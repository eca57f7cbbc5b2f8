"""Worker processes for the per-cell loops (fields of view, block visibility, training data).

Every parallel sum or map in the project splits its cells into contiguous chunks whose results
are combined by an order-free operation (addition, concatenation in chunk order), so results never
depend on the number of processes.  The count comes from an argument, else ``$SYNTH_WORKERS``,
else 1.
"""

from __future__ import annotations

import os

_SHARED: dict[int, object] = {}


def resolve_workers(workers: int | None = None) -> int:
    """The process count: ``workers``, else ``$SYNTH_WORKERS``, else 1."""
    if workers is None:
        workers = int(os.environ.get("SYNTH_WORKERS", "1"))
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    return workers


def process_pool(workers: int):
    """A new pool of ``workers`` processes: forked, or from a fork server once torch (whose
    threads make a plain fork unsafe) is loaded."""
    import multiprocessing as mp
    import sys

    return mp.get_context("forkserver" if "torch" in sys.modules else "fork").Pool(workers)


def shared_pool(workers: int):
    """The pool of ``workers`` processes kept for the life of the process (started on first use,
    terminated at exit), so repeated calls do not pay the start-up again."""
    pool = _SHARED.get(workers)
    if pool is None:
        import atexit

        pool = _SHARED[workers] = process_pool(workers)
        atexit.register(pool.terminate)
    return pool


def is_started(workers: int) -> bool:
    """Whether :func:`shared_pool` has started its pool of ``workers`` processes."""
    return workers in _SHARED
