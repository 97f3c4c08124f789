"""Collision monitor (Nav2's, for a rectangle): the commanded (v, w) followed on its arc against
the scan the planner saw.

``approach``: the footprint grown by ``footprint_margin_m`` is moved along the arc in
``simulation_time_step`` steps up to ``time_before_collision``. A return "collides" at the
first step where it is inside the grown footprint *and closer to it than at the step before*:
a return already inside the margin that the motion leaves (backing off a wall, driving
along it) does not block, one that the motion approaches does. With the first such step at
``t_c``, (v, w) are scaled together (the curvature kept) by ``t_c / time_before_collision``,
so the new command reaches the same point no sooner than ``time_before_collision``.
Turning in place sweeps the rectangle's corners on a circle, so a long rear is checked;
reversing checks the rear.

Approach alone lets a slow robot creep on forever (the scale shrinks with the distance); so
when the footprint's fastest point would touch a return within ``stop_distance_m`` of travel,
the command stops (ours; Nav2 leaves that to a stop polygon, which is not direction-aware).

``stop`` / ``slowdown`` zones: returns inside the footprint grown by the zone's margin
(at least ``min_points``) stop the robot, or cap the scale at ``slowdown_ratio``. The most
restrictive of approach and zones wins.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from cerlp_vln.embodiment import Body
from cerlp_vln.planning.safety.config import CollisionMonitor
from cerlp_vln.scan import Scan


MAX_HORIZON_S = 10.0   # a very slow command is followed this long at most


@numba.njit(cache=True, inline="always")
def _rect_distance(x, y, cx, hx, hy):
    """Signed distance (m) from (x, y) to the rectangle centred at (cx, 0) with half sides hx, hy."""
    qx = abs(x - cx) - hx
    qy = abs(y) - hy
    outside = math.sqrt(max(qx, 0.0) ** 2 + max(qy, 0.0) ** 2)
    return outside + min(max(qx, qy), 0.0)


@numba.njit(cache=True)
def first_contact_step(px, py, v, w, dt, n_steps, l_front, l_rear, half_width, margin):
    """First step k in 1..n_steps at which a point (base frame, at t = 0) enters the footprint
    grown by ``margin`` while getting closer to it, the robot moving on the arc of (v, w);
    ``n_steps + 1`` when none does."""
    cx = 0.5 * (l_front - l_rear)
    hx = 0.5 * (l_front + l_rear)
    n = px.shape[0]
    prev = np.empty(n)
    for i in range(n):
        prev[i] = _rect_distance(px[i], py[i], cx, hx, half_width)
    for k in range(1, n_steps + 1):
        th = w * k * dt
        if abs(w) < 1e-9:
            x, y = v * k * dt, 0.0
        else:
            x, y = v / w * math.sin(th), v / w * (1.0 - math.cos(th))
        c, s = math.cos(th), math.sin(th)
        for i in range(n):
            dx, dy = px[i] - x, py[i] - y
            d = _rect_distance(c * dx + s * dy, -s * dx + c * dy, cx, hx, half_width)
            if d < margin and d < prev[i] - 1e-9:
                return k
            prev[i] = d
    return n_steps + 1


def points_inside(px: np.ndarray, py: np.ndarray, body: Body, margin_m: float) -> int:
    """How many points lie inside the footprint grown by ``margin_m`` (at the current pose)."""
    cx, hx = 0.5 * (body.l_front - body.l_rear), 0.5 * (body.l_front + body.l_rear)
    qx = np.abs(px - cx) - hx - margin_m
    qy = np.abs(py) - body.width / 2.0 - margin_m
    return int(np.count_nonzero((qx < 0) & (qy < 0)))


@dataclass(frozen=True)
class MonitorResult:
    scale: float                  # applied to (v, w) together, in [0, 1]
    action: str                   # none | approach | slowdown | stop
    time_to_collision_s: float    # of the command as the planner gave it (inf: none within the horizon)
    points_considered: int


def scan_points(scan: Scan) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) base-frame returns of the scan (bins holding range_max have none)."""
    r = scan.ranges
    hit = np.isfinite(r) & (r < scan.grid.range_max) & (r >= scan.grid.range_min)
    a = scan.grid.angles()[hit]
    return np.ascontiguousarray(r[hit] * np.cos(a), dtype=np.float64), np.ascontiguousarray(r[hit] * np.sin(a),
                                                                                             dtype=np.float64)


def check_command(cmd: tuple[float, float], px: np.ndarray, py: np.ndarray, body: Body,
                  cfg: CollisionMonitor, zones: bool = True) -> MonitorResult:
    """The scale that makes ``cmd`` safe on these returns (``zones=False``: approach only)."""
    v, w = float(cmd[0]), float(cmd[1])
    ttc = math.inf
    scale, action = 1.0, "none"
    # The footprint's fastest point moves at most this fast (m/s): |v| plus the farthest corner's turn.
    sweep_mps = abs(v) + abs(w) * math.hypot(max(body.l_front, body.l_rear), body.width / 2.0)
    if sweep_mps > 1e-4:   # slower is standing still (0.1 mm/s)
        horizon_s = min(max(cfg.time_before_collision, cfg.stop_distance_m / sweep_mps), MAX_HORIZON_S)
        n_steps = max(1, int(math.ceil(horizon_s / cfg.simulation_time_step)))
        k = first_contact_step(px, py, v, w, cfg.simulation_time_step, n_steps, body.l_front, body.l_rear,
                               body.width / 2.0, cfg.footprint_margin_m)
        if k <= n_steps:
            ttc = (k - 1) * cfg.simulation_time_step   # the last step still clear
            if ttc < cfg.time_before_collision:
                scale, action = ttc / cfg.time_before_collision, "approach"
            if ttc * sweep_mps < cfg.stop_distance_m:
                scale, action = 0.0, "stop"
    if zones:
        stop, slow = cfg.stop, cfg.slowdown
        if slow.enabled and slow.slowdown_ratio < scale and points_inside(px, py, body, slow.margin_m) >= slow.min_points:
            scale, action = slow.slowdown_ratio, "slowdown"
        if stop.enabled and points_inside(px, py, body, stop.margin_m) >= stop.min_points:
            scale, action = 0.0, "stop"
    return MonitorResult(scale, action, ttc, int(px.size))


def footprint_along_arc(cmd: tuple[float, float], body: Body, margin_m: float, horizon_s: float,
                        n: int = 5) -> np.ndarray:
    """(n, 5, 2) closed footprint outlines (grown by ``margin_m``) in the base frame at ``n``
    times up to ``horizon_s`` on the arc of ``cmd``: the swept footprint, for pictures."""
    v, w = float(cmd[0]), float(cmd[1])
    t = np.linspace(horizon_s / n, horizon_s, n)
    th = w * t
    straight = abs(w) < 1e-9
    x = v * t if straight else v / w * np.sin(th)
    y = np.zeros_like(t) if straight else v / w * (1.0 - np.cos(th))
    lf, lr, hw = body.l_front + margin_m, body.l_rear + margin_m, body.width / 2.0 + margin_m
    rect = np.array([[lf, hw], [-lr, hw], [-lr, -hw], [lf, -hw], [lf, hw]])
    c, s = np.cos(th)[:, None], np.sin(th)[:, None]
    return np.stack([x[:, None] + c * rect[:, 0] - s * rect[:, 1], y[:, None] + s * rect[:, 0] + c * rect[:, 1]], -1)
