"""What one tick produces, as plain data: the recorder logs it, replay reads it back."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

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

    def to_dict(self) -> dict:
        return {"outcome": self.outcome, "steps": self.steps, "sim_time_s": round(self.sim_time_s, 3),
                "path_length_m": round(self.path_length_m, 3), "scorer": self.scorer, "log": self.log}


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

    @staticmethod
    def decision_row(pose_world, theta_cmd_rad: float, d_cmd_m: float, s_max: float, stop: bool) -> list[float]:
        return [float(pose_world[0]), float(pose_world[1]), float(pose_world[2]), float(theta_cmd_rad),
                float(d_cmd_m), float(s_max), float(stop)]


def path_length_m(poses_world: np.ndarray) -> float:
    """Length of the (n, 2+) polyline of base positions."""
    if len(poses_world) < 2:
        return 0.0
    return float(np.sum(np.linalg.norm(np.diff(np.asarray(poses_world)[:, :2], axis=0), axis=1)))
