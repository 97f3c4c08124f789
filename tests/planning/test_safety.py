"""The safety layer: collision monitor on the rectangle, smoother, recovery, config loading."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cerlp_vln.embodiment import Body, Lidar, Limits
from cerlp_vln.errors import ConfigError
from cerlp_vln.planning.safety import SafetyLayer, load_safety_config
from cerlp_vln.planning.safety.config import SafetyConfig
from cerlp_vln.planning.safety.monitor import check_command, points_inside, scan_points
from cerlp_vln.scan import Scan, ScanGrid, scan_from_points
from cerlp_vln.sim.world2d.world import BatchedWorld
from cerlp_vln.sim.world_spec import WorldSpec

GRID = ScanGrid(360, 2 * math.pi, 0.05, 10.0)
JACKAL = Body(0.21, 0.21, 0.5, 0.4)
LONG_REAR = Body(0.15, 0.60, 0.3, 0.4)     # DMR-like: the rear sweeps a 0.62 m circle when it turns
LIMITS = Limits(0.5, 1.57, 3.0, 3.0)
# The hand cases use a 0.05 m margin (the default is 0.0), so that the margin's role shows.
MON = replace(SafetyConfig().collision_monitor, footprint_margin_m=0.05)
CFG = replace(SafetyConfig(), collision_monitor=MON)


def points(xy) -> tuple[np.ndarray, np.ndarray]:
    return scan_points(scan_from_points(np.asarray(xy, dtype=float).reshape(-1, 2), GRID))


def wall_x(x: float, half_len: float = 2.0) -> np.ndarray:
    return np.c_[np.full(81, x), np.linspace(-half_len, half_len, 81)]


def test_wall_ahead_scales_the_command_to_keep_the_time_to_collision():
    px, py = points(wall_x(0.5))
    res = check_command((0.5, 0.0), px, py, JACKAL, MON)
    # Clear distance to the margin: 0.5 - 0.21 - 0.05 = 0.24 m, 0.48 s at 0.5 m/s: last clear step 0.45 s.
    assert res.action == "approach"
    assert res.time_to_collision_s == pytest.approx(0.45, abs=1e-9)
    assert res.scale == pytest.approx(0.45 / MON.time_before_collision)
    # Far away: untouched.
    px, py = points(wall_x(3.0))
    assert check_command((0.5, 0.0), px, py, JACKAL, MON).scale == 1.0


def test_a_point_just_outside_the_side_does_not_touch_a_straight_command():
    # A row of returns 0.01 m outside the grown footprint's side (0.25 + 0.05 m), ahead and beside.
    row = np.c_[np.linspace(-0.5, 2.0, 26), np.full(26, 0.31)]
    px, py = points(row)
    res = check_command((0.5, 0.0), px, py, JACKAL, MON)
    assert res.scale == 1.0 and res.action == "none"
    # A return beside the front corner inside the margin (0.02 m off the side): driving on leaves it behind,
    # turning into it does not.
    px, py = points([[0.15, 0.27]])
    assert check_command((0.5, 0.0), px, py, JACKAL, MON).scale == 1.0
    assert check_command((0.0, 1.0), px, py, JACKAL, MON).scale < CFG.recovery.blocked_scale


def test_turning_in_place_next_to_a_wall_is_blocked_for_a_long_rear_only():
    wall = np.c_[np.linspace(-1.5, 1.5, 61), np.full(61, 0.29)]   # a wall 0.29 m to the left
    px, py = points(wall)
    # Turning clockwise swings the rear to the left: the long rear's corner (0.14 m off the wall) hits it.
    assert check_command((0.0, -1.5), px, py, LONG_REAR, MON).scale <= 0.1
    short = Body(0.15, 0.15, 0.3, 0.4)                             # corners on a 0.21 m circle: 0.08 m to spare
    assert check_command((0.0, -1.5), px, py, short, MON).scale == 1.0


def test_reversing_checks_the_rear():
    px, py = points(wall_x(-0.5))                                  # a wall behind
    assert check_command((0.5, 0.0), px, py, JACKAL, MON).scale == 1.0
    res = check_command((-0.5, 0.0), px, py, JACKAL, MON)
    assert res.action == "approach" and res.scale < 0.5


def test_scaling_keeps_the_curvature():
    px, py = points(wall_x(0.6))
    layer = SafetyLayer(CFG, JACKAL, LIMITS)
    (v, w), status = layer.filter((0.4, 0.3), scan_from_points(np.c_[px, py], GRID), (0.4, 0.3), 0.0, 0.1)
    assert 0.0 < status.scale < 1.0
    assert w / v == pytest.approx(0.3 / 0.4)


def test_stop_and_slowdown_zones_the_most_restrictive_wins():
    cfg = replace(MON, slowdown=replace(MON.slowdown, enabled=True))
    px, py = points([[0.0, 0.4], [0.05, 0.42], [0.1, 0.44], [-0.5, 0.3]])   # three beside, within 0.2 m of the side
    assert points_inside(px, py, JACKAL, 0.2) == 3
    res = check_command((0.5, 0.0), px, py, JACKAL, cfg)
    assert res.action == "slowdown" and res.scale == pytest.approx(0.7)
    px2, py2 = np.r_[px, 0.1], np.r_[py, 0.0]                       # a return inside the footprint: contact
    assert check_command((0.5, 0.0), px2, py2, JACKAL, cfg).action == "stop"


def drive(world: WorldSpec, body: Body, cmd_fn, steps: int, layer: SafetyLayer | None, start=(0.0, 0.0, 0.0)):
    lidar = Lidar(beams=360, fov_deg=360.0, range_min=0.05, range_max=10.0)
    sim = BatchedWorld([world], 1, lidar)
    res = sim.reset([0], 0, np.array([start]), np.array([[9.0, 0.0]]), body, LIMITS)
    poses, statuses = [res.pose[0].copy()], []
    for k in range(steps):
        scan = sim.scan(0)
        v, w = cmd_fn(k)
        if layer is not None:
            (v, w), s = layer.filter((v, w), scan, tuple(res.velocity[0]), k * sim.dt_s, sim.dt_s)
            statuses.append(s)
        res = sim.step(np.array([v]), np.array([w]))
        poses.append(res.pose[0].copy())
        if res.collided[0]:
            return np.array(poses), statuses, True
    return np.array(poses), statuses, False


@pytest.mark.parametrize("margin_m", [0.0, 0.05])
def test_full_speed_at_a_wall_stops_before_contact_in_the_simulator(margin_m):
    world = WorldSpec(boxes=[[1.55, 0.0, 0.05, 3.0, 0.0]])         # face at x = 1.5
    _, _, hit = drive(world, JACKAL, lambda k: (0.5, 0.0), 60, None)
    assert hit                                                       # unchecked, the planner's command hits it
    cfg = replace(CFG, collision_monitor=replace(MON, footprint_margin_m=margin_m))
    layer = SafetyLayer(cfg, JACKAL, LIMITS)
    poses, statuses, hit = drive(world, JACKAL, lambda k: (0.5, 0.0), 60, layer)
    assert not hit
    assert 1.5 - 0.3 < poses[-1, 0] + JACKAL.l_front < 1.5          # drove up to the wall, stopped short of it
    assert any(s.action == "approach" for s in statuses)


def test_recovery_backs_out_of_a_dead_end_and_hands_back():
    # A U-shaped dead end open to the -x side; the "planner" insists on driving into it.
    world = WorldSpec(boxes=[[1.0, 0.0, 0.05, 0.6, 0.0], [0.3, 0.6, 0.75, 0.05, 0.0], [0.3, -0.6, 0.75, 0.05, 0.0]])
    layer = SafetyLayer(CFG, JACKAL, LIMITS)
    poses, statuses, hit = drive(world, JACKAL, lambda k: (0.5, 0.0), 200, layer)
    assert not hit
    started = [i for i, s in enumerate(statuses) if s.recovering]
    assert started, "the monitor held the robot, but no recovery started"
    i0 = started[0]
    assert statuses[i0 - 1].scale < CFG.recovery.blocked_scale        # it was held at zero before
    assert min(poses[i0:, 0]) < poses[i0, 0] - 0.2                    # it backed up
    assert any(s.recovered for s in statuses)                         # and handed back to the planner
    assert statuses[-1].recoveries >= 1


@pytest.mark.parametrize("allowance_s", [0.0, 3.0])
def test_the_progress_checker_recovers_a_planner_that_dithers_in_open_space(allowance_s):
    # Nothing near: the monitor never holds the robot, but the "planner" drives back and forth
    # (0.5 s each way), so the robot stays within the checker's radius.
    cfg = replace(CFG, recovery=replace(CFG.recovery, movement_time_allowance=allowance_s,
                                        required_movement_radius=0.3))
    layer = SafetyLayer(cfg, JACKAL, LIMITS)
    poses, statuses, hit = drive(WorldSpec(), JACKAL, lambda k: (0.3 if (k // 5) % 2 == 0 else -0.3, 0.0),
                                 60, layer)
    assert not hit and all(s.scale > 0.9 for s in statuses if not s.recovering)
    started = [i for i, s in enumerate(statuses) if s.recovering]
    if allowance_s == 0:
        assert not started                                            # off: dithering goes on
        return
    assert started and 0.1 * (started[0] + 1) >= allowance_s - 1e-9  # not before the allowance
    assert 0.1 * started[0] <= allowance_s + 0.2                      # but as soon as it is spent
    assert np.max(np.hypot(*(poses[: started[0] + 1, :2] - poses[0, :2]).T)) < 0.3


def test_config_per_robot_overrides_and_strict_keys(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text("collision_monitor: {footprint_margin_m: 0.1}\nrobots: {dmr3: {recovery: {backup_dist: 0.5}}}\n")
    assert load_safety_config(p, "dmr3").recovery.backup_dist == 0.5
    assert load_safety_config(p, "jackal").recovery.backup_dist == SafetyConfig().recovery.backup_dist
    assert load_safety_config(p, "jackal").collision_monitor.footprint_margin_m == 0.1
    assert load_safety_config("default") == SafetyConfig()            # the shipped YAML says what the defaults are
    p.write_text("collision_monitor: {time_before_colision: 1.0}\n")
    with pytest.raises(ConfigError, match="time_before_colision"):
        load_safety_config(p)


finite = st.floats(-5.0, 5.0, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(ranges=st.lists(st.one_of(st.floats(0.0, 12.0), st.just(math.nan), st.just(math.inf)), min_size=360,
                       max_size=360),
       cmd=st.tuples(st.one_of(finite, st.just(math.nan), st.just(math.inf)), finite),
       vel=st.tuples(st.floats(-0.5, 0.5), st.floats(-1.5, 1.5)),
       t=st.floats(0.0, 100.0))
def test_the_layer_never_emits_a_non_finite_or_over_limit_command(ranges, cmd, vel, t):
    layer = SafetyLayer(CFG, LONG_REAR, LIMITS)
    scan = Scan(GRID, np.asarray(ranges, dtype=np.float32))
    for k in range(3):   # a few ticks, so a recovery can start on the way
        (v, w), _ = layer.filter(cmd, scan, vel, t + 2.5 * k, 0.1)
        assert math.isfinite(v) and math.isfinite(w)
        assert abs(v) <= LIMITS.v_max and abs(w) <= LIMITS.w_max
