"""The high level in a thread of its own, so that the control tick never waits for a model.

The tick hands the worker the frames, pose and scan of a decision (``submit``) and goes on; the
worker runs ``HighLevelPlanner.step_views`` and leaves the result, stamped with when it was asked
for and how long it took, for the tick to pick up (``poll``). One decision at a time: the tick asks
for the next when it has taken the last (the Navigator's ``DecisionTiming``). The episode map is
shared: the planner keeps it behind a lock that the tick never waits on (``HighLevelPlanner.observe``).
Torch releases the GIL in its kernels, so a CLIP forward pass here leaves the tick its time slices.
"""

from __future__ import annotations

import queue
import threading
import time
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Decided:
    """A finished decision: the step (or what it raised), its job's stamp, its wall time."""

    step: Any
    error: BaseException | None
    generation: int
    latency_s: float


class DecisionWorker:
    def __init__(self, high_level):
        self.high_level = high_level
        self._jobs: queue.Queue = queue.Queue(maxsize=1)
        self._done: Decided | None = None
        self._lock = threading.Lock()
        self.busy = False
        self._thread = threading.Thread(target=self._run, name="cerlp-decisions", daemon=True)
        self._thread.start()

    def submit(self, generation: int, *args) -> None:
        """Decide on ``args`` (``step_views``' arguments) beside the caller; ``generation`` comes back
        with the result, so one asked for before a new instruction can be told apart."""
        self.busy = True
        self._jobs.put_nowait((generation, args))

    def poll(self) -> Decided | None:
        """The finished decision, once (None while it runs, or when none was asked for)."""
        with self._lock:
            done, self._done = self._done, None
        return done

    def close(self) -> None:
        self._jobs.put(None)
        self._thread.join(timeout=10.0)

    def _run(self) -> None:
        while (job := self._jobs.get()) is not None:
            generation, args = job
            t0 = time.perf_counter()
            step, error = None, None
            try:
                step = self.high_level.step_views(*args)
            except Exception as exc:  # noqa: BLE001 (handed to the tick, which stops the robot and says why)
                error = exc
            with self._lock:
                self._done = Decided(step, error, generation, time.perf_counter() - t0)
                self.busy = False
