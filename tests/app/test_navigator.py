"""The Navigator's tick: zero command without a goal, once reached, or when the planner misbehaves."""

from __future__ import annotations

import math

import numpy as np

from cerlp_vln.app.navigator import Navigator, TickInput
from cerlp_vln.planning.command import safe_command
from cerlp_vln.embodiment import load_embodiment
from cerlp_vln.perception.synthetic_scenes import Box, render_depth
from cerlp_vln.planning.base import LocalPlanner, PlannerInput


class ScriptedPlanner(LocalPlanner):
    """A stand-in planner returning a fixed command (the Navigator's own logic is under test)."""

    def __init__(self, cmd):
        self.cmd = cmd
        self.seen: list[PlannerInput] = []

    def command(self, inp: PlannerInput):
        self.seen.append(inp)
        return self.cmd


def tick_input(emb, t=0.0, pose=(0.0, 0.0, 0.0)):
    cam = emb.cameras[0]
    return TickInput(t, np.array(pose), (0.0, 0.0), depth_m={cam.name: render_depth(cam, [Box(2, 2.2, -3, 3, 0, 2)])})


def test_no_goal_means_zero_and_the_goal_reaches_the_planner_in_the_base_frame():
    emb = load_embodiment("jackal")
    planner = ScriptedPlanner((0.3, 0.1))
    nav = Navigator(emb, planner)
    out = nav.tick(tick_input(emb))
    assert out.cmd == (0.0, 0.0) and out.status == "no goal" and not planner.seen
    nav.set_goal_world([0.0, 3.0])
    out = nav.tick(tick_input(emb, pose=(0.0, 0.0, math.pi / 2)))   # facing +y: the goal is straight ahead
    assert out.cmd == (0.3, 0.1)
    np.testing.assert_allclose(planner.seen[-1].goal_base, [3.0, 0.0], atol=1e-9)
    # The scan came from the depth image: the wall 2 m ahead of the camera (x 0.12) is ~2.0 m from the base.
    assert planner.seen[-1].scan.ranges.min() < 2.1


def test_reached_goal_and_misbehaving_planner_give_zero():
    emb = load_embodiment("jackal")
    nav = Navigator(emb, ScriptedPlanner((float("nan"), 0.2)))
    nav.set_goal_world([3.0, 0.0])
    assert nav.tick(tick_input(emb)).cmd == (0.0, 0.0)
    nav.planner = ScriptedPlanner((9.0, -9.0))
    assert nav.tick(tick_input(emb)).cmd == (emb.limits.v_max, -emb.limits.w_max)
    out = nav.tick(tick_input(emb, pose=(2.9, 0.0, 0.0)))   # within the 0.3 m tolerance
    assert out.reached and out.cmd == (0.0, 0.0)


def test_safe_command():
    assert safe_command((math.inf, 0.0), 1.0, 1.0) == (0.0, 0.0)
    assert safe_command((-3.0, 0.5), 1.0, 1.0) == (-1.0, 0.5)


def test_goal_is_pulled_back_in_front_of_the_first_obstacle():
    from cerlp_vln.scan import clear_goal_base
    from cerlp_vln.scan import ScanGrid, scan_from_points

    scan = scan_from_points(np.array([[2.0, 0.0]]), ScanGrid(360, 2 * math.pi, 0.0, 10.0))
    # A goal 3 m ahead behind a return at 2 m: 2.0 - 0.6 clearance = 1.4 m ahead.
    np.testing.assert_allclose(clear_goal_base(np.array([3.0, 0.0]), scan, 0.6), [1.4, 0.0], atol=1e-6)
    # A goal short of the obstacle, or off to the side (90 deg), is left alone.
    np.testing.assert_allclose(clear_goal_base(np.array([1.0, 0.0]), scan, 0.6), [1.0, 0.0])
    np.testing.assert_allclose(clear_goal_base(np.array([0.0, 3.0]), scan, 0.6), [0.0, 3.0])
    # An obstacle 0.65 m out along the goal's bearing: 0.05 m would be left, 0.1 m by default, and
    # at least min_m with it (so the local planner turns to the bearing rather than "arriving").
    near = scan_from_points(np.array([[0.0, -0.65]]), ScanGrid(360, 2 * math.pi, 0.0, 10.0))
    np.testing.assert_allclose(clear_goal_base(np.array([0.0, -1.3]), near, 0.6), [0.0, -0.1], atol=1e-6)
    np.testing.assert_allclose(clear_goal_base(np.array([0.0, -1.3]), near, 0.6, min_m=0.4), [0.0, -0.4], atol=1e-6)
