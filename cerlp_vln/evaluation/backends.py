"""Where an evaluation's trials run: this process, a local process pool, or a Ray cluster.

Each backend takes a module-level function and ``(index, task)`` pairs and yields ``(index,
result)`` as trials finish, in whatever order they finish; callers put rows back in task order,
so the same seeds give the same rows whatever the backend, the worker count or the order.

Ray lives behind ``evaluation/ray_backend.py`` and is imported only when ``--backend ray`` asks.
"""

from __future__ import annotations

import os
import signal
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Iterator

from cerlp_vln.errors import InputError

BACKENDS = ("local", "ray")


@dataclass(frozen=True)
class Backend:
    """``local``: ``workers`` processes (this one when 1); ``ray``: one Ray task per trial on the
    cluster at ``address`` (None: a local Ray instance of ``workers`` CPUs, started and stopped here)."""

    kind: str = "local"
    workers: int = 1
    address: str | None = None
    max_retries: int = 3        # Ray: re-runs of a trial whose worker died (not of one that raised)

    def __post_init__(self) -> None:
        if self.kind not in BACKENDS:
            raise InputError(f"--backend must be one of {', '.join(BACKENDS)}, got {self.kind!r}")
        if isinstance(self.workers, bool) or not isinstance(self.workers, int) or self.workers < 1:
            raise InputError(f"--workers must be an integer >= 1, got {self.workers!r}")
        if self.address is not None and self.kind != "ray":
            raise InputError("--ray-address needs --backend ray")

    def describe(self) -> str:
        if self.kind == "ray":
            return f"ray ({self.address or f'local, {self.workers} CPUs'})"
        return f"{self.workers} worker{'s' if self.workers > 1 else ''}"


def init_worker(numba_threads: bool = True) -> None:
    """One trial per core: libraries keep to one thread each; Ctrl-C is the parent's to handle."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    if numba_threads:
        import numba

        numba.set_num_threads(1)
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:
        pass


def _pool_init() -> None:
    # A terminal's Ctrl-C reaches the whole process group: the workers leave it to the parent,
    # which keeps the rows done so far and ends them.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    init_worker()


def _indexed(job: tuple[Callable, int, Any]) -> tuple[int, Any]:
    fn, i, task = job
    return i, fn(task)


def run_indexed(fn: Callable[[Any], Any], items: Iterable[tuple[int, Any]], backend: Backend
                ) -> Iterator[tuple[int, Any]]:
    """``(index, fn(task))`` for every ``(index, task)``, as they finish."""
    items = list(items)
    if not items:
        return
    if backend.kind == "ray":
        from cerlp_vln.evaluation.ray_backend import ray_results

        yield from ray_results(fn, items, backend, init_worker)
        return
    if backend.workers <= 1 or len(items) == 1:
        import numba

        threads = numba.get_num_threads()
        init_worker()
        try:
            for i, task in items:
                yield i, fn(task)
        finally:
            numba.set_num_threads(threads)
        return
    import multiprocessing as mp

    # spawn: MuJoCo's GL context and numba's threads do not survive a fork.
    pool = mp.get_context("spawn").Pool(min(backend.workers, len(items)), initializer=_pool_init)
    try:
        yield from pool.imap_unordered(_indexed, [(fn, i, t) for i, t in items])
        pool.close()
    finally:
        pool.terminate()   # Ctrl-C or an error: end the workers now, not after their trials
        pool.join()
