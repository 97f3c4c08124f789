"""A rosbag2 written with ``rosbags`` (no rclpy, no graph) replays into a rerun log.

The bag holds what a robot records: a camera, its metric depth, odometry and a goal. The
replay must tick every 0.1 s of bag time on the frames that arrived before the tick, exactly
as the pipeline run directly on those frames, and write a log that ``replay`` reads back.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("rosbags", reason="rosbags not installed (the ROS extra)")

from cerlp_vln.app.navigator import TickInput  # noqa: E402
from cerlp_vln.ros.params import NodeConfig  # noqa: E402
from cerlp_vln.ros.pipeline import build_pipeline  # noqa: E402

CFG = NodeConfig(robot="jackal", planner="dwa", depth="ground-truth", scorer="none", use_lidar=False)
N_FRAMES = 12
OFFSET_S = 0.03   # frames at k * 0.1 + 0.03 s: tick k (at k * 0.1 s after the first frame) sees frame k - 1


def frame(k: int):
    """Frame k: the robot 0.05 m further along x each frame, a wall 2.0 - 0.05 k m ahead of the camera."""
    rgb = np.random.default_rng(k).integers(0, 256, (240, 320, 3), dtype=np.uint8)
    depth = np.full((240, 320), 2.0 - 0.05 * k, np.float32)
    return np.array([0.05 * k, 0.0, 0.0]), rgb, depth


def write_bag(path, storage: str, compressed: bool = False) -> None:
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types
    Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
    P, Q, V3 = T["geometry_msgs/msg/Point"], T["geometry_msgs/msg/Quaternion"], T["geometry_msgs/msg/Vector3"]

    def header(t_s: float, frame_id: str):
        sec, ns = divmod(int(round(t_s * 1e9)), 1_000_000_000)
        return Header(stamp=Time(sec=sec, nanosec=ns), frame_id=frame_id)

    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=9, storage_plugin=plugin) as w:
        img_type = "sensor_msgs/msg/CompressedImage" if compressed else "sensor_msgs/msg/Image"
        c_img = w.add_connection("/front/image_raw" + ("/compressed" if compressed else ""), img_type, typestore=ts)
        c_dep = w.add_connection("/front/depth/image_raw", "sensor_msgs/msg/Image", typestore=ts)
        c_odom = w.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=ts)
        c_goal = w.add_connection("/goal_pose", "geometry_msgs/msg/PoseStamped", typestore=ts)
        t0 = 100.0
        goal = T["geometry_msgs/msg/PoseStamped"](header=header(t0, "odom"), pose=T["geometry_msgs/msg/Pose"](
            position=P(x=4.0, y=0.0, z=0.0), orientation=Q(x=0.0, y=0.0, z=0.0, w=1.0)))
        w.write(c_goal, int(t0 * 1e9), ts.serialize_cdr(goal, "geometry_msgs/msg/PoseStamped"))
        for k in range(N_FRAMES):
            t = t0 + OFFSET_S + 0.1 * k
            pose, rgb, depth = frame(k)
            if compressed:
                import cv2

                jpeg = cv2.imencode(".jpg", rgb[..., ::-1])[1].reshape(-1)
                img = T[img_type](header=header(t, "front"), format="rgb8; jpeg compressed bgr8", data=jpeg)
            else:
                img = T[img_type](header=header(t, "front"), height=240, width=320, encoding="rgb8",
                                  is_bigendian=0, step=960, data=rgb.reshape(-1))
            dep = T["sensor_msgs/msg/Image"](header=header(t, "front"), height=240, width=320, encoding="32FC1",
                                             is_bigendian=0, step=1280, data=depth.view(np.uint8).reshape(-1))
            odom = T["nav_msgs/msg/Odometry"](
                header=header(t, "odom"), child_frame_id="base_link",
                pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=T["geometry_msgs/msg/Pose"](
                    position=P(x=pose[0], y=pose[1], z=0.0), orientation=Q(x=0.0, y=0.0, z=0.0, w=1.0)),
                    covariance=np.zeros(36)),
                twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=T["geometry_msgs/msg/Twist"](
                    linear=V3(x=0.5, y=0.0, z=0.0), angular=V3(x=0.0, y=0.0, z=0.0)), covariance=np.zeros(36)))
            for c, m, tp in ((c_img, img, img_type), (c_dep, dep, "sensor_msgs/msg/Image"),
                             (c_odom, odom, "nav_msgs/msg/Odometry")):
                w.write(c, int(round(t * 1e9)), ts.serialize_cdr(m, tp))


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_bag_replays_into_a_rerun_log(tmp_path, storage):
    from cerlp_vln.app.recorder import EpisodeRecorder
    from cerlp_vln.app.replay_log import read_episode
    from cerlp_vln.ros.bag_replay import replay_bag

    bag = tmp_path / "robot_bag"
    write_bag(bag, storage)
    nav, _ = build_pipeline(CFG)
    rec = EpisodeRecorder(tmp_path / "replay.rrd", nav.embodiment, {"robot": "jackal", "planner": "dwa"})
    res = replay_bag(bag, CFG, recorder=rec)
    # Bag time runs from the goal (t0) to the last frame (t0 + 0.03 + 1.1 s): ticks at
    # t0 + 0.1 k for k = 1..11. Tick k sees frame k - 1 (frames arrive 0.03 s after each 0.1 s).
    assert res.ticks == 11
    assert any(v != 0.0 for v, _ in res.commands)   # it drives: the comparison below is not of zeros
    assert not res.stopped   # every tick had fresh inputs (frames 0.1 s apart, timeout 0.5 s)
    nav.set_goal_world(np.array([4.0, 0.0]))
    for k in range(1, 12):
        pose, rgb, depth = frame(k - 1)
        out = nav.tick(TickInput(k * 0.1, pose, (0.5, 0.0), rgb={"front": rgb}, depth_m={"front": depth}))
        np.testing.assert_array_equal(res.scans[k - 1], out.scan.ranges)
        assert res.commands[k - 1] == pytest.approx(out.cmd, abs=1e-9)
    # The wall of frame k - 1 is 2.0 - 0.05 (k - 1) + 0.12 (camera ahead of the drive centre) m straight ahead.
    ahead = nav.v2s.grid.bin_index(np.array([0.0]))[0]
    assert res.scans[0][ahead] == pytest.approx(2.12, abs=0.02)
    assert res.scans[10][ahead] == pytest.approx(1.62, abs=0.02)
    log = read_episode(tmp_path / "replay.rrd")
    assert len(log.ticks) == 11
    np.testing.assert_allclose(log.cmds, np.asarray(res.commands), atol=1e-6)
    assert log.summary["outcome"] == "replayed" and log.summary["steps"] == 11


def test_replay_names_missing_topics(tmp_path):
    from cerlp_vln.errors import InputError
    from cerlp_vln.ros.bag_replay import replay_bag
    from cerlp_vln.ros.params import with_overrides

    bag = tmp_path / "b"
    write_bag(bag, "sqlite3")
    with pytest.raises(InputError, match="no odometry topic 'robot/odom'.*the bag has: /front/depth"):
        replay_bag(bag, with_overrides(CFG, odom_topic="robot/odom"))


def test_cli_replay_of_a_bag_folder(tmp_path, capsys):
    import json

    from cerlp_vln.cli import main

    bag = tmp_path / "bag"
    write_bag(bag, "mcap")
    params = tmp_path / "params.yaml"
    params.write_text("cerlp_vln:\n  ros__parameters:\n    robot: jackal\n    planner: dwa\n    use_lidar: false\n")
    rc = main(["replay", str(bag), "--params-file", str(params), "--depth", "ground-truth", "--scorer", "none",
               "--out", str(tmp_path / "logs"), "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["steps"] == 11 and out["outcome"] == "replayed" and out["ticks_stopped"] == {}
    assert out["topics"]["/goal_pose"] == 1 and out["topics"]["/front/image_raw"] == N_FRAMES
    assert list((tmp_path / "logs").glob("replay__jackal__bag__*.rrd"))
    # the .rrd path of `replay` is unchanged: the written log summarises
    rc = main(["replay", out["log"], "--json"])
    assert rc == 0 and json.loads(capsys.readouterr().out)["steps"] == 11


def test_compressed_images_replay(tmp_path):
    """A robot's bag of jpeg CompressedImage (image_transport's /compressed): decoded, same scans
    (they come from the depth topic; the jpeg only feeds the high level and the log)."""
    from cerlp_vln.ros.bag_replay import replay_bag
    from cerlp_vln.ros.params import with_overrides

    bag = tmp_path / "jpeg_bag"
    write_bag(bag, "mcap", compressed=True)
    res = replay_bag(bag, with_overrides(CFG, compressed=True))
    assert res.ticks == 11 and not res.stopped
    assert res.topics["/front/image_raw/compressed"] == N_FRAMES
    ahead = build_pipeline(CFG)[0].v2s.grid.bin_index(np.array([0.0]))[0]
    assert res.scans[0][ahead] == pytest.approx(2.12, abs=0.02)   # the wall of frame 0, as in the raw replay
