"""``sim-ros``: the embedded simulator as a robot on the ROS graph.

The episode machinery of ``app/episode.py`` (a seeded room, its 2D collision world for motion,
MuJoCo for the cameras) stepped by the bridge at ``rate_hz`` of simulated time, as fast as
``real_time_factor`` allows. Each step publishes ``/clock``, odometry (frame ``odom``: the
room frame), per camera an rgb8 image and its camera_info (intrinsics scaled to the render
width), the simulated lidar (when the robot has one) and, labelled PRIVILEGED, the renderer's
ground-truth depth (32FC1, metres; what ``--depth ground-truth | simulated`` of the node uses);
it applies the latest ``cmd_vel`` (older than ``cmd_timeout_s`` of sim time: brake). A
collision freezes the robot and is named in ``sim/status``; time keeps running.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, LaserScan
from std_msgs.msg import String

from cerlp_vln.ros import convert
from cerlp_vln.ros.params import SimConfig, declare, parameter_blamed

PRIVILEGED_DEPTH = "PRIVILEGED: simulator ground-truth depth (renderer z-buffer), not a perception result"


def free_goal(room: Any, clearance_m: float, seed: int = 0, d_range_m: tuple[float, float] = (2.0, 3.5)) -> np.ndarray:
    """(2,) a goal in ``room`` at least ``clearance_m`` from every surface (walls included) and
    ``d_range_m`` from the start, seeded; what a closed-loop point-to-point test drives to."""
    from cerlp_vln.app.episode import object_distances

    rng = np.random.default_rng(seed)
    start = np.asarray(room.start_pose[:2])
    for _ in range(2000):
        d = rng.uniform(*d_range_m)
        a = room.start_pose[2] + rng.uniform(-math.pi / 3, math.pi / 3)  # in front of the start, roughly
        p = start + d * np.array([math.cos(a), math.sin(a)])
        dist, _ = object_distances(room.world, np.array([p[0], p[1], 0.0]))
        if dist.min() > clearance_m:
            return p
    raise RuntimeError(f"room {room.seed}: no free goal {d_range_m} m from the start")


class SimBridge(Node):
    """The simulator node (``sim_ros``)."""

    def __init__(self, name: str = "sim_ros"):
        super().__init__(name)
        from cerlp_vln.app.episode import scaled_embodiment
        from cerlp_vln.embodiment import Lidar, load_embodiment
        from cerlp_vln.sim.rooms import collision_world, generate_room
        from cerlp_vln.sim.scene3d import Scene3D
        from cerlp_vln.sim.world2d.world import BatchedWorld

        self.cfg = cfg = declare(self, SimConfig)
        self.bag = None
        if cfg.bag:
            from cerlp_vln.ros.bag_record import BagRecorder

            self.bag = BagRecorder(cfg.bag)
        with parameter_blamed("robot", cfg.robot):
            self.emb = emb = scaled_embodiment(load_embodiment(cfg.robot), cfg.render_width)
        self.room = generate_room(cfg.seed)
        self.dt_s = 1.0 / cfg.rate_hz
        lidar = emb.lidar if (cfg.publish_lidar and emb.lidar is not None) else None
        self.world = BatchedWorld([collision_world(self.room, emb.body.height)], 1, lidar or Lidar(beams=4),
                                  dt_s=self.dt_s)
        res = self.world.reset([0], 0, np.array([self.room.start_pose]), np.array([self.room.start_pose[:2]]),
                               emb.body, emb.limits)
        self.pose, self.vel = res.pose[0].copy(), res.velocity[0].copy()
        self.lidar = lidar
        self.scene = Scene3D(self.room.scene, max(c.intrinsics.width for c in emb.cameras),
                             max(c.intrinsics.height for c in emb.cameras))
        sensor, reliable = qos_profile_sensor_data, QoSProfile(depth=10)
        self.pub_clock = self.create_publisher(Clock, "/clock", reliable)
        self.pub_odom = self.create_publisher(Odometry, cfg.odom_topic, sensor)
        self.pub_status = self.create_publisher(String, cfg.status_topic, reliable)
        self.pub_scan = self.create_publisher(LaserScan, cfg.lidar_topic, sensor) if lidar else None
        self.pub_cam = {}
        for c in emb.cameras:
            self.pub_cam[c.name] = (
                self.create_publisher(Image, cfg.image_topic.format(camera=c.name), sensor),
                self.create_publisher(CameraInfo, cfg.camera_info_topic.format(camera=c.name), sensor),
                self.create_publisher(Image, cfg.depth_topic.format(camera=c.name), sensor)
                if cfg.publish_depth else None)
        self.create_subscription(TwistStamped if cfg.twist_stamped else Twist, cfg.cmd_vel_topic, self._on_cmd,
                                 reliable)
        self.cmd, self.cmd_s = (0.0, 0.0), -math.inf
        self.t_s, self.steps, self.collided = 0.0, 0, False
        self.cmd_error = ""
        self.path_m = 0.0
        self.create_timer(self.dt_s / cfg.real_time_factor, self._on_step)
        if cfg.publish_depth:
            self.get_logger().info(f"depth topics: {PRIVILEGED_DEPTH}")

    def _on_cmd(self, msg) -> None:
        self._record(self.cfg.cmd_vel_topic, msg)
        try:
            self.cmd, self.cmd_s, self.cmd_error = convert.twist_to_command(msg), self.t_s, ""
        except convert.MessageError as exc:
            self.cmd, self.cmd_error = (0.0, 0.0), str(exc)

    def _on_step(self) -> None:
        if self.steps > 0:
            fresh = self.t_s - self.cmd_s <= self.cfg.cmd_timeout_s
            v, w = self.cmd if fresh else (0.0, 0.0)
            if not self.collided:
                before = self.pose[:2].copy()
                res = self.world.step(np.array([v]), np.array([w]))
                self.pose, self.vel = res.pose[0].copy(), res.velocity[0].copy()
                self.path_m += float(np.hypot(*(self.pose[:2] - before)))
                if res.collided[0]:
                    self.collided = True
                    self.vel[:] = 0.0
                    self.get_logger().warning(f"collision at {np.round(self.pose, 3).tolist()} (t = {self.t_s:.1f} s)")
            self.t_s += self.dt_s
        self.steps += 1
        self.publish_state()

    def publish_state(self) -> None:
        cfg = self.cfg
        stamp = Clock()
        stamp.clock.sec, stamp.clock.nanosec = self._stamp()
        self._publish(self.pub_clock, "/clock", stamp)
        odom = convert.fill_odometry(Odometry(), self.pose, (float(self.vel[0]), float(self.vel[1])))
        self._header(odom, cfg.odom_frame)
        odom.child_frame_id = cfg.base_frame
        self._publish(self.pub_odom, cfg.odom_topic, odom)
        for cam in self.emb.cameras:
            rgb, depth, _ = self.scene.render(tuple(self.pose), cam, segmentation=False)
            pub_img, pub_info, pub_depth = self.pub_cam[cam.name]
            frame = f"{cam.name}_optical_frame"
            img = convert.fill_image(Image(), rgb, "rgb8")
            self._header(img, frame)
            self._publish(pub_img, cfg.image_topic.format(camera=cam.name), img)
            info = convert.fill_camera_info(CameraInfo(), cam.intrinsics)
            self._header(info, frame)
            self._publish(pub_info, cfg.camera_info_topic.format(camera=cam.name), info)
            if pub_depth is not None:
                d = convert.fill_image(Image(), np.where(np.isfinite(depth), depth, np.nan).astype(np.float32), "32FC1")
                self._header(d, frame)
                self._publish(pub_depth, cfg.depth_topic.format(camera=cam.name), d)
        if self.pub_scan is not None:
            scan = convert.fill_laserscan(LaserScan(), self.world.scan(0), self.dt_s)
            self._header(scan, "lidar_link")
            self._publish(self.pub_scan, cfg.lidar_topic, scan)
        status = {"t_s": round(self.t_s, 3), "pose": [round(float(v), 4) for v in self.pose],
                  "collided": self.collided, "path_m": round(self.path_m, 3), "room_seed": cfg.seed}
        if self.cmd_error:
            status["cmd_error"] = self.cmd_error
        self._publish(self.pub_status, cfg.status_topic, String(data=json.dumps(status)))

    def _stamp(self) -> tuple[int, int]:
        sec, nanosec = divmod(int(round(self.t_s * 1e9)), 1_000_000_000)
        return sec, nanosec

    def _header(self, msg, frame: str) -> None:
        msg.header.stamp.sec, msg.header.stamp.nanosec = self._stamp()
        msg.header.frame_id = frame

    def _publish(self, pub, topic: str, msg) -> None:
        pub.publish(msg)
        self._record(topic, msg)

    def _record(self, topic: str, msg) -> None:
        if self.bag is not None:
            self.bag.write(topic, msg, int(round(self.t_s * 1e9)))

    def close(self) -> None:
        self.scene.close()
        if self.bag is not None:
            self.bag.close()
