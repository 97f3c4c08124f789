"""The safety layer between any local planner and the motors:
planner -> velocity smoother -> collision monitor -> base, with recovery when the monitor
holds the robot at zero. One object per robot, called once per tick with the scan the
planner saw (``Navigator.tick``; the BARN evaluator's loop, which drives planners directly)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cerlp_vln.embodiment import Body, Limits
from cerlp_vln.planning.command import safe_command
from cerlp_vln.planning.safety.config import SafetyConfig
from cerlp_vln.planning.safety.monitor import check_command, footprint_along_arc, scan_points
from cerlp_vln.planning.safety.recovery import RecoveryBehaviour
from cerlp_vln.planning.safety.smoother import smooth
from cerlp_vln.scan import Scan

MOVING = 1e-3   # |v| m/s or |w| rad/s above this: the planner asked to move


@dataclass(frozen=True)
class SafetyStatus:
    action: str                  # none | approach | slowdown | stop | recovery:backup | recovery:spin
    scale: float                 # what the monitor let through of the smoothed command
    time_to_collision_s: float   # of the smoothed command on its arc (inf: clear within the horizon)
    recovering: bool
    recovered: bool              # a recovery ended on this tick: the high level may choose again
    recoveries: int              # started so far in this episode
    cmd: tuple[float, float] = (0.0, 0.0)   # what was sent
    margin_m: float = 0.0                   # the monitor's footprint margin and horizon, for pictures
    horizon_s: float = 1.0

    def swept_footprint(self, body: Body) -> np.ndarray:
        """(n, 5, 2) outlines of the footprint along the sent command's arc (base frame), computed
        only when a picture wants them: nothing on the 10 Hz path."""
        return footprint_along_arc(self.cmd, body, self.margin_m, self.horizon_s)

    def to_dict(self) -> dict:
        ttc = None if math.isinf(self.time_to_collision_s) else round(self.time_to_collision_s, 3)
        return {"action": self.action, "scale": round(self.scale, 4), "time_to_collision_s": ttc,
                "recovering": self.recovering, "recovered": self.recovered, "recoveries": self.recoveries}


class SafetyLayer:
    def __init__(self, cfg: SafetyConfig, body: Body, limits: Limits):
        self.cfg, self.body, self.limits = cfg, body, limits
        self.recovery = RecoveryBehaviour(cfg.recovery)

    def reset(self) -> None:
        """A new episode."""
        self.recovery.reset()

    def reset_recovery(self) -> None:
        """Nothing to recover from (no goal, or reached): end a recovery, keep the episode's count."""
        count = self.recovery.count
        self.recovery.reset()
        self.recovery.count = count

    def filter(self, cmd: tuple[float, float], scan: Scan, velocity: tuple[float, float], time_s: float,
               dt_s: float) -> tuple[tuple[float, float], SafetyStatus]:
        """The command to send instead of ``cmd`` (the planner's), and what was done to it."""
        px, py = scan_points(scan)
        mon = self.cfg.collision_monitor
        rec = self.recovery
        rec.advance_odometry(velocity, dt_s)
        if rec.active:
            raw = rec.command(time_s, velocity, dt_s, scan, self.limits.w_max)
            res = check_command(raw, px, py, self.body, mon, zones=False)
            if res.scale < rec.cfg.blocked_scale and rec.active:
                if rec.phase == "backup":      # the rear is blocked: turn instead
                    rec.to_spin(scan)
                    raw = rec.command(time_s, velocity, dt_s, scan, self.limits.w_max)
                    res = check_command(raw, px, py, self.body, mon, zones=False)
                if res.scale < rec.cfg.blocked_scale:
                    raw = rec.stop()
            action = f"recovery:{rec.phase}" if rec.active else "recovery:done"
            return self._result(raw, res, action, rec.active, rec.finished)
        smoothed = smooth(cmd, velocity, self.limits, dt_s, self.cfg.velocity_smoother)
        res = check_command(smoothed, px, py, self.body, mon)
        wanted = abs(smoothed[0]) > MOVING or abs(smoothed[1]) > MOVING
        asked = abs(cmd[0]) > MOVING or abs(cmd[1]) > MOVING
        if rec.observe(time_s, wanted, res.scale) | rec.stalled(time_s, asked):   # both keep their clocks
            rec.start(time_s)
        return self._result(smoothed, res, res.action, False, False)

    def _result(self, cmd: tuple[float, float], res, action: str, recovering: bool, recovered: bool):
        """The scaled command, made finite and within the limits, and its status."""
        out = safe_command((cmd[0] * res.scale, cmd[1] * res.scale), self.limits.v_max, self.limits.w_max)
        mon = self.cfg.collision_monitor
        return out, SafetyStatus(action, res.scale, res.time_to_collision_s, recovering, recovered,
                                 self.recovery.count, out, mon.footprint_margin_m, mon.time_before_collision)

