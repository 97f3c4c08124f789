"""Calibration in simulation: MuJoCo-rendered ArUco boards -> Alg. 1 recovers the hidden map."""

from __future__ import annotations

import importlib.util
import json

import numpy as np
import pytest

from cerlp_vln.embodiment import load_embodiment
from cerlp_vln.perception.calibration import MarkerDetector, marker_object_points
from cerlp_vln.perception.depth.simulated import SimulatedRelativeDepth
from cerlp_vln.app.assembly import SimCalibrationConfig
from cerlp_vln.evaluation.sim_calibration import run_sim_calibration
from cerlp_vln.sim.calibration_boards import boards_at, render_calibration_views

if importlib.util.find_spec("mujoco") is None:
    pytest.skip("mujoco is not installed", allow_module_level=True)

JACKAL = load_embodiment("jackal")  # one 320x240 camera: fast


def test_rendered_boards_are_detected_at_their_true_depth():
    cfg = SimCalibrationConfig()
    cam = JACKAL.cameras[0]
    (name, bgr, depth), = render_calibration_views(cam, [1.0], SimCalibrationConfig(views_per_distance=1).boards)
    obs = MarkerDetector(cam.intrinsics, cfg.marker_size_m).detect(bgr)
    boards = {b.marker_id: b for b in boards_at(cam, 1.0, cfg.boards, 0)}
    assert obs and {o.marker_id for o in obs} <= set(boards)
    for o in obs:
        b = boards[o.marker_id]
        true_z = (marker_object_points(cfg.marker_size_m) @ b.rotation.T + b.translation_m)[:, 2]
        np.testing.assert_allclose(o.depth_m, true_z, rtol=0.005)  # PnP on the rendered image: within 0.5 %


def test_sim_calibration_recovers_the_hidden_map_and_beats_no_correction():
    model = SimulatedRelativeDepth(maps={"front": (0.35, 0.06)}, noise_std=0.01, edge_blur_px=1.0, seed=2)
    res = run_sim_calibration(JACKAL, model, SimCalibrationConfig(test_rooms=2, poses_per_room=1, seed=2))
    fit = res["cameras"]["front"]["fits"]["calibrated: near+far, ridge"]
    assert fit["s1"] == pytest.approx(0.35, rel=0.03)
    assert fit["s2"] == pytest.approx(0.06, abs=0.004)  # 0.004 1/m is 2.4 % of depth at 6 m
    t = res["pooled"]
    assert t["calibrated: near+far, ridge"]["mae_m"] < 0.05
    assert t["calibrated: near+far, ridge"]["mae_m"] < 1.5 * t["hidden map (oracle: noise floor)"]["mae_m"]
    assert t["none (Z = 1/rel)"]["mae_m"] > 10 * t["calibrated: near+far, ridge"]["mae_m"]
    assert "not a depth model" in res["depth_source"]


def test_cli_calibrate_sim_json(capsys, tmp_path):
    from cerlp_vln.cli import main

    out = tmp_path / "sim.json"
    assert main(["calibrate", "--sim", "--robot", "jackal", "--test-rooms", "1", "--json", "--out", str(out)]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == json.loads(out.read_text())
    assert set(printed["pooled"]) >= {"none (Z = 1/rel)", "calibrated: near+far, ridge",
                                      "calibrated: near only, plain LS"}


def test_cli_real_path_still_requires_its_inputs(capsys):
    from cerlp_vln.cli import main

    assert main(["calibrate", "--images", "x"]) == 2
    assert "--camera" in capsys.readouterr().err
