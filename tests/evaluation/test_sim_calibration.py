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


def test_every_shipped_cameras_boards_stand_above_the_floor_and_dmr7_calibrates():
    """Boards on the optical axis of a low or pitched camera used to sink into the floor at 3 m
    (DMR7: every far marker hidden, so calibration failed; DMR6: the lower marker rows)."""
    from cerlp_vln.app.assembly import calibrate_in_sim
    from cerlp_vln.config import list_configs
    from cerlp_vln.perception.calibration import marker_object_points

    cfg = SimCalibrationConfig()
    for robot in list_configs("robots"):
        for cam in load_embodiment(robot).cameras:
            t = cam.base_from_optical
            for d in (cfg.near_m, cfg.far_m):
                for view in range(cfg.views_per_distance):
                    for b in boards_at(cam, d, cfg.boards, view):
                        corners = marker_object_points(cfg.marker_size_m) @ b.rotation.T + b.translation_m
                        z = corners @ t[:3, :3].T + t[:3, 3]
                        assert z[:, 2].min() >= 0.0199, (robot, cam.name, d, view)
    dmr7 = load_embodiment("dmr7")
    model = SimulatedRelativeDepth(maps={"front": (0.32, 0.05)}, noise_std=0.01, edge_blur_px=1.0, seed=2)
    corr = calibrate_in_sim(dmr7, model, cfg)["front"]
    assert corr.s1 == pytest.approx(0.32, rel=0.03) and corr.s2 == pytest.approx(0.05, abs=0.005)
