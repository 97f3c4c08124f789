"""The CLI end to end: calibrate on rendered ArUco images, scan, and exit code 2 on bad input."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import cv2
import numpy as np
import pytest
import yaml

from cerlp_vln.cli import main
from cerlp_vln.config import CONFIG_ROOT
from cerlp_vln.embodiment import load_camera_info, load_embodiment
from cerlp_vln.aruco_boards import board_facing_camera
from cerlp_vln.perception.synthetic_scenes import Box, relative_from_metric, render_aruco_view, render_depth

CAMERA = CONFIG_ROOT / "cameras" / "orbbec_femto_bolt_rgb.yaml"


@pytest.fixture
def calib_dirs(tmp_path):
    intr = load_camera_info(CAMERA)
    images, rel = tmp_path / "images", tmp_path / "rel"
    images.mkdir()
    rel.mkdir()
    for i, z in enumerate([0.8, 1.6, 3.0, 4.5]):
        img, depth = render_aruco_view(intr, [board_facing_camera(3, 0.3, 0.1 * z, 0.0, z, yaw_rad=0.25)])
        cv2.imwrite(str(images / f"shot{i}.png"), img)
        np.save(rel / f"shot{i}.npy", relative_from_metric(depth, 0.5, 0.02))
    return images, rel


def test_calibrate_json_and_yaml_feed_scan(calib_dirs, tmp_path, capsys):
    images, rel = calib_dirs
    out = tmp_path / "cal.yaml"
    rc = main(["calibrate", "--camera", str(CAMERA), "--images", str(images), "--marker-size", "0.3",
               "--rel-depth", str(rel), "--out", str(out), "--json"])
    assert rc == 0
    res = json.loads(capsys.readouterr().out)
    for key in ("s1", "s2", "n_images", "n_corners", "depth_min_m", "depth_max_m", "rmse_inv_depth"):
        assert key in res
    assert res["n_images"] == 4 and res["n_corners"] == 16
    assert res["s1"] == pytest.approx(0.5, rel=0.03)
    assert yaml.safe_load(out.read_text())["s1"] == pytest.approx(res["s1"])

    # The calibration turns a relative depth of a wall 2 m ahead back into a 2 m scan.
    cam = load_embodiment("dmr6").cameras[0]
    depth = render_depth(cam, [Box(2.0, 2.2, -5, 5, 0, 2)])
    np.save(tmp_path / "rel.npy", relative_from_metric(depth, 0.5, 0.02))
    rc = main(["scan", "--robot", "dmr6", "--rel-depth", str(tmp_path / "rel.npy"), "--calibration", str(out), "--json"])
    assert rc == 0
    scan = json.loads(capsys.readouterr().out)
    assert scan["ranges"][180] == pytest.approx(2.0, rel=0.03)   # the bin starting at 0 deg
    assert scan["range_max"] == 10.0 and len(scan["ranges"]) == 360


def test_calibrate_bad_inputs_exit_2_and_name_the_problem(calib_dirs, tmp_path, capsys):
    images, rel = calib_dirs
    base = ["calibrate", "--camera", str(CAMERA), "--marker-size", "0.3"]
    (rel / "shot2.npy").unlink()
    assert main(base + ["--images", str(images), "--rel-depth", str(rel)]) == 2
    assert "shot2.png" in capsys.readouterr().err
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(base + ["--images", str(empty), "--rel-depth", str(rel)]) == 2
    assert "no .png or .jpg" in capsys.readouterr().err
    # One distance only: refused with the reason.
    one = tmp_path / "one"
    one.mkdir()
    shutil.copy(images / "shot1.png", one / "shot1.png")
    assert main(base + ["--images", str(one), "--rel-depth", str(rel)]) == 2
    assert "near and a far" in capsys.readouterr().err


def test_scan_bad_inputs_exit_2(tmp_path, capsys):
    assert main(["scan", "--robot", "dmr6", "--depth", str(tmp_path / "missing.npy")]) == 2
    assert "missing.npy" in capsys.readouterr().err
    np.save(tmp_path / "cube.npy", np.zeros((2, 3, 4)))
    assert main(["scan", "--robot", "dmr6", "--depth", str(tmp_path / "cube.npy")]) == 2
    assert "(H, W)" in capsys.readouterr().err
    assert main(["scan", "--robot", "nosuchbot", "--example"]) == 2
    assert "nosuchbot" in capsys.readouterr().err
    assert main(["scan", "--robot", "dmr6", "--camera", "rear", "--example"]) == 2
    assert "rear" in capsys.readouterr().err


def test_scan_example_draws_a_picture(tmp_path, capsys):
    png = tmp_path / "scan.png"
    assert main(["scan", "--robot", "dmr6", "--example", "--plot", str(png)]) == 0
    img = cv2.imread(str(png))
    assert img is not None and img.shape[0] > 300
    assert "nearest obstacle" in capsys.readouterr().out


def test_console_script_runs_in_a_fresh_process():
    out = subprocess.run([sys.executable, "-m", "cerlp_vln", "--help"], capture_output=True, text=True, check=True)
    for cmd in ("calibrate", "scan", "bench"):
        assert cmd in out.stdout
