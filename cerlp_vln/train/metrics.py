"""Training curves: a CSV file (always) and a rerun recording (optional; rerun imported only here).

Metric names are hierarchical as in cleanrl (``charts/episodic_return``, ``losses/qf1_loss``);
in rerun they become scalar entities under ``train/``.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Protocol


class MetricSink(Protocol):
    def log(self, env_step: int, row: dict[str, float]) -> None: ...

    def close(self) -> None: ...


class CsvMetrics:
    """One row per log call; fixed columns. On resume, rows logged after the checkpoint are dropped,
    so the file matches the restored state (they would be logged again)."""

    def __init__(self, path: str | Path, columns: list[str], resume_from_step: int | None = None,
                 step_column: str = "env_step"):
        self.path = Path(path)
        self.step_column = step_column
        self.columns = [step_column, *columns]
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if resume_from_step is not None and self.path.is_file():
            with self.path.open(newline="") as f:
                rows = [r for r in csv.DictReader(f) if int(r[step_column]) <= resume_from_step]
            with self.path.open("w", newline="") as f:
                w = csv.DictWriter(f, self.columns, extrasaction="ignore")
                w.writeheader()
                w.writerows(rows)
        elif not self.path.is_file() or resume_from_step is None:
            with self.path.open("w", newline="") as f:
                csv.DictWriter(f, self.columns).writeheader()
        self._f = self.path.open("a", newline="")
        self._w = csv.DictWriter(self._f, self.columns, extrasaction="ignore")

    def log(self, env_step: int, row: dict[str, float]) -> None:
        self._w.writerow({self.step_column: env_step, **{k: _fmt(v) for k, v in row.items()}})
        self._f.flush()

    def close(self) -> None:
        self._f.close()


def _fmt(v: float) -> str:
    return "" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.6g}"


class RerunMetrics:
    """Scalars to an ``.rrd`` file on the ``env_step`` timeline, entity ``train/<name>``."""

    def __init__(self, path: str | Path, run_name: str):
        import rerun as rr   # heavy, optional: only when asked for

        self.rr = rr
        self.rec = rr.RecordingStream("cerlp_vln_train", recording_id=run_name)
        self.rec.save(str(path))

    def log(self, env_step: int, row: dict[str, float]) -> None:
        self.rec.set_time("env_step", sequence=env_step)
        for k, v in row.items():
            if v is not None and math.isfinite(v):
                self.rec.log(f"train/{k}", self.rr.Scalars(float(v)))

    def close(self) -> None:
        self.rec.flush()
