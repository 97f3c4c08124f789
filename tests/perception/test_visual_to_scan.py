"""Visual-to-scan (Alg. 2) against geometry worked out by hand, and against the literal loop."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from cerlp_vln.config import list_configs
from cerlp_vln.embodiment import Camera, Mount, load_embodiment
from cerlp_vln.perception.synthetic_scenes import Box, render_depth
from cerlp_vln.perception.visual_to_scan import VisualToScan, visual_to_scan_reference
from cerlp_vln.scan import ScanGrid

GRID = ScanGrid(360, 2 * math.pi, 0.05, 10.0)


def bin_of(deg: float) -> int:
    return int(GRID.bin_index(np.array([math.radians(deg)]))[0])


def with_mount(cam: Camera, **kw) -> Camera:
    return dataclasses.replace(cam, mount=dataclasses.replace(cam.mount, **kw))


def with_body(emb, **kw):
    return dataclasses.replace(emb, body=dataclasses.replace(emb.body, **kw))


@pytest.fixture
def jackal():
    return load_embodiment("jackal")  # front camera 75 deg, at x 0.12, z 0.35; body 0.40 high


def test_wall_at_known_distance(jackal):
    cam = jackal.cameras[0]
    wall = Box(3.0, 3.2, -10, 10, 0.0, 2.0)
    scan = VisualToScan(jackal, GRID).camera_scan(cam, render_depth(cam, [wall]))
    # Bin [k, k+1) deg sees the wall x = 3.0 at r = 3.0 / cos(angle); its minimum is at the edge nearer 0.
    for deg in range(-35, 35):
        edge = math.radians(min(abs(deg), abs(deg + 1)))
        assert scan.ranges[bin_of(deg + 0.5)] == pytest.approx(3.0 / math.cos(edge), abs=0.01), deg
    # Outside the 75 deg field of view the camera sees nothing: range_max (the paper's rule).
    assert scan.ranges[bin_of(45)] == 10.0 and scan.ranges[bin_of(-60)] == 10.0 and scan.ranges[bin_of(180)] == 10.0


def test_box_to_one_side(jackal):
    cam = jackal.cameras[0]
    box = Box(1.5, 2.0, 0.5, 1.0, 0.0, 0.3)
    scan = VisualToScan(jackal, GRID).camera_scan(cam, render_depth(cam, [box]))
    # Front face x = 1.5 spans atan(0.5/1.5) = 18.4 deg .. atan(1.0/1.5) = 33.7 deg, at r = 1.5/cos(angle).
    for deg in range(19, 33):
        assert scan.ranges[bin_of(deg + 0.5)] == pytest.approx(1.5 / math.cos(math.radians(deg)), abs=0.01), deg
    # Straight ahead and on the right there is nothing.
    assert scan.ranges[bin_of(0.5)] == 10.0 and scan.ranges[bin_of(-20)] == 10.0


CAMERAS = [(name, cam) for name in list_configs("robots") for cam in load_embodiment(name).cameras]


@pytest.mark.parametrize("name, cam", CAMERAS, ids=[f"{n}-{c.name}" for n, c in CAMERAS])
@pytest.mark.parametrize("pitch", [None, -0.2, 0.2, 0.5])
def test_floor_vanishes_at_every_camera_height_and_pitch(name, cam, pitch):
    emb = load_embodiment(name)
    if pitch is not None:
        cam = with_mount(cam, pitch=pitch)
    depth = render_depth(cam, [])
    assert np.isfinite(depth).sum() > 1000, "the camera must see the floor for this test to mean anything"
    scan = VisualToScan(emb, GRID).camera_scan(cam, depth)
    assert np.all(scan.ranges == 10.0)


def test_overhang_seen_by_a_tall_body_and_ignored_by_a_short_one(jackal):
    cam = jackal.cameras[0]
    table_top = Box(1.0, 1.6, -0.5, 0.5, 0.55, 0.65)  # hangs 0.55-0.65 m above the floor
    depth = render_depth(cam, [table_top])
    tall = VisualToScan(with_body(jackal, height=1.2), GRID).camera_scan(cam, depth)
    short = VisualToScan(with_body(jackal, height=0.45), GRID).camera_scan(cam, depth)
    assert tall.ranges[bin_of(0.5)] == pytest.approx(1.0, abs=0.01)
    assert np.all(short.ranges == 10.0)


def test_camera_off_centre_and_turned_sideways(jackal):
    # Camera 0.1 m behind and 0.2 m left of the drive centre, looking left (yaw +90 deg).
    cam = with_mount(jackal.cameras[0], x=-0.1, y=0.2, z=0.3, yaw=math.pi / 2)
    wall = Box(-10, 10, 2.0, 2.2, 0.0, 2.0)  # a wall 2 m to the left of the base
    scan = VisualToScan(jackal, GRID).camera_scan(cam, render_depth(cam, [wall]))
    # The base-frame point (0, 2.0) is at 90 deg and 2.0 m: the mount must be applied, not assumed.
    assert scan.ranges[bin_of(90.5)] == pytest.approx(2.0, abs=0.01)
    # Through the camera at (-0.1, 0.2): the wall point straight ahead of it is (-0.1, 2.0),
    # at atan2(2.0, -0.1) = 92.86 deg, r = hypot(0.1, 2.0) = 2.0025.
    assert scan.ranges[bin_of(92.5)] == pytest.approx(2.0025, abs=0.01)
    assert scan.ranges[bin_of(0.5)] == 10.0 and scan.ranges[bin_of(-90)] == 10.0


def test_invalid_pixels_are_ignored(jackal):
    cam = jackal.cameras[0]
    v2s = VisualToScan(jackal, GRID)
    depth = render_depth(cam, [Box(2.0, 2.2, -10, 10, 0.0, 2.0)])
    left_half = depth.copy()
    left_half[:, 160:] = np.nan                    # the right half of the image: NaN
    left_half[:, 200] = np.inf
    left_half[:, 210] = 0.0
    left_half[:, 220] = -1.0
    scan = v2s.camera_scan(cam, left_half)
    assert scan.ranges[bin_of(20)] == pytest.approx(2.0 / math.cos(math.radians(20)), abs=0.02)
    assert np.all(scan.ranges[bin_of(-30):bin_of(-1)] == 10.0)
    assert np.all(v2s.camera_scan(cam, np.full_like(depth, np.nan)).ranges == 10.0)


def test_vectorised_equals_the_literal_algorithm_including_distortion():
    emb = load_embodiment("dmr1")
    boxes = [Box(1.0, 1.4, -0.6, -0.2, 0.0, 0.5), Box(-2.5, -2.0, -3, 3, 0, 2), Box(0.5, 3.0, 1.5, 1.7, 0, 2)]
    v2s = VisualToScan(emb, GRID)
    for cam in emb.cameras:
        for distortion in [(), (-0.05, 0.01, 0.0, 0.0, 0.0)]:
            c = dataclasses.replace(cam, intrinsics=dataclasses.replace(cam.intrinsics, distortion=distortion))
            c = dataclasses.replace(c, intrinsics=c.intrinsics.scaled(96, 72))
            depth = render_depth(c, boxes)
            fast = v2s.camera_scan(c, depth)
            ref = visual_to_scan_reference(c, depth, GRID, v2s.h_min, v2s.h_max)
            np.testing.assert_allclose(fast.ranges, ref.ranges, atol=2e-4)
            assert np.sum(fast.ranges < 10) > 10


def test_three_cameras_fuse_to_360_degrees():
    emb = load_embodiment("dmr1")
    room = [Box(2.0, 2.2, -5, 5, 0, 2), Box(-2.2, -2.0, -5, 5, 0, 2),
            Box(-5, 5, 2.0, 2.2, 0, 2), Box(-5, 5, -2.2, -2.0, 0, 2)]
    v2s = VisualToScan(emb, GRID)
    scan = v2s({c.name: render_depth(c, room) for c in emb.cameras})
    # A 4 m square room around the robot: every bin sees a wall, no farther than a corner (2.0*sqrt 2 + offset).
    assert np.all(scan.ranges < 2.0 * math.sqrt(2) + 0.05)
    # Straight behind: the rear wall at x = -2.0 from a camera at x = +0.03 is 2.0 m from the base.
    assert scan.ranges[bin_of(179.5)] == pytest.approx(2.0, abs=0.02)
    singles = [v2s.camera_scan(c, render_depth(c, room)).ranges for c in emb.cameras]
    np.testing.assert_array_equal(scan.ranges, np.minimum.reduce(singles))


def test_depth_at_another_resolution_uses_scaled_intrinsics(jackal):
    cam = jackal.cameras[0]
    wall = [Box(3.0, 3.2, -10, 10, 0.0, 2.0)]
    v2s = VisualToScan(jackal, GRID)
    full = v2s.camera_scan(cam, render_depth(cam, wall))
    half = v2s.camera_scan(cam, render_depth(cam, wall, shape=(120, 160)))
    np.testing.assert_allclose(full.ranges[bin_of(-30):bin_of(30)], half.ranges[bin_of(-30):bin_of(30)], atol=0.02)
