"""Config loading: every shipped config loads; every bad config names the file and the key."""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest

from cerlp_vln.config import CONFIG_ROOT, list_configs
from cerlp_vln.embodiment import load_camera_info, load_embodiment
from cerlp_vln.errors import ConfigError

ROBOTS = list_configs("robots")


@pytest.mark.parametrize("name", ROBOTS)
def test_every_shipped_robot_loads(name):
    e = load_embodiment(name)
    assert e.name == name
    assert e.body.height > e.scan.h_min
    assert e.cameras, "every shipped robot has at least one camera"


@pytest.mark.parametrize("name", list_configs("cameras"))
def test_every_shipped_camera_loads(name):
    intr = load_camera_info(CONFIG_ROOT / "cameras" / f"{name}.yaml")
    assert intr.fx > 0 and 0 < intr.cx < intr.width


def test_table_iii_values():
    # Paper Table III, DMR2: L_front 0.15, L_rear 0.45, W 0.40, camera 0.42 m high, +0.03 m ahead.
    e = load_embodiment("dmr2")
    assert (e.body.l_front, e.body.l_rear, e.body.width) == (0.15, 0.45, 0.40)
    assert {c.name for c in e.cameras} == {"front", "left", "right"}
    assert all(c.mount.z == 0.42 and c.mount.x == 0.03 for c in e.cameras)
    # Three C100s at 120 deg steps, each wider than 120 deg, cover 360 deg.
    assert e.cameras[0].intrinsics.hfov_rad > math.radians(120)
    j = load_embodiment("jackal")
    assert (j.body.l_front, j.body.l_rear, j.body.width, j.limits.v_max) == (0.21, 0.21, 0.5, 0.5)
    assert abs(math.degrees(j.cameras[0].intrinsics.hfov_rad) - 75.0) < 0.1


def test_camera_optical_frame_follows_rep103():
    # A camera looking forward: optical z is base x, optical x (right) is base -y, optical y (down) is base -z.
    cam = load_embodiment("jackal").cameras[0]
    r = cam.base_from_optical[:3, :3]
    np.testing.assert_allclose(r @ [0, 0, 1], [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(r @ [1, 0, 0], [0, -1, 0], atol=1e-12)
    np.testing.assert_allclose(r @ [0, 1, 0], [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(cam.base_from_optical[:3, 3], [0.12, 0.0, 0.35])


def test_overrides_are_validated_like_the_file():
    e = load_embodiment("dmr1", ["limits.v_max=1.0", "scan.bins=90"])
    assert e.limits.v_max == 1.0 and e.scan.bins == 90
    with pytest.raises(ConfigError, match="limits.v_max"):
        load_embodiment("dmr1", ["limits.v_max=-1"])


GOOD = """
name: r
body: {l_front: 0.2, l_rear: 0.2, width: 0.4, height: 0.5}
limits: {v_max: 0.5, w_max: 1.0, a_v_max: 1.0, a_w_max: 1.0}
cameras:
  - {name: front, camera_info: cam.yaml, mount: {x: 0.1, z: 0.3}}
"""
CAM = """
image_width: 320
image_height: 240
camera_matrix: {rows: 3, cols: 3, data: [200.0, 0, 159.5, 0, 200.0, 119.5, 0, 0, 1]}
distortion_model: plumb_bob
distortion_coefficients: {rows: 1, cols: 5, data: [0, 0, 0, 0, 0]}
"""


def _write(tmp_path, robot: str, cam: str = CAM):
    (tmp_path / "cam.yaml").write_text(textwrap.dedent(cam))
    p = tmp_path / "robot.yaml"
    p.write_text(textwrap.dedent(robot))
    return p


def test_good_user_config_with_local_camera_file(tmp_path):
    e = load_embodiment(_write(tmp_path, GOOD))
    assert e.cameras[0].intrinsics.fx == 200.0 and e.cameras[0].mount.z == 0.3


@pytest.mark.parametrize("robot, cam, key, message", [
    (GOOD.replace("width: 0.4", "widht: 0.4"), CAM, "body.widht", "unknown key"),
    (GOOD.replace("width: 0.4, ", ""), CAM, "body.width", "missing"),
    (GOOD.replace("l_front: 0.2", "l_front: -0.2"), CAM, "body.l_front", "> 0"),
    (GOOD.replace("v_max: 0.5", "v_max: fast"), CAM, "limits.v_max", "number"),
    (GOOD.replace("x: 0.1", "x: 0.1, pitchh: 0.2"), CAM, "cameras[0].mount.pitchh", "unknown key"),
    (GOOD.replace("cam.yaml", "nope.yaml"), CAM, "cameras[0].camera_info", "neither a file"),
    (GOOD, CAM.replace("0, 0, 1]}", "0, 1]}"), "camera_matrix", "data has 8 entries"),
    (GOOD, CAM.replace("[200.0, 0, 159.5", "[-200.0, 0, 159.5"), "camera_matrix", "fx, fy > 0"),
    (GOOD, CAM.replace("cols: 5, data: [0, 0, 0, 0, 0]", "cols: 3, data: [0, 0, 0]"), "distortion_coefficients",
     "5 coefficients"),
    (GOOD, CAM.replace("image_width: 320", "image_width: 0"), "image_width", "positive integer"),
    (GOOD, CAM + "\nfocal: 3\n", "focal", "unknown key"),
])
def test_bad_config_names_file_and_key(tmp_path, robot, cam, key, message):
    path = _write(tmp_path, robot, cam)
    with pytest.raises(ConfigError) as err:
        load_embodiment(path)
    text = str(err.value)
    assert f"'{key}'" in text and message in text
    expected_file = "cam.yaml" if robot == GOOD else "robot.yaml"
    assert expected_file in text


def test_unknown_robot_lists_known_ones():
    with pytest.raises(ConfigError, match="dmr1"):
        load_embodiment("dmr99")


def test_malformed_yaml_names_the_file(tmp_path):
    p = tmp_path / "robot.yaml"
    p.write_text("body: {l_front: [\n")
    with pytest.raises(ConfigError, match="robot.yaml.*not valid YAML"):
        load_embodiment(p)
