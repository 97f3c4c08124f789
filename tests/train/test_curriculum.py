"""Curriculum stages: the shipped config covers every shipped robot; sampling honours the caps; promotion."""

import numpy as np
import pytest

from cerlp_vln.config import CONFIG_ROOT, list_configs
from cerlp_vln.embodiment import load_embodiment
from cerlp_vln.errors import ConfigError
from cerlp_vln.train.curriculum import Curriculum, load_curriculum, sample_bodies, sample_limits
from cerlp_vln.train.config import load_train_config

SHIPPED = CONFIG_ROOT / "train" / "dclp.yaml"


@pytest.mark.parametrize("robot", list_configs("robots"))
def test_last_stage_covers_every_shipped_robot(robot):
    last = load_curriculum(SHIPPED).stages[-1]
    e = load_embodiment(robot)
    lf, lr, hw = e.body.l_front, e.body.l_rear, e.body.width / 2
    inside = lambda iv, x: iv[0] <= x <= iv[1]  # noqa: E731
    assert inside(last.l_front_m, lf) and inside(last.l_rear_m, lr) and inside(last.half_width_m, hw)
    assert hw <= last.half_width_max_ratio * (lf + lr) / 2
    lim = e.limits
    assert inside(last.v_max_mps, lim.v_max) and inside(last.w_max_radps, lim.w_max)
    assert inside(last.a_v_max_mps2, lim.a_v_max) and inside(last.a_w_max_radps2, lim.a_w_max)


def test_stages_widen_and_get_harder():
    stages = load_curriculum(SHIPPED).stages
    for a, b in zip(stages[:-1], stages[1:]):
        assert b.world_difficulty >= a.world_difficulty
        for key, (lo, hi) in a.intervals().items():
            assert b.intervals()[key][0] <= lo and b.intervals()[key][1] >= hi, key


def test_sampling_respects_ranges_and_the_half_width_cap():
    st = load_curriculum(SHIPPED).stages[0]          # ratio 1.0: W/2 <= (L_front + L_rear)/2
    rng = np.random.default_rng(0)
    b, lim = sample_bodies(st, 5000, rng), sample_limits(st, 5000, rng)
    assert np.all((b[:, 0] >= 0.10) & (b[:, 0] <= 0.30)) and np.all(b[:, 2] >= 0.10)
    assert np.all(b[:, 2] <= np.minimum(0.25, (b[:, 0] + b[:, 1]) / 2) + 1e-6)
    assert np.all((lim[:, 0] >= 0.3) & (lim[:, 0] <= 1.0))
    # same seed -> same draws
    assert np.array_equal(sample_bodies(st, 4, np.random.default_rng(3)), sample_bodies(st, 4, np.random.default_rng(3)))


def test_promotion_needs_a_full_window_at_the_threshold(tiny_curriculum):
    cur = Curriculum(tiny_curriculum)                 # window 20, threshold 0.9
    assert not cur.record(np.ones(19, bool))          # window not full yet
    assert cur.index == 0
    assert cur.record(np.ones(1, bool))               # 20/20 >= 0.9 -> stage 1
    assert cur.index == 1 and cur.success_rate == 0.0
    cur.record(np.ones(40, bool))
    assert cur.index == 1                             # last stage is never left


def test_bad_interval_names_the_key(tmp_path):
    text = SHIPPED.read_text().replace("l_front_m: [0.10, 0.30]", "l_front_m: [0.30, 0.10]", 1)
    bad = tmp_path / "dclp.yaml"
    bad.write_text(text)
    with pytest.raises(ConfigError, match=r"curriculum.stages\[0\].l_front_m"):
        load_train_config(bad)


def test_a_run_can_start_in_a_later_stage(tiny_curriculum):
    import dataclasses

    cur = Curriculum(dataclasses.replace(tiny_curriculum, start_stage=1))    # fine-tuning: the last stage
    assert cur.index == 1 and cur.stage is tiny_curriculum.stages[1]


def test_start_stage_past_the_last_names_the_key(tmp_path):
    bad = tmp_path / "dclp.yaml"
    bad.write_text(SHIPPED.read_text().replace("curriculum:\n", "curriculum:\n  start_stage: 9\n", 1))
    with pytest.raises(ConfigError, match=r"curriculum.start_stage"):
        load_train_config(bad)
