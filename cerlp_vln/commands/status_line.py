"""One line that updates in place while an episode runs (time, decision, S_max, distance driven).

Plain ``\\r`` + erase-to-end-of-line, written only when the stream is a terminal: a pipe or a file
gets nothing (the final summary says it all there).
"""

from __future__ import annotations

import math
import shutil
import sys
import time
from typing import TextIO

import numpy as np


class StatusLine:
    def __init__(self, stream: TextIO | None = None, max_time_s: float | None = None, min_interval_s: float = 0.1):
        self.stream = stream if stream is not None else sys.stdout
        self.enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self.max_time_s = max_time_s
        self.min_interval_s = min_interval_s
        self.driven_m = 0.0
        self.decisions = 0
        self.s_max: float | None = None
        self.decision = ""
        self.target = ""
        self._last_pose: np.ndarray | None = None
        self._last_write = -math.inf
        self._shown = False

    def update(self, t_s: float, pose_world: np.ndarray, out) -> None:
        """Account for one tick (``app.episode`` progress callback); redraw at most every min_interval_s."""
        pose = np.asarray(pose_world, dtype=float)
        if self._last_pose is not None:
            self.driven_m += float(np.hypot(*(pose[:2] - self._last_pose[:2])))
        self._last_pose = pose.copy()
        self.target = getattr(out, "target", "") or self.target
        hl = getattr(out, "high_level", None)
        if hl is not None:
            self.decisions += 1
            self.s_max = float(np.max(hl.scores.scores))
            c = hl.command
            self.decision = "STOP" if hl.reached else f"{c.best_region} {math.degrees(c.theta_cmd_rad):+.0f} deg, d {c.d_cmd_m:.1f} m"
        now = time.monotonic()
        if self.enabled and (hl is not None or now - self._last_write >= self.min_interval_s):
            self._last_write = now
            self._write(self.text(t_s))

    def text(self, t_s: float) -> str:
        total = f"/{self.max_time_s:.0f}" if self.max_time_s else ""
        s_max = "-" if self.s_max is None else f"{self.s_max:.2f}"
        target = f"target {self.target} | " if self.target else ""
        return (f"t {t_s:5.1f}{total} s | {target}decision {self.decisions}: {self.decision or '-'} | S_max {s_max} | "
                f"driven {self.driven_m:.2f} m")

    def _write(self, text: str) -> None:
        width = shutil.get_terminal_size((100, 20)).columns - 1
        self.stream.write("\r" + text[:width] + "\x1b[K")
        self.stream.flush()
        self._shown = True

    def close(self) -> None:
        """Erase the line (the summary follows)."""
        if self.enabled and self._shown:
            self.stream.write("\r\x1b[K")
            self.stream.flush()
            self._shown = False
