"""What one tick produces, as plain data: the recorder logs it, replay reads it back."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cerlp_vln.errors import InputError
from cerlp_vln.scan import Scan

REGIONS = ("left", "center", "right")   # the paper's three image regions, in logged order


@dataclass
class TickRecord:
    """Everything worth seeing of one tick (frames: world REP-103, base, camera optical)."""

    tick: int
    sim_time_s: float
    pose_world: np.ndarray                    # (3,) x, y, yaw of the base
    cmd: tuple[float, float]                  # commanded (v m/s, w rad/s)
    velocity: tuple[float, float] = (0.0, 0.0)  # measured (v, w)
    scan: Scan | None = None
    goal_world: np.ndarray | None = None      # (2,) current goal of the local planner
    region_scores: np.ndarray | None = None   # (3,) left, center, right, when the high level ran
    decision: str | None = None               # the high level's decision, as text
    decision_values: tuple[float, float, int, bool] | None = None  # theta_cmd_rad, d_cmd_m, best region index, stop
    images: dict[str, np.ndarray] = field(default_factory=dict)   # camera -> RGB uint8
    depths: dict[str, np.ndarray] = field(default_factory=dict)   # camera -> metric depth (m)
    segmentation: dict[str, np.ndarray] = field(default_factory=dict)  # camera -> object ids (simulation)
    timings_ms: dict[str, float] = field(default_factory=dict)    # stage -> milliseconds
    safety: Any = None                        # SafetyStatus of the tick (None: no safety layer)
    map_view: Any = None                      # mapping.view.MapView at decisions of the explore policy
    people_world: np.ndarray | None = None    # (P, 3) x, y, radius of the walking people (None: nobody walks)


@dataclass(frozen=True)
class EpisodeSummary:
    """The keys `run --json` and `replay --json` print."""

    outcome: str            # reached | wrong_object | collision | timeout | truncated (log ended early)
    steps: int
    sim_time_s: float
    path_length_m: float
    scorer: str
    log: str
    # Per target of the instruction, in order: {text, class, outcome, time_s, path_m} (time and path
    # of its own leg; ``outcome`` above is reached only if every one is). Empty: not recorded.
    targets: tuple[dict, ...] = ()

    def to_dict(self) -> dict:
        d = {"outcome": self.outcome, "steps": self.steps, "sim_time_s": round(self.sim_time_s, 3),
             "path_length_m": round(self.path_length_m, 3), "scorer": self.scorer, "log": self.log}
        return {**d, "targets": [dict(t) for t in self.targets]} if self.targets else d


@dataclass
class EpisodeTrace:
    """What the episode picture draws, from a live recorder or from a log read back (world frame)."""

    poses_world: np.ndarray                   # (n, 3) x, y, yaw of every tick
    sim_time_s: np.ndarray                    # (n,)
    decisions: np.ndarray                     # (m, 7) x, y, yaw, theta_cmd_rad, d_cmd_m, s_max, stop per decision
    outcome: str = ""                         # EpisodeSummary.outcome ("" while running)
    instruction: str = ""
    scene: dict = field(default_factory=dict)   # the log's "scene" document (room seed, target, ...)
    robot: str = ""
    people: np.ndarray | None = None          # (n, P, 3) x, y, radius of the walking people per tick (None: nobody)
    targets: tuple = ()                       # EpisodeSummary.targets (an errand: one colour per leg)

    @staticmethod
    def decision_row(pose_world, theta_cmd_rad: float, d_cmd_m: float, s_max: float, stop: bool) -> list[float]:
        return [float(pose_world[0]), float(pose_world[1]), float(pose_world[2]), float(theta_cmd_rad),
                float(d_cmd_m), float(s_max), float(stop)]


def path_length_m(poses_world: np.ndarray) -> float:
    """Length of the (n, 2+) polyline of base positions."""
    if len(poses_world) < 2:
        return 0.0
    return float(np.sum(np.linalg.norm(np.diff(np.asarray(poses_world)[:, :2], axis=0), axis=1)))


MAX_TARGETS = 64     # an errand's targets in a log's summary: more is a damaged (or hostile) file


def summary_targets(rows, source) -> tuple[dict, ...]:
    """The summary's per-target rows, checked (a log is untrusted): a list of at most
    ``MAX_TARGETS`` objects of text, class, outcome (short strings) and time_s, path_m (finite
    numbers), else an InputError naming the file."""
    keys = {"text": str, "class": (str, type(None)), "outcome": str, "time_s": (int, float), "path_m": (int, float)}
    ok = isinstance(rows, list) and len(rows) <= MAX_TARGETS and all(
        isinstance(r, dict) and set(r) == set(keys) and all(isinstance(r[k], t) and not isinstance(r[k], bool)
                                                          for k, t in keys.items())
        and all(len(r[k]) <= 200 for k in ("text", "outcome")) and (r["class"] is None or len(r["class"]) <= 200)
        and all(math.isfinite(r[k]) and r[k] >= 0 for k in ("time_s", "path_m")) for r in rows)
    if not ok:
        raise InputError(f"{source}: the summary's 'targets' is damaged (a list of at most {MAX_TARGETS} "
                         "{text, class, outcome, time_s, path_m} rows)")
    return tuple(dict(r) for r in rows)
