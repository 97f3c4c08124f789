"""Region scores projected into the value map over the right wedges, for a camera yawed 90 deg."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cerlp_vln.embodiment import Camera, Intrinsics, Mount
from cerlp_vln.mapping.occupancy import OccupancyConfig, OccupancyGrid
from cerlp_vln.mapping.value_map import ValueMap
from cerlp_vln.scan import Scan, ScanGrid
from cerlp_vln.vln.explore import camera_wedges

# 300 px wide, fx 150, cx 149.5: the image edges (x = -0.5, 299.5) are at atan(150/150) = 45 deg off
# the axis; the region edges (x = 99.5, 199.5) at atan(50/150) = 18.43 deg. Yawed +90 deg (looking
# left, +y): left region at bearings 108.4..135 deg, center 71.6..108.4, right 45..71.6.
CAM = Camera("left", Intrinsics(300, 200, 150.0, 150.0, 149.5, 99.5), Mount(yaw=math.pi / 2))
SCAN = Scan(ScanGrid(360, 2 * math.pi, 0.05, 10.0), np.full(360, 2.0, dtype=np.float32))   # a wall 2 m around


def value_at(vm: ValueMap, bearing_deg: float, dist_m: float) -> tuple[float, float]:
    b = math.radians(bearing_deg)
    i, j = vm.grid.cell([dist_m * math.cos(b), dist_m * math.sin(b)])
    return float(vm.value[j, i]), float(vm.confidence[j, i])


def test_wedges_of_a_camera_yawed_90_deg():
    w = camera_wedges(CAM)
    assert w.axis_yaw_rad == pytest.approx(math.pi / 2)
    assert np.degrees(w.edges_rad) == pytest.approx([135.0, 90 + 18.435, 90 - 18.435, 45.0], abs=0.01)


def test_scores_go_into_the_right_wedge_out_to_the_depth_seen():
    vm = ValueMap(OccupancyGrid(OccupancyConfig(size_m=8.0), np.zeros(2)))
    vm.update(np.array([0.9, 0.5, 0.1]), camera_wedges(CAM), np.array([0.0, 0.0, 0.0]), SCAN)
    assert value_at(vm, 125, 1.0) == pytest.approx((0.9, math.cos(math.radians(35)) ** 2), abs=0.02)
    assert value_at(vm, 90, 1.5) == pytest.approx((0.5, 1.0), abs=0.01)
    assert value_at(vm, 55, 1.0)[0] == pytest.approx(0.1)
    for bearing, dist in ((-90, 1.0), (0, 1.0), (180, 1.0), (90, 3.0)):   # out of view, or past the wall
        assert value_at(vm, bearing, dist) == (0.0, 0.0)
    # The same camera on a robot facing -x (yaw 180 deg) writes its center region towards -y.
    vm2 = ValueMap(OccupancyGrid(OccupancyConfig(size_m=8.0), np.zeros(2)))
    vm2.update(np.array([0.9, 0.5, 0.1]), camera_wedges(CAM), np.array([0.0, 0.0, math.pi]), SCAN)
    assert value_at(vm2, -90, 1.5)[0] == pytest.approx(0.5) and value_at(vm2, 90, 1.5) == (0.0, 0.0)


def test_views_merge_by_confidence():
    vm = ValueMap(OccupancyGrid(OccupancyConfig(size_m=8.0), np.zeros(2)))
    w = camera_wedges(CAM)
    vm.update(np.array([0.0, 0.8, 0.0]), w, np.array([0.0, 0.0, 0.0]), SCAN)
    # Second view of the cell at bearing 90 deg, 1.5 m, from a robot turned by 30 deg: the cell is
    # then 30 deg off the axis, c = cos^2(30) = 0.75, in that view's right region (score 0.2).
    vm.update(np.array([0.0, 0.0, 0.2]), w, np.array([0.0, 0.0, math.radians(30)]), SCAN)
    i, j = vm.grid.cell([0.0, 1.5])
    cx, cy = vm.grid.center_world([i, j])
    b = math.atan2(cy, cx)                       # the cell centre's bearing (~90 deg)
    c1, c2 = math.cos(b - math.pi / 2) ** 2, math.cos(b - math.radians(120)) ** 2   # ~1 and ~0.75
    v, conf = value_at(vm, 90, 1.5)
    assert v == pytest.approx((c1 * 0.8 + c2 * 0.2) / (c1 + c2), abs=1e-9)
    assert conf == pytest.approx((c1 * c1 + c2 * c2) / (c1 + c2), abs=1e-9)
