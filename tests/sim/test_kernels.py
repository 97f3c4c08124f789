"""Ray casting, footprint collision and motion of the 2D kernels, against hand-worked values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cerlp_vln.embodiment import Body, Lidar, Limits
from cerlp_vln.sim.world2d import kernels
from cerlp_vln.sim.world2d.reference import ray_cast_reference
from cerlp_vln.sim.world2d.world import BatchedWorld, pack_worlds
from cerlp_vln.sim.world_spec import WorldSpec


def cast(spec: WorldSpec, origin, angle_rad: float, t_max: float = 30.0, cell_m: float | None = None) -> float:
    p = pack_worlds([spec], cell_m)
    return kernels.cast_ray(0, float(origin[0]), float(origin[1]), math.cos(angle_rad), math.sin(angle_rad),
                            t_max, *p.args())


def test_ray_hits_cylinder_front_face():
    # Circle centre (3, 4) radius 1, ray from the origin straight at it: 5 - 1 = 4.
    spec = WorldSpec(circles=[[3.0, 4.0, 1.0]])
    assert cast(spec, (0, 0), math.atan2(4, 3)) == pytest.approx(4.0, abs=1e-12)
    # A ray along +x passes under it (closest approach 4 > 1): miss.
    assert cast(spec, (0, 0), 0.0) == math.inf


def test_ray_tangent_and_offset_chord():
    # Circle (2, 0.6) r 1 and a ray along +x at y = 0: half chord sqrt(1 - 0.36) = 0.8 -> hit at 2 - 0.8 = 1.2.
    spec = WorldSpec(circles=[[2.0, 0.6, 1.0]])
    assert cast(spec, (0, 0), 0.0) == pytest.approx(1.2, abs=1e-12)


def test_ray_box_corner_and_edges():
    # Axis-aligned box centre (2, 2), half 0.5: the 45 deg ray meets the corner (1.5, 1.5) at 1.5 sqrt 2.
    spec = WorldSpec(boxes=[[2.0, 2.0, 0.5, 0.5, 0.0]])
    assert cast(spec, (0, 0), math.pi / 4) == pytest.approx(1.5 * math.sqrt(2), abs=1e-9)
    # Along +x at y = 2.5 (the top edge, grazing): touches at x = 1.5; at y = 2.5001 it misses.
    assert cast(spec, (0, 2.5), 0.0) == pytest.approx(1.5, abs=1e-12)
    assert cast(spec, (0, 2.5001), 0.0) == math.inf
    # Box rotated 45 deg at (2, 0), half 0.5: its left corner sits at 2 - 0.5 sqrt 2 = 1.2928932.
    diamond = WorldSpec(boxes=[[2.0, 0.0, 0.5, 0.5, math.pi / 4]])
    assert cast(diamond, (0, 0), 0.0) == pytest.approx(2 - 0.5 * math.sqrt(2), abs=1e-12)


def one_beam_world(spec: WorldSpec, pose, range_min=0.1, range_max=4.0) -> float:
    lidar = Lidar(beams=1, fov_deg=1.0, range_min=range_min, range_max=range_max)   # one beam along +x
    sim = BatchedWorld([spec], 1, lidar)
    res = sim.reset([0], 0, np.array([pose]), np.zeros((1, 2)), Body(0.1, 0.1, 0.1, 0.1), Limits(1, 1, 1, 1))
    return float(res.ranges[0, 0])


def test_beyond_range_reports_range_max():
    spec = WorldSpec(circles=[[5.0, 0.0, 0.5]])     # face at 4.5 > range_max 4
    assert one_beam_world(spec, (0, 0, 0)) == 4.0
    assert one_beam_world(spec, (1.0, 0, 0)) == pytest.approx(3.5, abs=1e-6)   # face at 4.5 - 1


def test_sensor_inside_obstacle_reports_range_min():
    # The sensor at the centre of a cylinder: distance 0 -> reported as range_min, never as free space.
    spec = WorldSpec(circles=[[0.0, 0.0, 0.5], [3.0, 0.0, 0.2]])
    assert one_beam_world(spec, (0, 0, 0)) == pytest.approx(0.1)


def test_cell_walk_matches_brute_force_in_dense_clutter():
    # Robot among 400 random cylinders and boxes; every grid size gives the brute-force answer exactly.
    rng = np.random.default_rng(3)
    spec = WorldSpec(circles=np.c_[rng.uniform(-6, 6, (300, 2)), rng.uniform(0.03, 0.3, 300)],
                     boxes=np.c_[rng.uniform(-6, 6, (100, 2)), rng.uniform(0.03, 0.4, (100, 2)),
                                 rng.uniform(-3, 3, 100)])
    ang = np.linspace(-np.pi, np.pi, 720, endpoint=False)
    dirs = np.stack([np.cos(ang), np.sin(ang)], 1)
    for origin in ([0.05, -0.1], [5.9, 5.9], [-7.0, 0.3]):
        ref = ray_cast_reference(spec, np.array(origin), dirs)
        for cell in (None, 0.2, 1.3):
            packed = pack_worlds([spec], cell).args()
            got = np.array([kernels.cast_ray(0, origin[0], origin[1], d[0], d[1], 40.0, *packed) for d in dirs])
            np.testing.assert_allclose(np.minimum(got, 40), np.minimum(ref, 40), atol=1e-9)


BODY = (0.5, 0.25, 0.25)   # l_front, l_rear, half width (dyadic: the edge cases below are exact)


def rc(cx, cy, r, yaw=0.0):
    lf, lr, hw = BODY
    return kernels.rect_circle(0.0, 0.0, math.cos(yaw), math.sin(yaw), lf, lr, hw, cx, cy, r)


def rb(cx, cy, hx, hy, byaw, yaw=0.0):
    lf, lr, hw = BODY
    return kernels.rect_box(0.0, 0.0, math.cos(yaw), math.sin(yaw), lf, lr, hw, cx, cy, hx, hy,
                            math.cos(byaw), math.sin(byaw))


def test_rectangle_vs_circle_edges():
    # Front edge at x = 0.5; circle r 0.25 centred at 0.75 touches it (distance 0.25 = r): contact.
    assert rc(0.75, 0.0, 0.25)
    assert not rc(0.75 + 2 ** -20, 0.0, 0.25)
    # Rear edge at x = -0.25: circle at -0.5, r 0.25 touches.
    assert rc(-0.5, 0.0, 0.25) and not rc(-0.5 - 2 ** -20, 0.0, 0.25)
    # Front-left corner (0.5, 0.25); centre (0.6875, 0.5) is (0.1875, 0.25) away: 3-4-5 -> 0.3125.
    assert rc(0.6875, 0.5, 0.3125)
    assert not rc(0.6875, 0.5, 0.3124)
    # A circle footprint would be wrong here: circumradius sqrt(0.5^2 + 0.25^2) = 0.559 and the centre
    # at |(0.6875, 0.5)| = 0.850 < 0.559 + 0.3124, so a disc says "collision" where the box is clear.
    assert math.hypot(0.6875, 0.5) < math.hypot(0.5, 0.25) + 0.3124
    # Rotated robot (yaw 90 deg): the front now points to +y, so the same circle at (0, 0.75) touches.
    assert rc(0.0, 0.75, 0.25, yaw=math.pi / 2)
    assert not rc(0.75, 0.0, 0.25, yaw=math.pi / 2)   # x extent is now +-0.25 only


def test_rectangle_vs_box_edges():
    # Box half 0.25 at (0.75, 0): its left face x = 0.5 meets the front edge: contact; a hair off: clear.
    assert rb(0.75, 0.0, 0.25, 0.25, 0.0)
    assert not rb(0.75 + 2 ** -20, 0.0, 0.25, 0.25, 0.0)
    # A 45-deg box reaches 0.25 sqrt 2 from its centre towards the robot.
    d = 0.5 + 0.25 * math.sqrt(2)
    assert rb(d - 1e-9, 0.0, 0.25, 0.25, math.pi / 4)
    assert not rb(d + 1e-9, 0.0, 0.25, 0.25, math.pi / 4)
    # Diagonal miss that only the box axes separate: box corner region beyond the robot corner.
    assert not rb(0.5 + 0.25 * math.sqrt(2) / 2 + 0.2, 0.25 + 0.25 * math.sqrt(2) / 2 + 0.2, 0.25, 0.25, math.pi / 4)


def test_motion_obeys_limits_and_follows_the_arc():
    limits = Limits(v_max=1.0, w_max=1.0, a_v_max=2.0, a_w_max=4.0)
    sim = BatchedWorld([WorldSpec(circles=[[50.0, 50.0, 0.1]])], 1, Lidar(beams=8), dt_s=0.1)
    sim.reset([0], 0, np.array([[0.0, 0.0, 0.0]]), np.zeros((1, 2)), Body(0.2, 0.2, 0.3, 0.3), limits)
    # From rest, a 5 m/s, -3 rad/s command: v rises by a_v dt = 0.2, w by a_w dt = 0.4 per period.
    r = sim.step(5.0, -3.0)
    assert r.velocity[0] == pytest.approx([0.2, -0.4])
    # Held: v saturates at v_max 1.0 after 5 periods, w at -w_max after 3.
    for _ in range(5):
        r = sim.step(5.0, -3.0)
    assert r.velocity[0] == pytest.approx([1.0, -1.0])
    # One period at (1, 1) from yaw 0 at the origin: exact arc x = sin 0.1, y = 1 - cos 0.1.
    sim.reset([0], 0, np.array([[0.0, 0.0, 0.0]]), np.zeros((1, 2)), Body(0.2, 0.2, 0.3, 0.3), limits)
    sim.vel[0] = (1.0, 1.0)
    r = sim.step(1.0, 1.0)
    assert r.pose[0] == pytest.approx([math.sin(0.1), 1 - math.cos(0.1), 0.1], abs=1e-12)
    # Reverse is limited the same way: from (1, 1) to -1 m/s only drops by 0.2 this period.
    r = sim.step(-1.0, 1.0)
    assert r.velocity[0, 0] == pytest.approx(0.8)
