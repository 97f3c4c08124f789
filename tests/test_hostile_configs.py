"""Hostile configs: YAML that expands without bound, values that
size an allocation or a loop, and physically impossible values are each one ConfigError line
naming the file and the key, raised at load, before anything is built."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cerlp_vln.config import CONFIG_ROOT, apply_overrides, list_configs, load_yaml, parse_yaml
from cerlp_vln.embodiment import load_camera_info, load_embodiment
from cerlp_vln.errors import ConfigError, InputError
from cerlp_vln.planning.dwa.planner import load_dwa_cfg
from cerlp_vln.planning.global_path import GlobalPathCfg, Costmap
from cerlp_vln.planning.safety import load_safety_config
from cerlp_vln.vln.config import load_vln_config
from tests.hostile_files import billion_laughs, run_child

REPO = Path(__file__).resolve().parents[1]
CAMERA = CONFIG_ROOT / "cameras" / "orbbec_femto_bolt_rgb.yaml"
ONE_CAMERA_ROBOT = CONFIG_ROOT / "robots" / "dmr6.yaml"


def _one_line(exc: pytest.ExceptionInfo, *culprits: str) -> str:
    text = str(exc.value)
    assert "\n" not in text
    for culprit in culprits:
        assert culprit in text, (culprit, text)
    return text


# -- 1. anchors and aliases ----------------------------------------------------------------------

def test_billion_laughs_is_refused_at_once_naming_file_and_line(tmp_path):
    path = tmp_path / "laughs.yaml"
    path.write_text(billion_laughs())
    with pytest.raises(ConfigError) as exc:     # refused while composing: nothing was expanded
        load_yaml(path)
    _one_line(exc, f"{path}:1", "anchors and aliases are not allowed")


@pytest.mark.parametrize("text, line", [
    ("a: 1\nb: *nothing\n", 2),               # an alias, even of an anchor never defined
    ("a: 1\nb: &x 2\n", 2),                   # an anchor alone
    ("a:\n  - 1\n  - &x {q: 1}\n", 3),        # deep in a list
    ("base: &b {q: 1}\nc:\n  <<: *b\n", 1),   # merge keys use them too
])
def test_any_anchor_or_alias_is_refused_with_its_line(text, line):
    with pytest.raises(ConfigError) as exc:
        parse_yaml(text, "f.yaml")
    _one_line(exc, f"f.yaml:{line}", "anchors and aliases")


def test_an_override_value_with_an_alias_is_refused_naming_the_override():
    with pytest.raises(ConfigError) as exc:
        apply_overrides({"stop": {"k": 4}}, ["stop.k=*a"])
    _one_line(exc, "--set", "stop.k", "aliases")
    # A star that is not an alias is still a plain value.
    assert apply_overrides({"a": 1}, ["a='*a'"]) == {"a": "*a"}


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


@pytest.mark.parametrize("reader", ["robot", "camera", "vln", "dwa", "safety", "scene", "ros", "prompts",
                                    "calibration"])
def test_every_reader_of_a_user_yaml_refuses_aliases(tmp_path, reader):
    from cerlp_vln.perception.scale import load_calibration
    from cerlp_vln.ros.params import NodeConfig, load_params_file
    from cerlp_vln.sim.scenes import load_scene_config
    from cerlp_vln.vln.prompts import load_prompts

    path = _write(tmp_path / "x.yaml", "a: &x 1\nb: *x\n")
    load = {"robot": load_embodiment, "camera": load_camera_info, "vln": load_vln_config, "dwa": load_dwa_cfg,
            "safety": load_safety_config, "scene": load_scene_config, "prompts": load_prompts,
            "ros": lambda p: load_params_file(p, NodeConfig), "calibration": load_calibration}[reader]
    with pytest.raises(ConfigError) as exc:
        load(path)
    _one_line(exc, f"{path}:1", "anchors and aliases")


def test_billion_laughs_with_set_through_the_cli_costs_nothing(tmp_path):
    """Before: the aliases were expanded by the deep copy ``--set`` makes (gigabytes)."""
    path = _write(tmp_path / "laughs.yaml", billion_laughs())
    use = run_child(["run", "find a chair", "--vln-config", str(path), "--set", "stop.k=4",
                     "--out", str(tmp_path / "logs")], tmp_path, timeout_s=60)
    assert use.rc == 2
    assert use.stderr.strip().count("\n") == 0 and f"{path}:1" in use.stderr
    assert use.max_resident_kb < 500 * 1024, use       # the CLI before any model: ~200 MB
    assert not (tmp_path / "logs").exists()


# -- shipped configs -----------------------------------------------------------------------------

@pytest.mark.parametrize("robot", list_configs("robots"))
def test_every_shipped_robot_and_its_safety_config_still_load(robot):
    emb = load_embodiment(robot)
    assert load_safety_config("default", robot, limits=emb.limits).recovery.time_allowance > 0


def test_every_other_shipped_config_still_loads():
    from cerlp_vln.ros.params import NodeConfig, load_params_file
    from cerlp_vln.train.config import load_train_config

    for name in list_configs("cameras"):
        assert load_camera_info(CONFIG_ROOT / "cameras" / f"{name}.yaml").width >= 16
    for name in list_configs("vln"):
        load_vln_config(name)
    for name in list_configs("train"):
        load_train_config(CONFIG_ROOT / "train" / f"{name}.yaml")
    load_params_file(CONFIG_ROOT / "ros" / "robot_example.yaml", NodeConfig)
    assert load_dwa_cfg().global_path.resolution_m == 0.05
    # The per-robot block (written out, no more anchors) is still merged in.
    assert load_safety_config("default", "dmr3").collision_monitor.footprint_margin_m == 0.05
    assert load_safety_config("default", "jackal").collision_monitor.footprint_margin_m == 0.0


# -- 2. values that size an allocation or a loop; 3. impossible values ----------------------------

@pytest.mark.parametrize("override, key, words", [
    ("v_samples=1000000", "v_samples", "<= 200"),
    ("w_samples=0", "w_samples", ">= 3"),
    ("sim_dt_s=1e-9", "sim_dt_s", ">= 0.005"),
    ("sim_time_s=1e6", "sim_time_s", "<= 10"),
    ("global_path.resolution_m=0", "global_path.resolution_m", ">= 0.01"),
    ("global_path.resolution_m=-1", "global_path.resolution_m", ">= 0.01"),
    ("global_path.margin_m=-1", "global_path.margin_m", ">= 0"),
    ("global_path.lookahead_m=-1", "global_path.lookahead_m", "> 0"),
    ("global_path.replan_period_s=-0.5", "global_path.replan_period_s", ">= 0"),
    ("goal_tolerance_m=-0.1", "goal_tolerance_m", ">= 0"),
    ("critics.obstacle.weight=-1", "critics.obstacle.weight", ">= 0"),
    ("critics.obstacle.scale_m=0", "critics.obstacle.scale_m", "> 0"),
    ("v_min_mps=-1", "v_min_mps", ">= 0"),
])
def test_dwa_ranges_name_the_key(override, key, words):
    with pytest.raises(ConfigError) as exc:
        load_dwa_cfg("dwa", [override])
    _one_line(exc, "dwa.yaml", f"'{key}'", words)


def test_dwa_products_are_checked_before_a_tick_allocates_them():
    # Each count within its range, their product 200 x 400 targets x 2000 steps: 1.6e8 rollout steps.
    with pytest.raises(ConfigError) as exc:
        load_dwa_cfg("dwa", ["v_samples=200", "w_samples=400", "sim_dt_s=0.005"])
    _one_line(exc, "v_samples x w_samples", "rollout steps")
    with pytest.raises(ConfigError) as exc:
        load_dwa_cfg("dwa", ["global_path.margin_m=1000"])
    _one_line(exc, "global_path", "margin_m", "cells")


def test_the_global_path_grid_is_capped_when_start_and_goal_are_far_apart():
    with pytest.raises(InputError, match="cells at global_path.resolution_m"):
        Costmap(GlobalPathCfg(), np.zeros(2), np.array([1e6, 0.0]), 0.25)
    grid = Costmap(GlobalPathCfg(), np.zeros(2), np.array([10.0, 0.0]), 0.25)
    assert grid.occ.size < 1e6


@pytest.mark.parametrize("override, key, words", [
    ("explore.occupancy.resolution_m=0", "explore.occupancy.resolution_m", ">= 0.01"),
    ("explore.occupancy.size_m=-1", "explore.occupancy.size_m", "> 0"),
    ("explore.occupancy.size_m=1e6", "explore.occupancy", "cells"),
    ("explore.lookahead_m=-1", "explore.lookahead_m", "> 0"),
])
def test_episode_map_ranges_name_the_key(override, key, words):
    with pytest.raises(ConfigError) as exc:
        load_vln_config("default", [override])
    _one_line(exc, f"'{key}", words)


@pytest.mark.parametrize("override, key, words", [
    ("collision_monitor.simulation_time_step=1e-9", "collision_monitor.simulation_time_step", ">= 0.001"),
    ("collision_monitor.simulation_time_step=5", "collision_monitor.simulation_time_step", "<= 1"),
    ("velocity_smoother.deadband_velocity=[-0.1, 0]", "velocity_smoother", "deadband_velocity must be >= 0"),
])
def test_safety_ranges_name_the_key(override, key, words):
    with pytest.raises(ConfigError) as exc:
        load_safety_config("default", "dmr1", [override])
    _one_line(exc, f"'{key}'", words)


def test_a_deadband_at_or_above_the_robots_limits_is_refused():
    limits = load_embodiment("dmr1").limits
    with pytest.raises(ConfigError) as exc:
        load_safety_config("default", "dmr1", [f"velocity_smoother.deadband_velocity=[{limits.v_max}, 0]"],
                           limits=limits)
    _one_line(exc, "'velocity_smoother.deadband_velocity[0]'", "v_max")
    with pytest.raises(ConfigError) as exc:
        load_safety_config("default", "dmr1", [f"velocity_smoother.deadband_velocity=[0, {limits.w_max + 1}]"],
                           limits=limits)
    _one_line(exc, "'velocity_smoother.deadband_velocity[1]'", "w_max")
    ok = load_safety_config("default", "dmr1", ["velocity_smoother.deadband_velocity=[0.01, 0.01]"], limits=limits)
    assert ok.velocity_smoother.deadband_velocity == (0.01, 0.01)


@pytest.mark.parametrize("robots, key, words", [
    ("{dmr1: 5}", "robots.dmr1", "must be a mapping"),
    ("[dmr1, dmr2]", "robots", "must be a mapping of robot name"),
    ("{dmr2: {collision_monitor: {footprint_margin: 0.1}}}", "robots.dmr2.collision_monitor.footprint_margin",
     "unknown key"),   # a typo under a robot this run does not use is found too
    ("{dmr2: {recovery: {backup_speed: -1}}}", "robots.dmr2.recovery.backup_speed", "> 0"),
])
def test_a_bad_robots_block_in_a_safety_config_is_refused_naming_the_key(tmp_path, robots, key, words):
    path = _write(tmp_path / "safety.yaml", f"robots: {robots}\n")
    with pytest.raises(ConfigError) as exc:
        load_safety_config(str(path), "dmr1")
    _one_line(exc, str(path), f"'{key}'", words)


def _robot(tmp_path: Path, old: str = "", new: str = "", camera_text: str | None = None) -> Path:
    """dmr6 (one camera) with ``old`` replaced by ``new``, its camera_info beside it."""
    (tmp_path / "cam.yaml").write_text(camera_text if camera_text is not None else CAMERA.read_text())
    text = ONE_CAMERA_ROBOT.read_text().replace("camera_info: orbbec_femto_bolt_rgb", "camera_info: cam.yaml")
    assert old in text
    return _write(tmp_path / "robot.yaml", text.replace(old, new))


@pytest.mark.parametrize("old, new, key, words", [
    ("h_min: 0.05", "h_min: -0.1", "scan.h_min", ">= 0"),
    ("z: 0.20", "z: -0.05", "cameras[0].mount.z", ">= 0"),
    ("name: front", "name: ''", "cameras[0]", "name must not be empty"),
    ("name: front", "name: '  '", "cameras[0]", "name must not be empty"),
    ("bins: 360", "bins: 10000000", "scan.bins", "<= 36000"),
])
def test_impossible_robot_values_name_the_key(tmp_path, old, new, key, words):
    path = _robot(tmp_path, old, new)
    with pytest.raises(ConfigError) as exc:
        load_embodiment(path)
    _one_line(exc, str(path), f"'{key}'", words)


def test_too_many_cameras_are_refused_before_any_camera_info_is_read(tmp_path):
    path = _robot(tmp_path)
    line = next(l for l in path.read_text().splitlines() if "camera_info: cam.yaml" in l)
    many = "\n".join(line.replace("name: front", f"name: c{i}").replace("cam.yaml", "missing.yaml")
                     for i in range(17))
    path.write_text(path.read_text().replace(line, many))
    with pytest.raises(ConfigError) as exc:
        load_embodiment(path)
    _one_line(exc, "'cameras'", "at most 16 cameras, got 17")


@pytest.mark.parametrize("key, value", [("image_width", 1), ("image_width", 15), ("image_height", 4097),
                                        ("image_width", 20000)])
def test_camera_image_sizes_outside_16_to_4096_are_refused(tmp_path, key, value):
    old = {"image_width": "image_width: 640", "image_height": "image_height: 360"}[key]
    cam = CAMERA.read_text().replace(old, f"{key}: {value}")
    path = _robot(tmp_path, camera_text=cam)
    with pytest.raises(ConfigError) as exc:
        load_embodiment(path)
    _one_line(exc, "cam.yaml", f"'{key}'", "from 16 to 4096")
    edge = CAMERA.read_text().replace(old, f"{key}: {16 if value < 16 else 4096}")
    (tmp_path / "cam.yaml").write_text(edge)
    assert load_embodiment(path).cameras[0].intrinsics.width in (640, 16, 4096)
