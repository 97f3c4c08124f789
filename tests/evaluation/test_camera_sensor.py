"""Cameras in the loop on BARN: the scan comes from rendered images through the depth model,
the scale correction calibrated in simulation and visual-to-scan, the lidar filling the rest."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cerlp_vln.evaluation.camera_sensor import CameraScanner, camera_bins
from cerlp_vln.evaluation.barn import TrialSpec, run_trial
from cerlp_vln.embodiment import load_embodiment
from cerlp_vln.perception.visual_to_scan import VisualToScan
from cerlp_vln.sim import barn


def test_front_camera_covers_75_degrees_and_the_ring_all_360():
    jackal = load_embodiment("jackal")
    grid = VisualToScan(jackal).grid
    seen = camera_bins(jackal, grid)
    # 1-degree bins centred at +-0.5, +-1.5, ...; the camera's HFOV is 2 atan(160 / 208.5) = 75.004 deg,
    # so centres -37.5 .. +37.5 are within half of it: 76 bins.
    assert seen.sum() == 76 and seen[grid.bin_index(np.array([0.0]))[0]]
    assert camera_bins(load_embodiment("jackal_ring"), grid).all()


def test_camera_scan_sees_the_barn_cylinders_where_the_lidar_does(barn_dir):
    jackal = load_embodiment("jackal")
    world = barn.load_world(barn_dir, 1)
    cam = CameraScanner(jackal, world.spec, "camera", depth="simulated", seed=0)
    try:
        # Facing the field from a point inside the entry corridor.
        pose = np.array([-2.25, 4.5, math.pi / 2])
        scan = cam.scan(pose, None)
    finally:
        cam.close()
    from cerlp_vln.sim.world2d.world import BatchedWorld

    sim = BatchedWorld([world.spec], 1, jackal.lidar)
    res = sim.reset([0], 0, pose[None], np.zeros((1, 2)), jackal.body, jackal.limits)
    lidar = sim.scan(0)
    front = camera_bins(jackal, scan.grid)
    both = front & (scan.ranges < 5.0) & (lidar.ranges < 5.0)   # lidar grid = scan grid: 360 bins
    assert both.sum() > 10
    # Simulated depth (1% noise) through the calibrated correction: ranges agree within ~5%.
    rel_err = np.abs(scan.ranges[both] - lidar.ranges[both]) / lidar.ranges[both]
    assert np.median(rel_err) < 0.05
    assert np.all(scan.ranges[~front] == scan.range_max)   # camera only: nothing outside its view
    del res


@pytest.mark.slow
def test_one_camera_plus_lidar_barn_trial_end_to_end(barn_dir):
    from cerlp_vln.app import assembly

    spec = TrialSpec(str(barn_dir), 1, 0, "dwa", "jackal", 0.5, 0, sensor="camera+lidar")
    row = run_trial(spec)
    assert row["status"] == "success" and row["metric_paper"] > 0.3
    # A trial is the same whether the process calibrated just before it or long ago.
    assembly._CALIBRATIONS.clear()
    assert run_trial(spec) == row
