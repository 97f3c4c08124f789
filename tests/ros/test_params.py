"""Parameters files map onto the same frozen dataclasses as the CLI, strictly."""

from __future__ import annotations

import pytest

from cerlp_vln.config import CONFIG_ROOT
from cerlp_vln.errors import ConfigError
from cerlp_vln.ros.params import NodeConfig, load_params_file, with_overrides


def test_shipped_example_loads():
    cfg = load_params_file(CONFIG_ROOT / "ros" / "robot_example.yaml", NodeConfig)
    assert cfg.planner == "dwa" and cfg.rate_hz == 10.0
    assert cfg.calibration == ("front=cal_front.yaml", "left=cal_left.yaml", "right=cal_right.yaml")
    assert cfg.camera_topic(cfg.image_topic, "left") == "left/image_raw"
    # CLI options over the file; None leaves the file's value
    assert with_overrides(cfg, planner="dclp", robot=None).planner == "dclp"


def test_unknown_key_and_bad_value_name_file_and_key(tmp_path):
    p = tmp_path / "p.yaml"
    p.write_text("/**:\n  ros__parameters:\n    stale_timeout: 0.5\n")
    with pytest.raises(ConfigError, match="stale_timeout"):
        load_params_file(p, NodeConfig)
    p.write_text("cerlp_vln:\n  ros__parameters:\n    rate_hz: -1.0\n")
    with pytest.raises(ConfigError, match=r"p\.yaml.*rate_hz"):
        load_params_file(p, NodeConfig)
    p.write_text("other_node:\n  ros__parameters: {}\n")
    with pytest.raises(ConfigError, match="ros__parameters"):
        load_params_file(p, NodeConfig)
