"""Hostile input to run / eval vln / ros / sim-ros and the files they read:
checked before any work, every refusal naming its culprit, nothing silently ignored."""

from __future__ import annotations

import os

import cv2
import numpy as np
import pytest

from cerlp_vln.config import apply_overrides
from cerlp_vln.errors import ConfigError, InputError
from tests.hostile_files import png_header


def test_an_unknown_target_is_refused_before_anything_is_built_or_printed(tmp_path, capsys, monkeypatch):
    """The target is checked before the navigator (seconds of torch, MuJoCo and calibration) is
    built: building it here fails the test."""
    from cerlp_vln.app import assembly
    from cerlp_vln.cli import main

    def built(*args, **kwargs):
        raise AssertionError("the navigator was built before the instruction was checked")

    monkeypatch.setattr(assembly, "sim_navigator", built)
    out = tmp_path / "logs"
    assert main(["run", "find a unicorn", "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert "unicorn" in captured.err and len(captured.err.strip().splitlines()) == 1
    assert captured.out == ""          # not even the config line
    assert not out.exists()


def test_preflight_checks_camera_weights_depth_and_target():
    from cerlp_vln.app import preflight
    from cerlp_vln.embodiment import load_embodiment
    from cerlp_vln.vln.config import load_vln_config
    from cerlp_vln.vln.prompts import load_prompts

    emb = load_embodiment("dmr6")   # one camera: front
    with pytest.raises(ConfigError, match=r"key 'camera'.*'left'.*its cameras: front"):
        preflight.check_camera(emb, load_vln_config("default", ["camera=left"]), "v.yaml")
    with pytest.raises(InputError, match="--planner 'nosuch'"):
        preflight.check_planner("nosuch")
    with pytest.raises(InputError, match="parameter depth 'nosuch'"):
        preflight.check_depth("nosuch", "parameter depth")
    preflight.check_depth("ground-truth")
    with pytest.raises(InputError, match="'unicorn' is not a known class"):
        preflight.check_sim_target("go to the unicorn", load_prompts())
    assert [t.class_name for t in preflight.check_sim_target("find a chair, then a sofa", load_prompts())] == \
        ["chair", "sofa"]


def test_weights_that_are_not_a_checkpoint_or_lack_their_config(tmp_path):
    from cerlp_vln.app.preflight import check_weights_file

    junk = tmp_path / "w.pt"
    junk.write_bytes(b"\x80\x04 a pickle, not a zip")
    with pytest.raises(ConfigError, match="not a PyTorch checkpoint"):
        check_weights_file(junk, "--planner-set")
    junk.write_bytes(b"PK\x03\x04rest")
    with pytest.raises(ConfigError, match=r"w\.json"):
        check_weights_file(junk, "--planner-set")
    with pytest.raises(ConfigError, match="no such weights file"):
        check_weights_file(tmp_path / "none.pt", "--planner-set")


def test_overrides_with_no_key_blame_the_option():
    for item in ["=5", "stop..k=4", " =1"]:
        with pytest.raises(ConfigError) as info:
            apply_overrides({"stop": {"k": 3}}, [item])
        assert info.value.source == f"--set {item}" and "no key" in info.value.message


def test_vln_config_policy_and_scorer_name_their_key_and_set_is_blamed():
    from cerlp_vln.config import overrides_blamed
    from cerlp_vln.vln.config import load_vln_config

    for item, key in [("policy=PAPER", "policy"), ("scorer=nosuch", "scorer"), ("scorer=clip:", "scorer")]:
        with pytest.raises(ConfigError) as info, overrides_blamed([item]):
            load_vln_config("default", [item])
        assert info.value.source == f"--set {item}" and info.value.key == key
    assert load_vln_config("default", ["scorer=oracle"]).scorer == "oracle"


def test_a_non_utf8_instruction_is_refused_naming_it():
    from cerlp_vln.vln.instruction import parse_instruction
    from cerlp_vln.vln.prompts import load_prompts

    with pytest.raises(InputError, match="instruction .*not UTF-8"):
        parse_instruction(os.fsdecode(b"find a \xff chair"), load_prompts())


def _prompt_file(n_classes: int) -> dict:
    return {"templates": ["a photo of a {}"], "background": ["a wall"],
            "classes": {f"class {i}": [f"synonym {i}"] for i in range(n_classes)}}


def test_prompt_classes_are_bounded_and_checked_once_each():
    from cerlp_vln.vln.prompts import MAX_CLASSES, MAX_ENTRIES, prompts_from_dict

    assert len(prompts_from_dict(_prompt_file(MAX_CLASSES), "p.yaml").classes) == MAX_CLASSES
    with pytest.raises(ConfigError, match=r"p\.yaml: key 'classes': holds 60000 classes"):
        prompts_from_dict(_prompt_file(60_000), "p.yaml")      # refused by its count, before any check
    many = {**_prompt_file(1), "background": [f"wall {i}" for i in range(MAX_ENTRIES + 1)]}
    with pytest.raises(ConfigError, match="key 'background'"):
        prompts_from_dict(many, "p.yaml")
    twice = {**_prompt_file(2), "classes": {"chair": ["seat"], "stool": ["seat"]}}
    with pytest.raises(ConfigError, match="'seat' also belongs to class 'chair'"):
        prompts_from_dict(twice, "p.yaml")


def test_an_image_is_refused_from_its_header_before_it_is_decoded(tmp_path):
    from cerlp_vln.fileio import decode_image, image_header_size, read_image

    bomb = tmp_path / "bomb.png"
    bomb.write_bytes(png_header(20000, 20000))
    with pytest.raises(InputError, match=r"bomb\.png: an image of 20000 x 20000 pixels"):
        read_image(bomb, "--images")
    for ext in (".png", ".jpg"):
        ok, data = cv2.imencode(ext, np.full((37, 53, 3), 90, np.uint8))
        assert image_header_size(data.tobytes()) == (53, 37)
        path = tmp_path / f"small{ext}"
        path.write_bytes(data.tobytes())
        assert read_image(path, "--images").shape == (37, 53, 3)
        with pytest.raises(InputError, match="damaged or truncated"):
            decode_image(data.tobytes()[: len(data) // 2], "half")
    assert image_header_size(b"not an image") is None
    with pytest.raises(InputError, match="not a PNG or JPEG"):
        decode_image(b"BM" + bytes(100), "a bitmap")


def test_output_names_longer_than_the_file_system_takes_are_refused_up_front(tmp_path):
    from cerlp_vln.fileio import check_output_dir, check_output_file

    with pytest.raises(InputError, match="--out .*300 bytes"):
        check_output_dir(tmp_path / ("x" * 300), "--out")
    with pytest.raises(InputError, match="--json .*longer than"):
        check_output_file(tmp_path / ("y" * 256 + ".json"), "--json")
    assert check_output_file(tmp_path / ("z" * 250 + ".json"), "--json")


def test_ros_topic_patterns_and_ranges_name_the_parameter(tmp_path):
    from cerlp_vln.ros.params import NodeConfig, SimConfig, load_params_file

    p = tmp_path / "p.yaml"
    for body, key in [("image_topic: '{cam}/image_raw'", "image_topic"), ("depth_topic: '{camera'", "depth_topic"),
                      ("rate_hz: 1.0e9", "rate_hz"), ("cmd_vel_topic: ''", "cmd_vel_topic")]:
        p.write_text(f"cerlp_vln:\n  ros__parameters:\n    {body}\n")
        with pytest.raises(ConfigError, match=rf"p\.yaml: key '{key}'"):
            load_params_file(p, NodeConfig)
    for body, key in [("render_width: 0", "render_width"), ("real_time_factor: 1.0e9", "real_time_factor")]:
        p.write_text(f"sim_ros:\n  ros__parameters:\n    {body}\n")
        with pytest.raises(ConfigError, match=rf"key '{key}'"):
            load_params_file(p, SimConfig, "sim_ros")


def test_ros_arguments_refuse_what_rcl_would_ignore(tmp_path):
    import argparse

    from cerlp_vln.commands.ros import ros_arguments
    from cerlp_vln.ros.params import SimConfig

    p = tmp_path / "params.yaml"
    p.write_text("cerlp_vln:\n  ros__parameters:\n    robto: dmr2\n")
    args = argparse.Namespace(params_file=p, ros_args=[])
    with pytest.raises(ConfigError, match="key 'robto': unknown key"):
        ros_arguments(args, [])
    with pytest.raises(ConfigError, match="key 'sim_ros': no `ros__parameters`"):
        ros_arguments(args, [], SimConfig, "sim_ros")
    p.write_text("sim_ros:\n  ros__parameters:\n    seed: 3\n")
    assert ros_arguments(args, [], SimConfig, "sim_ros")[:3] == ["--ros-args", "--params-file", str(p)]


def test_an_undeclared_ros_parameter_is_refused_by_the_node(monkeypatch):
    pytest.importorskip("rclpy")
    import rclpy
    from rclpy.parameter import Parameter

    from cerlp_vln.ros.params import NodeConfig, declare

    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.setenv("ROS_DOMAIN_ID", str(os.getpid() % 100 + 1))
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node("cerlp_vln", context=context,
                                 parameter_overrides=[Parameter("robto", Parameter.Type.STRING, "dmr2")])
        try:
            with pytest.raises(ConfigError, match="node 'cerlp_vln': key 'robto': unknown parameter"):
                declare(node, NodeConfig)
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


@pytest.mark.slow
def test_a_camera_pitched_down_says_what_run_can_do():
    """The scale calibration in simulation cannot see its boards: the error names the camera and
    --depth ground-truth, not calibrate's --min-spread."""
    import dataclasses

    from cerlp_vln.app.assembly import calibrate_in_sim
    from cerlp_vln.embodiment import load_embodiment
    from cerlp_vln.perception.depth import make_depth_model

    emb = load_embodiment("dmr6")
    cam = emb.cameras[0]
    pitched = dataclasses.replace(emb, cameras=(dataclasses.replace(
        cam, mount=dataclasses.replace(cam.mount, pitch=1.2)),))
    with pytest.raises(InputError) as info:
        calibrate_in_sim(pitched, make_depth_model("simulated"))
    message = str(info.value)
    assert "camera front" in message and "--depth ground-truth" in message and "--min-spread" not in message
