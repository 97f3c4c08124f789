"""Decisions beside the tick: while a slow scorer decides, the tick keeps running and the safety
layer keeps stopping the robot at a wall; a decision for a task that is no more is dropped."""

from __future__ import annotations

import time

import numpy as np

from cerlp_vln.app.assembly import build_high_level, build_safety
from cerlp_vln.app.decision_worker import DecisionWorker
from cerlp_vln.app.navigator import DecisionTiming, Navigator, TickInput
from cerlp_vln.embodiment import load_embodiment
from cerlp_vln.planning import make_planner
from cerlp_vln.vln.config import load_vln_config
from cerlp_vln.vln.scorer import RegionScorer, RegionScores

EMB = load_embodiment("jackal")
H, W = 240, 320


class SlowScorer(RegionScorer):
    """A scorer of the images that takes ``seconds`` per decision, as a CLIP forward pass on a CPU
    does, and always sees the target in the left region (so its rules set a goal, and never stop)."""

    name = "slow (test)"

    def __init__(self, seconds: float):
        self.seconds = seconds

    def score(self, rgb, target, segmentation=None) -> RegionScores:
        return RegionScores(np.array([0.9, 0.1, 0.0]), self.name)

    def score_targets(self, rgbs, targets, segmentations=None):
        time.sleep(self.seconds)
        return super().score_targets(rgbs, targets, segmentations)


def _nav(seconds: float) -> Navigator:
    hl = build_high_level(EMB, load_vln_config("paper"), SlowScorer(seconds))
    nav = Navigator(EMB, make_planner("dwa"), None, None, hl, 1.0, 0.1, safety=build_safety(EMB, "default"),
                    decisions=DecisionTiming("async"), worker=DecisionWorker(hl))
    nav.set_instruction("find a chair")
    return nav


def _input(nav: Navigator, t: float, wall_m: float) -> TickInput:
    return TickInput(t, np.zeros(3), (0.3, 0.0), rgb={"front": np.zeros((H, W, 3), np.uint8)},
                     depth_m={"front": np.full((H, W), wall_m, np.float32)})


def test_the_tick_never_waits_and_the_safety_layer_runs_while_a_slow_decision_runs():
    nav = _nav(1.0)
    t0 = time.monotonic()

    def tick(wall_m: float):
        time.sleep(0.05)
        return nav.tick(_input(nav, time.monotonic() - t0, wall_m))     # the robot's clock: wall time

    try:
        out = nav.tick(_input(nav, 0.0, 4.0))             # asks for the first decision and returns at once
        assert nav.worker.busy and out.high_level is None and out.cmd == (0.0, 0.0)
        while out.goal_world is None:                     # ticks go on until it arrives
            out = tick(4.0)
        assert out.high_level is not None and out.decision_note == "applied" and out.decision_age_s >= 1.0
        while not nav.worker.busy:                        # the next one, a decision period later
            out = tick(4.0)
        # It runs for a second; meanwhile something is against the front (depth 0.05 m: inside the footprint).
        ticks = 0
        while nav.worker.busy:
            out = tick(0.05)
            ticks += 1
            assert out.safety is not None and out.safety.action != "none" and out.cmd[0] <= 0.0   # stopped
        assert ticks >= 5                                 # the tick kept its rate during one decision
    finally:
        nav.worker.close()


def test_a_decision_for_a_task_that_is_no_more_is_dropped():
    nav = _nav(0.3)
    try:
        nav.tick(_input(nav, 0.0, 4.0))
        assert nav.worker.busy
        nav.set_goal_world(np.array([2.0, 0.0]))          # a goal pose ends VLN mode meanwhile
        time.sleep(0.6)
        out = nav.tick(_input(nav, 0.1, 4.0))
        assert out.high_level is None and out.decision_note == ""
        np.testing.assert_array_equal(out.goal_world, [2.0, 0.0])
    finally:
        nav.worker.close()
