"""The Ray adapter: one Ray task per trial, results streamed back as they finish (``ray.wait``).

A trial whose worker process or node dies is re-run by Ray (``max_retries``); a trial that
raises is not (the same seeds would raise again) and its error reaches the caller as raised.
``ray`` is imported here only (``pip install 'cerlp-vln[cluster]'``).
"""

from __future__ import annotations

from typing import Any, Callable, Iterator

from cerlp_vln.errors import CerlpError


def require_ray():
    try:
        import ray
    except ImportError:
        raise CerlpError("--backend ray needs Ray: pip install 'cerlp-vln[cluster]' (or pip install ray)") from None
    return ray


def _trial(fn: Callable[[Any], Any], init: Callable[[], None], task: Any) -> Any:
    init()
    return fn(task)


def ray_results(fn: Callable[[Any], Any], items: list[tuple[int, Any]], backend,
                init: Callable[[], None] = lambda: None) -> Iterator[tuple[int, Any]]:
    """``(index, fn(task))`` per item from Ray tasks (``init()`` first, in the worker); starts (and stops) a local Ray instance of
    ``backend.workers`` CPUs unless Ray is already initialised or ``backend.address`` names a cluster."""
    ray = require_ray()
    started = False
    if not ray.is_initialized():
        try:
            if backend.address:
                ray.init(address=backend.address, log_to_driver=False)
            else:
                # "local": a new instance of its own, even where a head started with `ray start` runs
                # (ray.init() would join that one, and refuse num_cpus for it).
                ray.init(address="local", num_cpus=backend.workers, include_dashboard=False, log_to_driver=False)
        except ConnectionError as exc:
            raise CerlpError(f"--ray-address {backend.address}: no Ray cluster there ({exc})") from None
        started = True
    remote = ray.remote(num_cpus=1, max_retries=backend.max_retries, retry_exceptions=False)(_trial)
    fn_ref = ray.put(fn)
    pending = {remote.remote(fn_ref, init, task): i for i, task in items}
    try:
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                i = pending.pop(ref)
                try:
                    result = ray.get(ref)
                except ray.exceptions.RayTaskError as exc:
                    cause = getattr(exc, "cause", None)
                    raise (cause if isinstance(cause, BaseException) else exc) from None
                yield i, result
    finally:
        for ref in pending:          # Ctrl-C or an error: the trials not yet done are dropped
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()
