"""The DWA teacher: the product's own DWA + A* (``planning.dwa``) as the expert DAgger copies.

The privileged experts (``expert``, ``pose_field``) plan on the whole true world: near a wall
they turn towards a gap the student has never seen, so their actions there are not a function of
what the student observes, and the student plateaus below them (docs/training.md). This teacher
sees exactly what the student is given: the (degraded) scan of every step, accumulated in the
run-time costmap with its A* path (``planning.global_path.PathFollower``), and picks its command
by DWA's rollouts of the current scan. Given the path's lookahead point as its goal (goal mode
``scan_path``, the run-time ``dclp-path``), the student sees what the teacher's choice depends on,
all but the path's exact window.

One ``DwaPlanner`` per environment, fed once per control period (``observe``) and asked once
(``actions``): its escape manoeuvre keeps state across periods, as at run time.
"""

from __future__ import annotations

import numpy as np

from cerlp_vln.embodiment import Body, Limits
from cerlp_vln.geometry import se2_to_base
from cerlp_vln.planning.base import PlannerInput
from cerlp_vln.planning.dwa.planner import DwaPlanner, load_dwa_cfg
from cerlp_vln.scan import Scan, ScanGrid

BODY_HEIGHT_M = 0.4      # the 2D simulator's bodies (``SimVecEnv``); DWA does not read it


class DwaTeacher:
    """Per environment: a DWA planner on the scans that environment's student has been given."""

    def __init__(self, n_envs: int, grid: ScanGrid, dt_s: float, config: str = "dwa"):
        cfg = load_dwa_cfg(config)
        self.planners = [DwaPlanner(cfg) for _ in range(n_envs)]
        self.grid, self.dt_s = grid, float(dt_s)
        self.inputs: list[PlannerInput | None] = [None] * n_envs
        self.local: list[tuple[np.ndarray, np.ndarray | None]] = [(np.zeros(2), None)] * n_envs

    def reset(self, e: int) -> None:
        """A new episode in env ``e``: an empty costmap, no path, no escape under way."""
        self.planners[e].reset()
        self.inputs[e] = None

    def observe(self, ids: np.ndarray, ranges: np.ndarray, pose: np.ndarray, vel: np.ndarray, goal_world: np.ndarray,
                body: np.ndarray, limits: np.ndarray) -> None:
        """One control period's scans (k, beams) of envs ``ids`` into their costmaps; re-plans as DWA
        does. ``body`` (k, 3) [l_front, l_rear, half width], ``limits`` (k, 4) as ``BatchedWorld``."""
        for k, e in enumerate(np.asarray(ids)):
            lf, lr, hw = (float(x) for x in body[k])
            inp = PlannerInput(scan=Scan(self.grid, np.asarray(ranges[k], dtype=np.float32)),
                               goal_base=se2_to_base(pose[k], goal_world[k]), v_mps=float(vel[k, 0]),
                               w_radps=float(vel[k, 1]), body=Body(lf, lr, 2.0 * hw, BODY_HEIGHT_M),
                               limits=Limits(*(float(x) for x in limits[k, :4])), dt_s=self.dt_s,
                               pose_world=np.asarray(pose[k], dtype=float))
            p = self.planners[e]
            self.inputs[e] = inp
            self.local[e] = p.local_goal(inp, inp.scan.points_base())

    def path_points(self, ids: np.ndarray, pose: np.ndarray, distance_m: np.ndarray,
                    goal_world: np.ndarray) -> np.ndarray:
        """(k, 2) world frame: the point ``distance_m`` along each env's current A* path (the
        student's goal in ``scan_path`` mode, as ``dclp-path`` at run time); the goal where no path is."""
        out = np.asarray(goal_world, dtype=float).copy()
        for k, e in enumerate(np.asarray(ids)):
            p = self.planners[e].follower.point_along(pose[k], float(distance_m[k]))
            if p is not None:
                out[k] = p
        return out

    def actions(self) -> np.ndarray:
        """(n, 2) (v, w) each env's DWA aims at now (before the acceleration limit of one period)."""
        out = np.zeros((len(self.planners), 2))
        for e, (p, inp) in enumerate(zip(self.planners, self.inputs)):
            if inp is None or float(np.hypot(*inp.goal_base)) <= p.cfg.goal_tolerance_m:
                continue                      # at the goal: stand
            out[e] = p.steer(inp, *self.local[e])
        return out


__all__ = ["DwaTeacher"]
