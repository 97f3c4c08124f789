"""HighLevelPlanner end to end with the (privileged) oracle on the Jackal's 75 deg camera."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cerlp_vln.embodiment import load_embodiment
from cerlp_vln.errors import CerlpError
from cerlp_vln.vln.config import load_vln_config
from cerlp_vln.vln.high_level import HighLevelPlanner
from cerlp_vln.vln.instruction import Target

W, H = 320, 240   # flea3_75deg


def frame(region: int | None, fraction: float) -> np.ndarray:
    """Segmentation with id 5 (a chair) filling ``fraction`` of one region's columns."""
    seg = np.zeros((H, W), dtype=np.int32)
    if region is not None:
        u0 = [0, 107, 213][region]
        width = [107, 106, 107][region]
        seg[: round(fraction * H), u0:u0 + width] = 5
    return seg


@pytest.fixture
def planner():
    cfg = load_vln_config("paper", overrides=["scorer=oracle", "stop.k=2"])
    cam = load_embodiment("jackal").camera("front")
    p = HighLevelPlanner.from_config(cfg, cam, segment_classes={5: "chair"})
    p.set_instruction("find a chair")
    return p


def test_episode_turn_approach_stop(planner):
    rgb = np.zeros((H, W, 3), dtype=np.uint8)
    pose = np.array([1.0, 2.0, 0.0])
    # Nothing seen: 3 m straight ahead.
    s = planner.step(rgb, pose, frame(None, 0))
    assert (s.command.rule, s.command.d_cmd_m) == ("explore", 3.0)
    np.testing.assert_allclose(s.goal_world, [4.0, 2.0])
    assert s.scores.privileged and "PRIVILEGED" in s.scores.label
    # Chair fills 0.1 of the left region: s = 1 - e^-2 = 0.8647 > 0.8: near step 1 + 0.3 s = 1.2594 m
    # at the left heading 0.47288 rad (cos = 1/sqrt(1 + 0.51159^2) = 0.89026, sin = 0.45545):
    # goal (1 + 1.2594 * 0.89026, 2 + 1.2594 * 0.45545) = (2.1212, 2.5736).
    s = planner.step(rgb, pose, frame(0, 0.1))
    assert s.command.best_region == "left" and s.command.rule == "near"
    assert s.command.d_cmd_m == pytest.approx(1.0 + 0.3 * (1 - math.exp(-2)), abs=1e-9)
    np.testing.assert_allclose(s.goal_world, [2.1212, 2.5736], atol=1e-3)
    # Centered and large for k = 2 decisions: reached on the second.
    assert planner.step(rgb, pose, frame(1, 0.2)).reached is False
    assert planner.step(rgb, pose, frame(1, 0.2)).reached is True
    # A new instruction starts the stop rule afresh.
    planner.set_instruction("go to the chair")
    assert planner.step(rgb, pose, frame(1, 0.2)).reached is False


def test_oracle_refuses_free_text(planner):
    # The oracle knows only classes: free text is refused with the instruction, before any decision.
    with pytest.raises(CerlpError, match="'unicorn' is not a known class"):
        planner.set_instruction("find a unicorn")
    with pytest.raises(CerlpError, match="known target class"):
        planner.scorer.score(np.zeros((H, W, 3), np.uint8), Target("unicorn", None), frame(None, 0))
