"""Recovery for a robot the collision monitor holds at zero (Nav2's backup, then spin).

After ``recovery_after_s`` in which the planner asked to move and the monitor let less than
``blocked_scale`` of it through, the robot backs up ``backup_dist`` (as far as the monitor
allows: reversing checks the rear), then turns in place toward the most open direction of
the scan, all within ``time_allowance``; then the planner drives again and the caller is told
(``finished``), so the high level can choose another goal. With ``movement_time_allowance`` > 0
it also recovers when the planner asks to move and the robot, on odometry, stays within
``required_movement_radius`` for that long (Nav2's progress checker).
"""

from __future__ import annotations

import math

import numpy as np

from cerlp_vln.geometry import wrap_angle
from cerlp_vln.planning.safety.config import Recovery
from cerlp_vln.scan import Scan

OPEN_SECTOR_RAD = math.radians(30.0)   # "open" is judged on the mean range over this sector


def most_open_bearing(scan: Scan) -> float:
    """Bearing (rad, base frame) of the sector of the scan with the largest mean range."""
    a = scan.grid.angles()
    r = np.where(np.isfinite(scan.ranges), scan.ranges, 0.0)
    half = max(1, int(round(OPEN_SECTOR_RAD / 2 / scan.grid.angle_increment)))
    k = np.ones(2 * half + 1) / (2 * half + 1)
    wraps = scan.grid.fov_rad >= 2 * math.pi - 1e-6
    mean = np.convolve(np.r_[r[-half:], r, r[:half]], k, "valid") if wraps else np.convolve(r, k, "same")
    return float(a[int(np.argmax(mean))])


class RecoveryBehaviour:
    def __init__(self, cfg: Recovery):
        self.cfg = cfg
        self.reset()

    def reset(self) -> None:
        self.phase = "idle"          # idle | backup | spin
        self.blocked_since_s: float | None = None
        self.started_s = 0.0
        self.backed_m = 0.0
        self.turn_left_rad = 0.0
        self.finished = False        # set on the tick a recovery ends
        self.count = 0
        self.odom = (0.0, 0.0, 0.0)  # x, y, yaw (m, m, rad) dead-reckoned from the measured velocity
        self.anchor: tuple[float, float, float] | None = None   # x, y (m), time (s) of the last progress

    @property
    def active(self) -> bool:
        return self.phase != "idle"

    def observe(self, time_s: float, wanted: bool, scale: float) -> bool:
        """Whether to start recovering, given that the planner ``wanted`` to move and got ``scale``."""
        if not (wanted and scale < self.cfg.blocked_scale):
            self.blocked_since_s = None
            return False
        if self.blocked_since_s is None:
            self.blocked_since_s = time_s
        return time_s - self.blocked_since_s >= self.cfg.recovery_after_s

    def advance_odometry(self, velocity: tuple[float, float], dt_s: float) -> None:
        v, w = float(velocity[0]), float(velocity[1])
        x, y, yaw = self.odom
        self.odom = (x + v * math.cos(yaw) * dt_s, y + v * math.sin(yaw) * dt_s, yaw + w * dt_s)

    def stalled(self, time_s: float, asked: bool) -> bool:
        """Whether the planner ``asked`` to move now, and the robot has stayed within
        ``required_movement_radius`` for ``movement_time_allowance`` (never when that is 0). A
        dithering planner asks for zero now and then, so only moving on clears it."""
        if self.cfg.movement_time_allowance <= 0:
            return False
        x, y, _ = self.odom
        a = self.anchor
        if a is None or math.hypot(x - a[0], y - a[1]) > self.cfg.required_movement_radius:
            self.anchor = (x, y, time_s)
            return False
        return asked and time_s - a[2] >= self.cfg.movement_time_allowance

    def start(self, time_s: float) -> None:
        self.phase, self.started_s, self.backed_m, self.count = "backup", time_s, 0.0, self.count + 1
        self.blocked_since_s = None
        self.anchor = None           # progress is judged afresh after a recovery

    def command(self, time_s: float, velocity: tuple[float, float], dt_s: float, scan: Scan,
                w_max: float) -> tuple[float, float]:
        """This tick's recovery command (before the monitor), advancing the phases on odometry."""
        self.finished = False
        if time_s - self.started_s > self.cfg.time_allowance:
            return self.stop()
        if self.phase == "backup":
            self.backed_m += abs(float(velocity[0])) * dt_s
            if self.backed_m < self.cfg.backup_dist:
                return -self.cfg.backup_speed, 0.0
            self.to_spin(scan)
        self.turn_left_rad -= math.copysign(abs(float(velocity[1])) * dt_s, self.turn_left_rad)
        if abs(self.turn_left_rad) < math.radians(5.0):
            return self.stop()
        return 0.0, math.copysign(min(self.cfg.spin_speed, w_max), self.turn_left_rad)

    def to_spin(self, scan: Scan) -> None:
        """Backup done (or blocked): turn toward the most open direction."""
        self.phase = "spin"
        self.turn_left_rad = float(wrap_angle(most_open_bearing(scan)))

    def stop(self) -> tuple[float, float]:
        self.phase, self.finished = "idle", True
        return 0.0, 0.0
