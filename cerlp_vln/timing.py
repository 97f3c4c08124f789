"""The one timer of the benchmarks: median wall times after a warm-up."""

from __future__ import annotations

import statistics
import time
from typing import Callable


def interleaved_median_s(fns: list[Callable[[], object]], repeats: int, warmup: int = 1) -> list[float]:
    """Median seconds of each function, called in turn ``repeats`` times after ``warmup`` untimed
    rounds (JIT, caches): interleaved, so a change of load on a shared machine hits each alike."""
    for _ in range(warmup):
        for fn in fns:
            fn()
    times: list[list[float]] = [[] for _ in fns]
    for _ in range(repeats):
        for fn, t in zip(fns, times):
            t0 = time.perf_counter()
            fn()
            t.append(time.perf_counter() - t0)
    return [statistics.median(t) for t in times]


def median_s(fn: Callable[[], object], repeats: int, warmup: int = 3) -> float:
    """Median seconds of ``fn()`` over ``repeats`` calls, after ``warmup`` untimed ones."""
    return interleaved_median_s([fn], repeats, warmup)[0]
