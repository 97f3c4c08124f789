"""One topic table (``ros/topics.py``) for the node's subscriptions, the bag replay's handlers
and the watchdog's required inputs.

The robot of the test is the Jackal (one 320x240 camera ``front``, a 360-beam lidar) with
compressed images, the metric depth topic, camera_info and the lidar: every kind of input.
"""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from cerlp_vln.embodiment import load_embodiment
from cerlp_vln.ros.convert import MessageError
from cerlp_vln.ros.params import NodeConfig
from cerlp_vln.ros.pipeline import required_inputs
from cerlp_vln.ros.topics import KINDS, input_topics

CFG = NodeConfig(robot="jackal", planner="dwa", depth="ground-truth", scorer="none", compressed=True,
                 use_camera_info=True, use_lidar=True)
# (topic, input, kind, sensor QoS, a stream (converted, required by a tick) rather than an event)
EXPECTED = [
    ("odom", "odom", "Odometry", True, True),
    ("front/image_raw/compressed", "image/front", "CompressedImage", True, True),
    ("front/depth/image_raw", "depth/front", "Image", True, True),
    ("front/camera_info", "camera_info/front", "CameraInfo", True, False),
    ("scan", "lidar", "LaserScan", True, True),
    ("instruction", "instruction", "String", False, False),
    ("goal_pose", "goal", "PoseStamped", False, False),
]


def _nav():
    """What the table reads of a Navigator: its (current) embodiment."""
    return SimpleNamespace(embodiment=load_embodiment("jackal"))


def _rows(table):
    return [(t.topic, t.name, t.kind, t.sensor_qos, t.convert is not None) for t in table]


def _jpeg(h: int = 240, w: int = 320) -> np.ndarray:
    import cv2

    rgb = np.random.default_rng(0).integers(0, 256, (h, w, 3), dtype=np.uint8)
    return cv2.imencode(".jpg", rgb[..., ::-1])[1].reshape(-1)


def test_the_table_lists_every_input_of_the_config():
    table = input_topics(CFG, _nav())
    assert _rows(table) == EXPECTED
    assert {t.kind for t in table} <= set(KINDS)
    assert [t.camera for t in table if t.name.endswith("/front")] == ["front"] * 3
    # Raw images, no depth topic (a depth model), no camera_info, no lidar: what is left.
    bare = replace(CFG, compressed=False, depth="depth-anything-v2-small", use_camera_info=False, use_lidar=False)
    assert _rows(input_topics(bare, _nav())) == [
        ("odom", "odom", "Odometry", True, True), ("front/image_raw", "image/front", "Image", True, True),
        ("instruction", "instruction", "String", False, False), ("goal_pose", "goal", "PoseStamped", False, False)]


def test_required_inputs_are_the_tables_streams():
    for cfg in (CFG, replace(CFG, use_lidar=False), replace(CFG, depth="depth-anything-v2-small"),
                replace(CFG, depth="simulated", compressed=False)):
        table = input_topics(cfg, _nav())
        required = required_inputs(_nav(), cfg)
        assert set(required) <= {t.name for t in table}
        assert required == [t.name for t in table if t.convert is not None]
    assert required_inputs(_nav(), CFG) == ["odom", "image/front", "depth/front", "lidar"]


def test_image_converters_check_the_camera_size_of_conversion_time():
    """camera_info may change a camera's size after the table is built: the converters follow it."""
    from cerlp_vln.app.episode import scaled_embodiment

    nav = _nav()
    image = next(t for t in input_topics(CFG, nav) if t.name == "image/front")
    msg = SimpleNamespace(format="jpeg", data=_jpeg())
    assert image.convert(msg).shape == (240, 320, 3)
    nav.embodiment = scaled_embodiment(nav.embodiment, 160)
    with pytest.raises(MessageError, match="the camera is 160x120"):
        image.convert(msg)


def test_the_table_imports_no_rclpy():
    code = "import sys, cerlp_vln.ros.topics, cerlp_vln.ros.bag_replay; print('rclpy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_the_node_subscribes_to_exactly_the_table(ros_env):
    import rclpy
    from rclpy.parameter import Parameter
    from rclpy.qos import ReliabilityPolicy
    from sensor_msgs.msg import CameraInfo, CompressedImage

    from cerlp_vln.app.episode import scaled_embodiment
    from cerlp_vln.ros import convert
    from cerlp_vln.ros.node import NavigatorNode

    started = not rclpy.ok()
    if started:
        rclpy.init()
    node = NavigatorNode(parameter_overrides=[Parameter(k, value=getattr(CFG, k)) for k in (
        "robot", "planner", "depth", "scorer", "compressed", "use_camera_info", "use_lidar")])
    try:
        subs = {s.topic_name: s for s in node.subscriptions}
        got = sorted((name.lstrip("/"), s.msg_type.__name__, s.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT)
                     for name, s in subs.items())
        assert got == sorted((topic, kind, sensor) for topic, _, kind, sensor, _ in EXPECTED)
        # The callbacks are the table's: a jpeg lands in image/front; a camera_info at half the
        # size changes the camera, after which the same jpeg is a bad message of that size.
        image = CompressedImage(format="jpeg", data=_jpeg().tobytes())
        subs["/front/image_raw/compressed"].callback(image)
        assert node.inputs.get("image/front").shape == (240, 320, 3)
        half = scaled_embodiment(node.nav.embodiment, 160).camera("front").intrinsics
        subs["/front/camera_info"].callback(convert.fill_camera_info(CameraInfo(), half))
        now = node.nav.embodiment.camera("front").intrinsics
        assert (now.width, now.height, now.fx) == (160, 120, pytest.approx(half.fx))
        subs["/front/image_raw/compressed"].callback(image)
        assert "the camera is 160x120" in node.inputs.slots["image/front"].error
    finally:
        node.destroy_node()
        if started:
            rclpy.try_shutdown()


def _write_bag_of_every_input(path) -> None:
    """One message on each topic of the table (at t0 .. t0 + 0.06 s) and an unrelated topic up to t0 + 0.25 s."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types
    intr = load_embodiment("jackal").camera("front").intrinsics
    P, Q, V3 = T["geometry_msgs/msg/Point"], T["geometry_msgs/msg/Quaternion"], T["geometry_msgs/msg/Vector3"]
    hdr = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=100, nanosec=0), frame_id="front")
    pose = T["geometry_msgs/msg/Pose"](position=P(x=0.0, y=0.0, z=0.0), orientation=Q(x=0.0, y=0.0, z=0.0, w=1.0))
    twist = T["geometry_msgs/msg/Twist"](linear=V3(x=0.0, y=0.0, z=0.0), angular=V3(x=0.0, y=0.0, z=0.0))
    goal = T["geometry_msgs/msg/PoseStamped"](header=hdr, pose=T["geometry_msgs/msg/Pose"](
        position=P(x=2.0, y=0.0, z=0.0), orientation=Q(x=0.0, y=0.0, z=0.0, w=1.0)))
    messages = {
        "/odom": T["nav_msgs/msg/Odometry"](
            header=hdr, child_frame_id="base_link",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36))),
        "/front/image_raw/compressed": T["sensor_msgs/msg/CompressedImage"](header=hdr, format="jpeg", data=_jpeg()),
        "/front/depth/image_raw": T["sensor_msgs/msg/Image"](
            header=hdr, height=240, width=320, encoding="32FC1", is_bigendian=0, step=1280,
            data=np.full((240, 320), 2.0, np.float32).view(np.uint8).reshape(-1)),
        "/front/camera_info": T["sensor_msgs/msg/CameraInfo"](
            header=hdr, height=intr.height, width=intr.width, distortion_model="plumb_bob", d=np.zeros(5),
            k=intr.K.ravel().astype(float), r=np.eye(3).ravel(), p=np.zeros(12), binning_x=0, binning_y=0,
            roi=T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)),
        "/scan": T["sensor_msgs/msg/LaserScan"](
            header=hdr, angle_min=-np.pi, angle_max=np.pi, angle_increment=2 * np.pi / 360, time_increment=0.0,
            scan_time=0.1, range_min=0.1, range_max=30.0, ranges=np.full(360, 3.0, np.float32),
            intensities=np.zeros(0, np.float32)),
        "/instruction": T["std_msgs/msg/String"](data="find a chair"),
        "/goal_pose": goal,
    }
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        for i, (topic, msg) in enumerate(messages.items()):
            conn = w.add_connection(topic, msg.__msgtype__, typestore=ts)
            w.write(conn, 100_000_000_000 + i * 10_000_000, ts.serialize_cdr(msg, msg.__msgtype__))
        other = w.add_connection("/other", "std_msgs/msg/String", typestore=ts)
        w.write(other, 100_250_000_000, ts.serialize_cdr(T["std_msgs/msg/String"](data="x"), "std_msgs/msg/String"))


def test_the_bag_replay_reads_exactly_the_table(tmp_path):
    pytest.importorskip("rosbags", reason="rosbags not installed (the ROS extra)")
    from cerlp_vln.ros.bag_replay import bag_handlers, replay_bag

    nav = _nav()
    assert {k: (t.name, t.kind) for k, t in bag_handlers(CFG, nav).items()} == \
        {topic: (name, kind) for topic, name, kind, _, _ in EXPECTED}
    leading = bag_handlers(replace(CFG, odom_topic="/robot/odom", goal_topic="//goal"), nav)
    assert {"robot/odom", "goal"} <= set(leading) and "/robot/odom" not in leading

    _write_bag_of_every_input(tmp_path / "bag")
    res = replay_bag(tmp_path / "bag", CFG)
    assert res.topics == {"/" + topic: 1 for topic, *_ in EXPECTED}   # every input used, /other not
    # Ticks at t0 + 0.1 and t0 + 0.2 s on fresh, good streams: every converter of the table accepted its message.
    assert res.ticks == 2 and not res.stopped
