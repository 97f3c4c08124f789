"""Message <-> array conversions and the watchdog, on real message classes, without a ROS graph."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cerlp_vln.embodiment import Intrinsics
from cerlp_vln.ros import convert
from cerlp_vln.ros.convert import MessageError
from cerlp_vln.ros.pipeline import LatestInputs
from cerlp_vln.scan import Scan, ScanGrid

msg = pytest.importorskip("sensor_msgs.msg", reason="ROS message packages not installed (the ROS extra)")
from geometry_msgs.msg import Twist, TwistStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from sensor_msgs.msg import CameraInfo, CompressedImage, Image, LaserScan  # noqa: E402


def _image(h: int, w: int, encoding: str, rows: list[bytes], step: int, big: bool = False) -> Image:
    m = Image(height=h, width=w, encoding=encoding, is_bigendian=int(big), step=step)
    m.data = b"".join(rows)
    return m


def test_bgr8_with_row_padding_becomes_rgb():
    # 2 x 2 bgr8, step 8 = 6 bytes of pixels + 2 bytes of padding per row.
    rows = [bytes([1, 2, 3, 4, 5, 6, 99, 99]), bytes([7, 8, 9, 10, 11, 12, 99, 99])]
    rgb = convert.image_to_rgb(_image(2, 2, "bgr8", rows, 8), expected_hw=(2, 2))
    # BGR (1, 2, 3) is RGB (3, 2, 1); the padding bytes never show.
    np.testing.assert_array_equal(rgb, [[[3, 2, 1], [6, 5, 4]], [[9, 8, 7], [12, 11, 10]]])


def test_mono8_and_rgb8():
    mono = convert.image_to_rgb(_image(1, 2, "mono8", [bytes([10, 200])], 2))
    np.testing.assert_array_equal(mono, [[[10, 10, 10], [200, 200, 200]]])
    rgb = convert.image_to_rgb(_image(1, 1, "rgb8", [bytes([1, 2, 3])], 3))
    np.testing.assert_array_equal(rgb, [[[1, 2, 3]]])


def test_depth_16uc1_is_millimetres_either_endianness():
    le = _image(1, 2, "16UC1", [np.array([1500, 0], "<u2").tobytes()], 4)
    be = _image(1, 2, "16UC1", [np.array([1500, 0], ">u2").tobytes()], 4, big=True)
    for m in (le, be):
        # 1500 mm = 1.5 m; 0 stays 0 (invalid: the visual-to-scan drops z <= 0).
        np.testing.assert_allclose(convert.image_to_depth_m(m), [[1.5, 0.0]])
    f = _image(1, 1, "32FC1", [np.array([2.25], "<f4").tobytes()], 4)
    assert convert.image_to_depth_m(f)[0, 0] == np.float32(2.25)


@pytest.mark.parametrize("encoding, hw, data, match", [
    ("yuv422", (2, 2), bytes(8), "encoding 'yuv422'"),          # unsupported colour encoding
    ("rgb8", (3, 2), bytes(12), "is 2x2, the camera is 2x3"),  # wrong size for the camera
    ("rgb8", (2, 2), bytes(7), "holds 7 bytes, needs 12"),     # truncated data
])
def test_bad_images_raise_message_error(encoding, hw, data, match):
    m = _image(2, 2, encoding, [data], 6)
    with pytest.raises(MessageError, match=match):
        convert.image_to_rgb(m, expected_hw=hw)


def test_depth_rejects_a_colour_encoding():
    with pytest.raises(MessageError, match="depth image encoding 'rgb8'"):
        convert.image_to_depth_m(_image(1, 1, "rgb8", [bytes(3)], 3))


def test_compressed_png_roundtrip_and_garbage():
    import cv2

    rgb = np.arange(2 * 3 * 3, dtype=np.uint8).reshape(2, 3, 3)
    ok, buf = cv2.imencode(".png", rgb[..., ::-1])
    assert ok
    m = CompressedImage(format="png")
    m.data = buf.tobytes()
    np.testing.assert_array_equal(convert.compressed_to_rgb(m, (2, 3)), rgb)  # png is lossless
    m.data = b"not an image"
    with pytest.raises(MessageError, match="not a PNG or JPEG"):
        convert.compressed_to_rgb(m)


def test_odometry_roundtrip_and_nan():
    odom = convert.fill_odometry(Odometry(), np.array([1.0, -2.0, 0.5]), (0.3, -0.2))
    # yaw 0.5 rad is the quaternion (0, 0, sin 0.25, cos 0.25).
    assert odom.pose.pose.orientation.z == pytest.approx(math.sin(0.25))
    pose, vel = convert.odometry_to_state(odom)
    np.testing.assert_allclose(pose, [1.0, -2.0, 0.5], atol=1e-12)
    assert vel == (0.3, -0.2)
    odom.pose.pose.position.x = float("nan")
    with pytest.raises(MessageError, match="not finite"):
        convert.odometry_to_state(odom)


def test_laserscan_in_any_layout_is_binned_onto_the_lidar_grid():
    # 4 beams at -3pi/4, -pi/4, pi/4, 3pi/4: the centres of a 4-bin full-circle grid
    # (angle_min = -pi + (pi/2)/2). NaN and beyond range_max are no return -> range_max 10.
    m = LaserScan(angle_min=-3 * math.pi / 4, angle_increment=math.pi / 2, range_min=0.1, range_max=10.0)
    m.ranges = [1.0, float("nan"), 2.0, 25.0]
    s = convert.laserscan_to_scan(m, ScanGrid(4, 2 * math.pi, 0.0, 10.0))
    np.testing.assert_allclose(s.ranges, [1.0, 10.0, 2.0, 10.0])


def test_scan_to_laserscan_fields():
    grid = ScanGrid(8, math.pi, 0.05, 6.0)
    scan = Scan(grid, np.linspace(1, 6, 8).astype(np.float32))
    m = convert.fill_laserscan(LaserScan(), scan, 0.1)
    # 8 bins over pi: increment pi/8, angle_min = -pi/2 + pi/16.
    assert m.angle_increment == pytest.approx(math.pi / 8)
    assert m.angle_min == pytest.approx(-math.pi / 2 + math.pi / 16)
    assert m.angle_max == pytest.approx(m.angle_min + 7 * math.pi / 8)
    assert (m.range_min, m.range_max, m.scan_time) == (pytest.approx(0.05), 6.0, pytest.approx(0.1))
    np.testing.assert_array_equal(np.asarray(m.ranges, np.float32), scan.ranges)
    # and back onto the same grid: the same scan
    np.testing.assert_allclose(convert.laserscan_to_scan(m, grid).ranges, scan.ranges, rtol=1e-6)


def test_camera_info_roundtrip():
    intr = Intrinsics(320, 240, 208.5, 208.5, 159.5, 119.5, "plumb_bob", (0.1, 0.0, 0.0, 0.0, 0.0))
    assert convert.camera_info_to_intrinsics(convert.fill_camera_info(CameraInfo(), intr)) == intr
    with pytest.raises(MessageError, match="unusable"):
        convert.camera_info_to_intrinsics(CameraInfo())  # all zeros: fx = 0


def test_twist_fill_and_read():
    t = convert.fill_twist(TwistStamped(), 0.4, -0.3)
    assert (t.twist.linear.x, t.twist.angular.z) == (0.4, -0.3)
    assert convert.twist_to_command(convert.fill_twist(Twist(), 0.1, 0.2)) == (0.1, 0.2)
    bad = convert.fill_twist(Twist(), 0.0, 0.0)
    bad.linear.x = float("inf")
    with pytest.raises(MessageError):
        convert.twist_to_command(bad)


def test_rosbags_messages_convert_the_same():
    """The bag replay hands rosbags' dataclasses (data as numpy arrays) to the same functions."""
    from rosbags.typesys import Stores, get_typestore
    from rclpy.serialization import serialize_message

    ts = get_typestore(Stores.ROS2_JAZZY)
    m = _image(1, 2, "bgr8", [bytes([1, 2, 3, 4, 5, 6])], 6)
    bag_msg = ts.deserialize_cdr(serialize_message(m), "sensor_msgs/msg/Image")
    np.testing.assert_array_equal(convert.image_to_rgb(bag_msg), convert.image_to_rgb(m))


def test_watchdog_names_missing_stale_and_bad_inputs():
    inputs = LatestInputs(["odom", "image/front"], stale_timeout_s=0.5)
    odom = convert.fill_odometry(Odometry(), np.zeros(3), (0.0, 0.0))
    assert inputs.put("odom", convert.odometry_to_state, odom, now_s=0.0)
    assert inputs.problems(0.4) == ["image/front: nothing received"]
    # 0.6 s after the odometry: older than 0.5 s
    assert inputs.problems(0.6) == ["odom: stale (0.60 s > 0.5 s)", "image/front: nothing received"]
    assert not inputs.put("image/front", convert.image_to_rgb, _image(1, 1, "yuv422", [bytes(2)], 2), now_s=0.6)
    assert inputs.problems(0.6)[1].startswith("image/front: bad message (colour image encoding 'yuv422'")
    assert inputs.put("image/front", convert.image_to_rgb, _image(1, 1, "rgb8", [bytes(3)], 3), now_s=0.7)
    assert inputs.put("odom", convert.odometry_to_state, odom, now_s=0.7)
    assert inputs.problems(0.8) == []
