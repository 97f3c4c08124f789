"""configs/vln/*.yaml -> VlnConfig: paper.yaml is the paper's, default.yaml the best measured, strict errors."""

from __future__ import annotations

import numpy as np
import pytest

from cerlp_vln.config import CONFIG_ROOT, load_yaml
from cerlp_vln.errors import ConfigError
from cerlp_vln.vln.config import load_vln_config
from cerlp_vln.vln.rules import RulesConfig, make_policy, paper_command
from cerlp_vln.vln.stop import StopRule


# CeRLP Sec. IV-D, Eq. 17-18 (CeRLP.tex, "Planning"), written out here as the paper prints it:
#   theta_cmd = phi_re*  if S_max > 0.65, else 0
#   d_cmd     = 1.0 + 0.3 S_max  if S_max > 0.80;  2.0 + 0.5 S_max  if 0.65 < S_max <= 0.80;  3.0 otherwise
#   reached: the best region is the center, above the threshold, for several consecutive frames.
def paper_theta(s_max: float, phi: float) -> float:
    return phi if s_max > 0.65 else 0.0


def paper_d(s_max: float) -> float:
    if s_max > 0.80:
        return 1.0 + 0.3 * s_max
    if s_max > 0.65:
        return 2.0 + 0.5 * s_max
    return 3.0


def test_paper_yaml_is_the_papers_high_level_planner():
    cfg = load_vln_config("paper")
    # The paper's rule constants, and every option beyond the paper off.
    assert cfg.rules == RulesConfig(s_turn=0.65, s_near=0.80, d_near_m=1.0, d_near_gain_m=0.3, d_mid_m=2.0,
                                    d_mid_gain_m=0.5, d_explore_m=3.0, center_margin=0.0)
    assert cfg.goal_clearance_m == 0.0
    assert cfg.policy == "paper"
    assert cfg.scorer.startswith("clip:") and cfg.pretrained is None     # the paper scores regions with CLIP
    # The policy the YAML builds gives the paper's (theta_cmd, d_cmd) at and around every threshold.
    policy = make_policy(cfg.policy, cfg.rules, cfg.look_around)
    heads = np.array([0.4, 0.05, -0.3])                # phi of the left, center, right regions (rad)
    eps = 1e-9
    for s in (0.0, 0.3, 0.65 - eps, 0.65, 0.65 + eps, 0.72, 0.80, 0.80 + eps, 0.93, 1.0):
        for best in (0, 1, 2):
            scores = np.full(3, s / 2)
            scores[best] = s
            cmd = policy.decide(scores, heads)
            assert cmd.theta_cmd_rad == paper_theta(s, heads[best] if s > 0 else 0.0)
            assert cmd.d_cmd_m == pytest.approx(paper_d(s), abs=1e-12)
    # The paper's low-score rule is "3 m straight ahead", whatever came before (no look-around).
    assert [policy.decide(np.array([0.2, 0.1, 0.3]), heads).theta_cmd_rad for _ in range(6)] == [0.0] * 6


def test_paper_yaml_stop_rule_is_the_papers():
    # "center for several consecutive frames and exceeds the threshold": the count (k) and the
    # threshold are not given in the paper; here: several (k >= 2), strict, center only.
    cfg = load_vln_config("paper")
    assert cfg.stop.max_depth_m is None and cfg.stop.hold_m is None and cfg.stop.approach_m == 0
    k, thr = cfg.stop.k, cfg.stop.threshold
    assert k >= 2 and cfg.rules.s_turn <= thr < 1.0
    rule = StopRule(cfg.stop)
    heads = np.array([0.4, 0.0, -0.3])
    above = min(thr + 0.05, 1.0)

    def decide(scores):
        return rule.update(paper_command(np.array(scores), heads, cfg.rules))

    assert not any(decide([0.0, above, 0.0]) for _ in range(k - 1))
    assert not decide([min(above + 0.01, 1.0), above - 0.01, 0.0])             # left best: the count resets
    assert not any(decide([0.0, above, 0.0]) for _ in range(k - 1))
    assert not decide([0.0, thr, 0.0])                                         # at the threshold: not "exceeds"
    assert not any(decide([0.0, above, 0.0]) for _ in range(k - 1))
    assert decide([0.0, above, 0.0])                                           # k in a row: reached


def test_default_yaml_extends_the_best_measured_config_explore():
    # default.yaml names explore.yaml as its base (no copy of it); the paper stays at hand.
    assert load_yaml(CONFIG_ROOT / "vln" / "default.yaml") == {"base": "explore"}
    assert load_vln_config("default") == load_vln_config("explore")
    assert load_vln_config("default").policy == "explore" and load_vln_config("paper").policy == "paper"


def test_a_config_inherits_from_its_base_and_a_bad_chain_is_one_line(tmp_path):
    (tmp_path / "a.yaml").write_text("base: explore\nstop: {k: 5}\nexplore: {frontiers: {clearance_m: 0.3}}\n")
    cfg, explore = load_vln_config(str(tmp_path / "a.yaml")), load_vln_config("explore")
    assert cfg.stop.k == 5 and cfg.stop.hold_m == explore.stop.hold_m            # merged key by key
    assert cfg.explore.frontiers.clearance_m == 0.3 and cfg.explore.lookahead_m == explore.explore.lookahead_m
    (tmp_path / "b.yaml").write_text("base: c.yaml\n")
    (tmp_path / "c.yaml").write_text("base: b.yaml\n")
    with pytest.raises(ConfigError, match="a cycle") as err:
        load_vln_config(str(tmp_path / "b.yaml"))
    assert err.value.key == "base"
    (tmp_path / "d.yaml").write_text("base: nosuch\n")
    with pytest.raises(ConfigError, match="not a shipped vln config"):
        load_vln_config(str(tmp_path / "d.yaml"))
    (tmp_path / "e.yaml").write_text("base: 3\n")
    with pytest.raises(ConfigError, match="must name a vln config"):
        load_vln_config(str(tmp_path / "e.yaml"))


@pytest.mark.parametrize("override", ["stop.near_pixels_m=1.0", "stop.depth_where=best_third", "stop.depth_statistic=min"])
def test_a_stop_refinement_without_the_range_it_refines_is_refused(override):
    with pytest.raises(ConfigError, match="does nothing without stop.max_depth_m") as err:
        load_vln_config("paper", [override])
    assert err.value.key == override.split("=")[0]
    assert load_vln_config("paper", [override, "stop.max_depth_m=1.0"]).stop.max_depth_m == 1.0


def test_overrides_and_errors():
    assert load_vln_config(overrides=["stop.k=5", "policy=look_around"]).stop.k == 5
    src = str(CONFIG_ROOT / "vln" / "default.yaml")
    for override, key in [("stop.k=0", "stop.k"), ("rules.s_turn=1.5", "rules.s_turn"),
                          ("rules.bogus=1", "rules.bogus"), ("stop.threshold=0.5", "stop.threshold")]:
        with pytest.raises(ConfigError) as err:
            load_vln_config(overrides=[override])
        assert (err.value.source, err.value.key) == (src, key)
    with pytest.raises(ConfigError, match="look_around"):
        load_vln_config(overrides=["policy=wander"])


def test_a_choice_outside_its_list_names_the_key():
    with pytest.raises(ConfigError, match=r"stop\.depth_statistic.*median, min.*'mean'"):
        load_vln_config("default", ["stop.depth_statistic=mean"])
    assert load_vln_config("default", ["stop.depth_statistic=min"]).stop.depth_statistic == "min"


def test_explore_keys_need_the_explore_policy(tmp_path):
    # --policy paper on the default sets its explore keys aside; an explore.* key with another policy is refused.
    assert load_vln_config("default", ["policy=paper"]).policy == "paper"
    with pytest.raises(ConfigError, match="only with policy: explore") as err:
        load_vln_config("default", ["policy=paper", "explore.lookahead_m=2"])
    assert err.value.key == "explore.lookahead_m"
    (tmp_path / "mixed.yaml").write_text("policy: look_around\nexplore: {lookahead_m: 2.0}\n")
    with pytest.raises(ConfigError, match="only with policy: explore") as err:
        load_vln_config(str(tmp_path / "mixed.yaml"))
    assert err.value.key == "explore"
    assert load_vln_config("paper", ["policy=explore", "explore.lookahead_m=2"]).explore.lookahead_m == 2.0
