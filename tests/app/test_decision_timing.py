"""Async decisions: a decision is applied when it arrives, from the pose and scan it was taken at;
one too old by then is dropped and a new one asked for; no latency is lockstep."""

from __future__ import annotations

import numpy as np
import pytest

from cerlp_vln.app.navigator import DecisionTiming, Navigator, TickInput
from cerlp_vln.embodiment import load_embodiment
from cerlp_vln.planning import make_planner
from cerlp_vln.vln.config import load_vln_config
from cerlp_vln.vln.high_level import HighLevelPlanner
from cerlp_vln.vln.oracle import OracleScorer

EMB = load_embodiment("jackal")          # one camera, 320 x 240
H, W = 240, 320


def _nav(decisions: DecisionTiming) -> Navigator:
    hl = HighLevelPlanner(load_vln_config("paper"), EMB.cameras[0], OracleScorer({1: "chair"}))
    nav = Navigator(EMB, make_planner("dwa"), None, None, hl, 1.0, 0.1, decisions=decisions)
    nav.set_instruction("find a chair")
    return nav


def _tick(nav: Navigator, t: float, pose) -> object:
    """A chair filling the left region's top half, a wall 5 m ahead (the oracle reads the segmentation)."""
    seg = np.zeros((H, W), np.int32)
    seg[: H // 2, :100] = 1
    depth = np.full((H, W), 5.0, np.float32)
    inp = TickInput(t, np.asarray(pose, dtype=float), (0.0, 0.0), depth_m={"front": depth},
                    segmentation={"front": seg} if nav.decision_due(t) else {})
    return nav.tick(inp)


def test_a_decision_taken_at_one_pose_is_applied_at_another_as_it_was_decided():
    lockstep = _nav(DecisionTiming())
    first = _tick(lockstep, 0.0, [1.0, 2.0, 0.3])
    goal = first.goal_world.copy()

    nav = _nav(DecisionTiming("async", 0.5))
    out = _tick(nav, 0.0, [1.0, 2.0, 0.3])                       # pose A: decided, on its way
    assert out.high_level is not None and out.goal_world is None and out.status == "no goal"
    for k in range(1, 5):                                        # driving on (no goal yet: standing)
        out = _tick(nav, 0.1 * k, [1.0 + 0.05 * k, 2.0, 0.3 + 0.1 * k])
        assert out.goal_world is None and out.high_level is None and not nav.decision_due(0.1 * k)
    out = _tick(nav, 0.5, [1.3, 2.1, 0.9])                       # pose B: it arrives
    assert out.decision_note == "applied" and out.decision_age_s == pytest.approx(0.5)
    np.testing.assert_allclose(out.goal_world, goal)             # the world goal decided at A, not re-read at B
    assert not nav.decision_due(0.9) and nav.decision_due(1.0)   # the next one at the decision rate


def test_a_decision_too_old_when_it_arrives_is_dropped_and_asked_for_again():
    nav = _nav(DecisionTiming("async", 0.5, max_age_s=0.3))
    _tick(nav, 0.0, [0.0, 0.0, 0.0])
    for k in range(1, 5):
        assert _tick(nav, 0.1 * k, [0.0, 0.0, 0.0]).decision_note == ""
    out = _tick(nav, 0.5, [0.0, 0.0, 0.0])
    assert "dropped" in out.decision_note and out.goal_world is None
    assert nav.decision_due(0.6)                                 # asked for again at once


def test_async_with_no_latency_is_lockstep():
    a, b = _nav(DecisionTiming()), _nav(DecisionTiming("async", 0.0))
    for k in range(12):
        pose = [0.02 * k, 0.0, 0.01 * k]
        oa, ob = _tick(a, 0.1 * k, pose), _tick(b, 0.1 * k, pose)
        assert oa.cmd == ob.cmd and (oa.goal_world is None) == (ob.goal_world is None)
        if oa.goal_world is not None:
            np.testing.assert_array_equal(oa.goal_world, ob.goal_world)
