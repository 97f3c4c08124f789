"""configs/vln/*.yaml -> VlnConfig: the paper's values by default, strict errors."""

from __future__ import annotations

import pytest

from cerlp_vln.config import CONFIG_ROOT, list_configs
from cerlp_vln.errors import ConfigError
from cerlp_vln.vln.config import load_vln_config


def test_default_holds_the_papers_values():
    assert "default" in list_configs("vln")
    cfg = load_vln_config()
    r = cfg.rules
    assert (r.s_turn, r.s_near) == (0.65, 0.80)
    assert (r.d_near_m, r.d_near_gain_m, r.d_mid_m, r.d_mid_gain_m, r.d_explore_m) == (1.0, 0.3, 2.0, 0.5, 3.0)
    assert cfg.policy == "paper"   # the extension is never on by default
    assert cfg.scorer == "clip:ViT-B-32" and cfg.pretrained is None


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
