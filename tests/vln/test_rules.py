"""The paper's piecewise rules at and around every threshold, region headings, goal, stop rule."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from cerlp_vln.embodiment import Camera, Intrinsics, Mount, load_camera_info
from cerlp_vln.config import CONFIG_ROOT
from cerlp_vln.errors import InputError
from cerlp_vln.vln.rules import (HighLevelCommand, LookAroundConfig, LookAroundPolicy, RulesConfig, best_region,
                                 make_policy, paper_command, region_columns, region_headings_rad)
from cerlp_vln.vln.stop import StopConfig, StopRule

HEAD = np.array([0.5, 0.0, -0.5])  # made-up region headings (rad): left, center, right
EPS = 1e-9


def cam(name: str, mount: Mount = Mount()) -> Camera:
    return Camera("front", load_camera_info(CONFIG_ROOT / "cameras" / f"{name}.yaml"), mount)


# --- region headings -------------------------------------------------------------------------

def test_headings_narrow_camera():
    # flea3_75deg: W = 320, fx = 208.5, cx = 159.5. Left third centre u = 320/6 - 0.5 = 52.8333,
    # heading = atan((159.5 - 52.8333) / 208.5) = atan(0.51159) = 0.47288 rad (27.09 deg).
    h = region_headings_rad(cam("flea3_75deg"))
    assert h[0] == pytest.approx(0.47288, abs=1e-4)
    assert h[1] == pytest.approx(0.0, abs=1e-12)
    assert h[2] == pytest.approx(-0.47288, abs=1e-4)
    assert h[0] < math.radians(37.5)  # inside the left half of the 75 deg view


def test_headings_wide_camera():
    # wheeltec_c100: W = 640, fx = 166.5, cx = 319.5. Left centre u = 640/6 - 0.5 = 106.1667,
    # heading = atan(213.3333 / 166.5) = atan(1.28128) = 0.90806 rad (52.03 deg).
    h = region_headings_rad(cam("wheeltec_c100"))
    np.testing.assert_allclose(h, [0.90806, 0.0, -0.90806], atol=1e-4)


def test_headings_follow_the_mount():
    # Yawed 120 deg left (a DMR camera ring): every heading shifts by +120 deg.
    yaw = math.radians(120)
    h = region_headings_rad(cam("flea3_75deg", Mount(yaw=yaw)))
    np.testing.assert_allclose(h, [yaw + 0.47288, yaw, yaw - 0.47288], atol=1e-4)
    # Pitched down by p: the left ray (1, a, 0) in the body frame becomes (cos p, a, -sin p),
    # so its yaw is atan2(a, cos p) with a = 0.51159: atan2(0.51159, cos 0.3 = 0.95534) = 0.49171.
    h = region_headings_rad(cam("flea3_75deg", Mount(pitch=0.3)))
    assert h[0] == pytest.approx(math.atan2(106.6667 / 208.5, math.cos(0.3)), abs=1e-5)
    assert h[0] == pytest.approx(0.49171, abs=1e-4)


def test_headings_off_centre_principal_point():
    # W = 300, fx = 100, cx = 99.5 (principal point left of centre): the centre third's middle
    # pixel u = 149.5 sits 50 px right of cx: heading atan(-50 / 100) = -0.46365.
    c = Camera("c", Intrinsics(300, 200, 100.0, 100.0, 99.5, 99.5), Mount())
    assert region_headings_rad(c)[1] == pytest.approx(-0.46365, abs=1e-5)


def test_region_columns():
    assert region_columns(320) == [(0, 107), (107, 213), (213, 320)]   # 320/3 = 106.67, 213.33
    assert region_columns(30) == [(0, 10), (10, 20), (20, 30)]
    with pytest.raises(InputError):
        region_columns(2)


# --- theta_cmd and d_cmd ---------------------------------------------------------------------

@pytest.mark.parametrize("s, theta, d, rule", [
    (0.0, 0.0, 3.0, "explore"),
    (0.5, 0.0, 3.0, "explore"),
    (0.65 - EPS, 0.0, 3.0, "explore"),
    (0.65, 0.0, 3.0, "explore"),                      # S_max > 0.65 is strict: at 0.65, no turn
    (0.65 + EPS, 0.5, 2.325, "mid"),                  # 2.0 + 0.5 * 0.65 = 2.325
    (0.70, 0.5, 2.35, "mid"),                         # 2.0 + 0.5 * 0.70
    (0.80 - EPS, 0.5, 2.4, "mid"),                    # 2.0 + 0.5 * 0.80 = 2.4
    (0.80, 0.5, 2.4, "mid"),                          # 0.65 < S <= 0.80 includes 0.80
    (0.80 + EPS, 0.5, 1.24, "near"),                  # 1.0 + 0.3 * 0.80 = 1.24
    (0.90, 0.5, 1.27, "near"),                        # 1.0 + 0.3 * 0.90
    (1.0, 0.5, 1.3, "near"),                          # 1.0 + 0.3
])
def test_piecewise_rules(s, theta, d, rule):
    cmd = paper_command(np.array([s, s / 2, 0.0]), HEAD)   # left is best
    assert cmd.theta_cmd_rad == pytest.approx(theta, abs=1e-12)
    assert cmd.d_cmd_m == pytest.approx(d, abs=1e-8)
    assert cmd.rule == rule
    assert cmd.s_max == s
    assert cmd.best_region == ("left" if s > 0 else "center")   # all zero: a tie, the center


def test_distance_jumps_down_at_s_near():
    # The paper's d_cmd is discontinuous: just above 0.80 the step is ~1.16 m shorter.
    below = paper_command(np.array([0.0, 0.80, 0.0]), HEAD).d_cmd_m
    above = paper_command(np.array([0.0, 0.80 + EPS, 0.0]), HEAD).d_cmd_m
    assert below - above == pytest.approx(2.4 - 1.24, abs=1e-8)


def test_right_region_heads_right_and_center_straight():
    assert paper_command(np.array([0.1, 0.2, 0.9]), HEAD).theta_cmd_rad == -0.5
    assert paper_command(np.array([0.1, 0.9, 0.2]), HEAD).theta_cmd_rad == 0.0


def test_config_moves_the_thresholds():
    cfg = RulesConfig(s_turn=0.5, s_near=0.9)
    assert paper_command(np.array([0.6, 0.0, 0.0]), HEAD, cfg).rule == "mid"   # 0.6 > 0.5
    assert paper_command(np.array([0.85, 0.0, 0.0]), HEAD, cfg).rule == "mid"  # 0.85 <= 0.9
    with pytest.raises(ValueError, match="s_near"):
        RulesConfig(s_turn=0.8, s_near=0.7)


def test_ties_prefer_the_center_then_left():
    assert best_region(np.array([0.7, 0.7, 0.7])) == 1
    assert best_region(np.array([0.7, 0.1, 0.7])) == 0
    assert best_region(np.array([0.1, 0.7, 0.7])) == 1


@pytest.mark.parametrize("bad", [[0.1, 0.2], [0.1, np.nan, 0.2], [0.1, 1.2, 0.0], [-0.1, 0.0, 0.0]])
def test_bad_scores_are_input_errors(bad):
    with pytest.raises(InputError, match="scores"):
        paper_command(np.array(bad), HEAD)


def test_goal_in_world_frame():
    # Robot at (1, 2) facing +y (yaw pi/2). Straight 3 m -> (1, 5).
    cmd = paper_command(np.array([0.1, 0.2, 0.1]), HEAD)
    np.testing.assert_allclose(cmd.goal_world(np.array([1.0, 2.0, math.pi / 2])), [1.0, 5.0], atol=1e-12)
    # 2 m at +90 deg (left): base (0, 2); facing +y, left is -x: world (1 - 2, 2) = (-1, 2).
    turn = HighLevelCommand(math.pi / 2, 2.0, 0.9, "left", (0.9, 0.0, 0.0), "near")
    np.testing.assert_allclose(turn.goal_base, [0.0, 2.0], atol=1e-12)
    np.testing.assert_allclose(turn.goal_world(np.array([1.0, 2.0, math.pi / 2])), [-1.0, 2.0], atol=1e-12)


# --- stop rule ------------------------------------------------------------------------------

def _cmd(scores):
    return paper_command(np.array(scores), HEAD)


def test_stop_rule_needs_k_consecutive_center_decisions_above_threshold():
    rule = StopRule(StopConfig(k=3, threshold=0.8))
    seq = [([0.0, 0.85, 0.0], False, 1), ([0.0, 0.9, 0.0], False, 2),
           ([0.95, 0.9, 0.0], False, 0),               # left best: count resets
           ([0.0, 0.85, 0.0], False, 1), ([0.0, 0.80, 0.0], False, 0),   # 0.80 does not exceed 0.80
           ([0.0, 0.81, 0.0], False, 1), ([0.0, 0.82, 0.0], False, 2), ([0.0, 0.83, 0.0], True, 3)]
    for scores, reached, count in seq:
        assert rule.update(_cmd(scores)) is reached
        assert rule.count == count
    rule.reset()
    assert rule.count == 0 and rule.update(_cmd([0.0, 0.9, 0.0])) is False


def test_stop_rule_k1():
    rule = StopRule(StopConfig(k=1, threshold=0.5))
    assert rule.update(_cmd([0.0, 0.4, 0.0])) is False
    assert rule.update(_cmd([0.0, 0.6, 0.0])) is True


# --- policies -------------------------------------------------------------------------------

LOOK = LookAroundConfig(patience=2, turn_rad=1.0, d_m=0.5, max_turns=3)
SWEEP = [[0.1, 0.2, 0.3],   # 1st low decision: the paper's (patience 2)
         [0.1, 0.2, 0.3],   # sweep starts; right > left: turns right (-1 rad each)
         [0.1, 0.5, 0.1],   # view 1 rad right of the first: center 0.5 is the sweep's best
         [0.2, 0.2, 0.2],
         [0.1, 0.2, 0.3],   # 3 turns done: explore
         [0.1, 0.2, 0.3],   # count restarted: 1
         [0.1, 0.2, 0.3]]   # 2: a new sweep


def _run(policy, seq):
    return [(c.rule, c.theta_cmd_rad, c.d_cmd_m) for c in (policy.decide(np.array(s), HEAD) for s in seq)]


def test_look_around_sweeps_then_explores_towards_the_best_view():
    pol = LookAroundPolicy(RulesConfig(), LOOK)
    # The best view (center, heading 0) was 1 rad right of the first view; after 3 turns the
    # robot faces 3 rad right of it, so the best view is -1 - (-3) = +2 rad (left) from here.
    assert _run(pol, SWEEP) == [("explore", 0.0, 3.0),
                                ("look", -1.0, 0.5), ("look", -1.0, 0.5), ("look", -1.0, 0.5),
                                ("explore_best", pytest.approx(2.0), 3.0),
                                ("explore", 0.0, 3.0),
                                ("look", -1.0, 0.5)]
    # A score above s_turn is the paper's command and ends the sweep.
    c = pol.decide(np.array([0.9, 0.0, 0.0]), HEAD)
    assert (c.rule, c.theta_cmd_rad) == ("near", 0.5)
    assert pol.low_count == 0 and pol.turns_done == 0
    assert pol.decide(np.array([0.3, 0.2, 0.1]), HEAD).rule == "explore"
    assert pol.decide(np.array([0.3, 0.2, 0.1]), HEAD).theta_cmd_rad == 1.0   # left higher: turn left


def test_look_around_can_explore_straight_ahead_as_the_paper():
    pol = LookAroundPolicy(RulesConfig(), dataclasses.replace(LOOK, explore_best=False))
    assert _run(pol, SWEEP)[4] == ("explore", 0.0, 3.0)


def test_explore_best_heading_wraps():
    # Turning left 3 x 1 rad; the best view is the first view's left region (+0.5): from the
    # last view (+3 rad) it is 0.5 - 3 = -2.5 rad.
    pol = LookAroundPolicy(RulesConfig(), LOOK)
    seq = [[0.3, 0.2, 0.1]] * 2 + [[0.1, 0.1, 0.1]] * 3
    assert _run(pol, seq)[-1] == ("explore_best", pytest.approx(-2.5), 3.0)
    # Half turns of 2 rad: best at +0.5, last view at +6 rad: 0.5 - 6 = -5.5, wrapped to 0.7832.
    pol = LookAroundPolicy(RulesConfig(), dataclasses.replace(LOOK, turn_rad=2.0))
    assert _run(pol, seq)[-1][1] == pytest.approx(-5.5 + 2 * math.pi)


def test_make_policy_default_is_the_paper():
    assert make_policy("paper").name == "paper"
    assert make_policy("look_around").name == "look_around"
    with pytest.raises(InputError, match="paper, look_around"):
        make_policy("wander")
    # The paper's policy never turns on a low score, however long it lasts.
    pol = make_policy("paper")
    assert {pol.decide(np.array([0.1, 0.2, 0.3]), HEAD).rule for _ in range(10)} == {"explore"}


def test_center_margin_lets_the_center_win_near_ties_and_defaults_to_the_paper():
    from cerlp_vln.vln.rules import best_region

    near_tie = np.array([0.2, 0.97, 0.99])
    assert best_region(near_tie) == 2                       # the paper: plain argmax, right
    assert best_region(near_tie, center_margin=0.05) == 1   # ours: 0.97 >= 0.99 - 0.05
    assert best_region(np.array([0.2, 0.90, 0.99]), center_margin=0.05) == 2   # 0.90 < 0.94: not a tie
