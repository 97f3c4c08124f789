"""The Scan type's bin rule, including the two edges pointcloud_to_laserscan gets wrong."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cerlp_vln.scan import Scan, ScanGrid, fuse_min, rebin, scan_from_points


def test_grid_layout_matches_laserscan_fields():
    g = ScanGrid(360, 2 * math.pi, 0.05, 10.0)
    assert g.angle_increment == pytest.approx(math.radians(1.0))
    # Bin centres at -179.5 .. 179.5 deg: ranges[k] is at angle_min + k * increment.
    assert math.degrees(g.angle_min) == pytest.approx(-179.5)
    assert math.degrees(g.angle_max) == pytest.approx(179.5)


def test_point_straight_ahead_lands_in_the_bin_starting_at_zero():
    g = ScanGrid(360, 2 * math.pi, 0.0, 10.0)
    s = scan_from_points(np.array([[2.0, 0.0]]), g)
    # Bin k covers [-180 + k, -180 + k + 1) deg, so 0 deg is bin 180.
    assert s.ranges[180] == pytest.approx(2.0)
    assert np.sum(s.ranges < 10.0) == 1


def test_full_circle_wraps_at_pi():
    g = ScanGrid(4, 2 * math.pi, 0.0, 10.0)
    # atan2(0, -1) = +pi exactly: the wrap puts it in bin 0, not one past the end.
    s = scan_from_points(np.array([[-3.0, 0.0]]), g)
    assert s.ranges.tolist() == [3.0, 10.0, 10.0, 10.0]


def test_partial_fov_drops_angles_outside_and_never_writes_past_the_end():
    g = ScanGrid(3, math.radians(90.0), 0.0, 10.0)  # sectors [-45,-15), [-15,15), [15,45)
    pts = np.array([[1.0, math.tan(math.radians(44.9))],  # last bin
                    [1.0, 1.0],                          # exactly +45 deg: outside [15, 45)
                    [1.0, -1.0],                         # exactly -45 deg: first bin (closed lower edge)
                    [-1.0, 0.0]])                        # behind: outside
    s = scan_from_points(pts, g)
    assert s.ranges[2] == pytest.approx(math.hypot(1.0, math.tan(math.radians(44.9))), rel=1e-6)
    assert s.ranges[0] == pytest.approx(math.sqrt(2.0), rel=1e-6)
    assert s.ranges[1] == 10.0


def test_range_limits_and_minimum_per_bin():
    g = ScanGrid(360, 2 * math.pi, 0.5, 5.0)
    pts = np.array([[0.3, 0.0], [1.0, 0.001], [2.0, 0.0], [6.0, 0.0]])
    s = scan_from_points(pts, g)
    # 0.3 < range_min and 6.0 >= range_max are dropped; the minimum of the rest is kept.
    assert s.ranges[180] == pytest.approx(1.0, abs=1e-5)


def test_fuse_min_and_rebin():
    g = ScanGrid(8, 2 * math.pi, 0.0, 10.0)
    a = Scan(g, np.array([1, 10, 10, 10, 10, 10, 10, 4], np.float32))
    b = Scan(g, np.array([3, 10, 2, 10, 10, 10, 10, 10], np.float32))
    assert fuse_min([a, b]).ranges.tolist() == [1, 10, 2, 10, 10, 10, 10, 4]
    with pytest.raises(ValueError, match="different grids"):
        fuse_min([a, Scan(ScanGrid(4), np.ones(4, np.float32))])
    # A lidar mounted 1 m ahead seeing a point 1 m ahead of itself: 2 m from the base.
    lidar = scan_from_points(np.array([[1.0, 0.0]]), ScanGrid(360, 2 * math.pi, 0.0, 30.0))
    r = rebin(lidar, ScanGrid(360, 2 * math.pi, 0.0, 10.0), x=1.0)
    assert r.ranges[180] == pytest.approx(2.0, abs=1e-3)


def test_laserscan_dict_has_ros_field_names():
    d = ScanGrid(4).empty().to_laserscan_dict()
    assert set(d) == {"angle_min", "angle_max", "angle_increment", "range_min", "range_max", "ranges"}
    assert d["ranges"] == [10.0] * 4
