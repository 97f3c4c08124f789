"""The safety layer's settings: Nav2's parameter names where Nav2 has one (collision monitor,
velocity smoother, backup / spin behaviours), SI units, loaded strictly from
``configs/safety/*.yaml`` with per-robot overrides under ``robots: {name: {...}}``."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from cerlp_vln.config import apply_overrides, from_dict, load_yaml, non_negative, positive, resolve_config


@dataclass(frozen=True)
class Zone:
    """A polygon about the footprint (Nav2 ``type: polygon``): the rectangle grown by ``margin_m``."""

    margin_m: float = field(default=0.0, metadata=non_negative())
    min_points: int = field(default=1, metadata={"min": 1})   # returns inside before it acts
    slowdown_ratio: float = field(default=1.0, metadata={"min": 0.0, "max": 1.0})   # slowdown zones only
    enabled: bool = True


@dataclass(frozen=True)
class CollisionMonitor:
    footprint_margin_m: float = field(default=0.0, metadata=non_negative())    # added to L_front, L_rear, W/2
    time_before_collision: float = field(default=1.0, metadata=positive())     # s; approach keeps at least this
    simulation_time_step: float = field(default=0.05, metadata=positive())     # s; arc sampling
    stop_distance_m: float = field(default=0.05, metadata=non_negative())      # ours: less travel to contact: stop
    stop: Zone = Zone(margin_m=0.0, min_points=1)                               # contact: stop
    slowdown: Zone = Zone(margin_m=0.2, min_points=3, slowdown_ratio=0.7, enabled=False)


@dataclass(frozen=True)
class VelocitySmoother:
    """Nav2's ``max_velocity`` / ``max_accel`` / ``max_decel`` are the robot's ``limits``; its
    ``velocity_timeout`` is the ROS node's watchdog (``stale_timeout_s``)."""

    deadband_velocity: tuple[float, float] = (0.0, 0.0)   # |v|, |w| below these become 0


@dataclass(frozen=True)
class Recovery:
    """Nav2's backup then spin, for a robot the monitor holds at zero."""

    recovery_after_s: float = field(default=2.0, metadata=positive())   # held at zero this long -> recover
    backup_dist: float = field(default=0.3, metadata=non_negative())    # m (Nav2 backup ``backup_dist``)
    backup_speed: float = field(default=0.15, metadata=positive())      # m/s
    spin_speed: float = field(default=0.8, metadata=positive())         # rad/s (capped by w_max)
    time_allowance: float = field(default=6.0, metadata=positive())     # s for backup + spin together
    blocked_scale: float = field(default=0.05, metadata={"min": 0.0, "max": 1.0})   # below: "held at zero"
    # Nav2's SimpleProgressChecker: a planner that keeps asking to move but has not taken the robot
    # required_movement_radius (m) from where it was within movement_time_allowance (s) also recovers,
    # as a planner dithering in place is never "held at zero". 0 s: off.
    required_movement_radius: float = field(default=0.5, metadata=positive())
    movement_time_allowance: float = field(default=10.0, metadata=non_negative())


@dataclass(frozen=True)
class SafetyConfig:
    collision_monitor: CollisionMonitor = CollisionMonitor()
    velocity_smoother: VelocitySmoother = VelocitySmoother()
    recovery: Recovery = Recovery()


def load_safety_config(name_or_path: str | Path = "default", robot: str | None = None,
                       overrides: list[str] | None = None) -> SafetyConfig:
    """A shipped safety config by name or a path, the robot's overrides merged in, then ``key=value``s."""
    path = resolve_config("safety", name_or_path)
    data = load_yaml(path)
    per_robot = data.pop("robots", None) or {}
    if robot and robot in per_robot:
        data = _merged(data, per_robot[robot])
    if overrides:
        data = apply_overrides(data, overrides, "--safety-set")
    return from_dict(SafetyConfig, data, str(path))


def _merged(base: dict, extra: dict) -> dict:
    out = dict(base)
    for k, v in (extra or {}).items():
        out[k] = _merged(out.get(k) or {}, v) if isinstance(v, dict) and isinstance(out.get(k), dict | None) else v
    return out
