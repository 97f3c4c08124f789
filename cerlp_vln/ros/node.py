"""The ROS 2 node: topics <-> ``Navigator`` (the only module of the node that imports rclpy).

One callback per message type converts and stores the latest input (``ros/convert.py``); a
timer at ``rate_hz`` runs one ``Navigator.tick`` on them and publishes the command, the
virtual scan, a status line and markers. Safety, in the timer: a missing, stale (older than
``stale_timeout_s`` on the node's clock) or bad input, or a pipeline that raises, publishes a
zero command and names the cause in the status; every command passes ``safe_command``
(finite, within the limits); shutdown publishes a zero command before the node goes.

Markers without ``visualization_msgs`` (no wheel of it exists): the footprint is a
``geometry_msgs/PolygonStamped`` (base frame), the goal a ``PoseStamped`` (odometry frame),
the region scores a ``std_msgs/Float32MultiArray`` (left, center, right).
"""

from __future__ import annotations

import json
import threading
import time
from typing import Any, Callable

import numpy as np
import rclpy
from geometry_msgs.msg import Point32, PolygonStamped, PoseStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from sensor_msgs.msg import CameraInfo, CompressedImage, Image, LaserScan
from std_msgs.msg import Float32MultiArray, String

from cerlp_vln.errors import CerlpError
from cerlp_vln.planning.command import safe_command
from cerlp_vln.ros import convert
from cerlp_vln.ros.params import NodeConfig, declare
from cerlp_vln.ros.pipeline import LatestInputs, build_pipeline, required_inputs, tick_input
from cerlp_vln.ros.topics import TopicInput, input_topics

# The message class of each kind of the topic table (ros/topics.py).
MESSAGE_TYPES = {"Image": Image, "CompressedImage": CompressedImage, "CameraInfo": CameraInfo, "Odometry": Odometry,
                 "LaserScan": LaserScan, "String": String, "PoseStamped": PoseStamped}


class NavigatorNode(Node):
    """``cerlp_vln``: cameras + odometry (+ lidar) -> cmd_vel, for one robot."""

    def __init__(self, name: str = "cerlp_vln", **node_kwargs: Any):
        super().__init__(name, **node_kwargs)
        self.cfg = cfg = declare(self, NodeConfig)
        self.nav, self.notes = nav, notes = build_pipeline(cfg)
        self.bag = None
        if cfg.bag:
            from cerlp_vln.ros.bag_record import BagRecorder

            self.bag = BagRecorder(cfg.bag)
        self.inputs = LatestInputs(required_inputs(nav, cfg), cfg.stale_timeout_s)
        self.instruction_error = ""
        self.targets_said = 0          # an errand's targets said reached on the status topic
        reliable = QoSProfile(depth=10)
        sensor = qos_profile_sensor_data
        self.pub_cmd = self.create_publisher(TwistStamped if cfg.twist_stamped else Twist, cfg.cmd_vel_topic, reliable)
        self.pub_scan = self.create_publisher(LaserScan, cfg.scan_out_topic, sensor)
        self.pub_status = self.create_publisher(String, cfg.status_topic, reliable)
        self.pub_footprint = self.create_publisher(PolygonStamped, "cerlp/footprint", reliable)
        self.pub_goal = self.create_publisher(PoseStamped, "cerlp/goal", reliable)
        self.pub_scores = self.create_publisher(Float32MultiArray, "cerlp/region_scores", reliable)
        # Two callback groups on a multi-threaded executor (ros/spin.py): the streams are converted and
        # kept beside the tick; the tick and what changes the navigator's task (instruction, goal,
        # camera_info) never run beside each other. The decision itself runs in its own thread.
        self.streams_group, self.control_group = MutuallyExclusiveCallbackGroup(), MutuallyExclusiveCallbackGroup()
        self._bag_lock = threading.Lock()     # callbacks of both groups record to one bag
        for t in input_topics(cfg, nav):
            qos = sensor if t.sensor_qos else reliable
            group = self.streams_group if t.convert is not None else self.control_group
            self.create_subscription(MESSAGE_TYPES[t.kind], t.topic, self._callback(t), qos, callback_group=group)
        self.odom_frame = "odom"
        self.image_stamps: dict[str, float] = {}  # camera -> header stamp of its latest image (latency)
        self.ticks = 0
        self.timer = self.create_timer(1.0 / cfg.rate_hz, self._on_timer, callback_group=self.control_group)
        self.get_logger().info("; ".join(notes))

    # -- inputs ---------------------------------------------------------------------------------
    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _callback(self, t: TopicInput) -> Callable[[Any], None]:
        """The subscription callback of one input of the table: a stream is converted and kept
        (a bad message is logged, the watchdog stops the robot); an event has its handler."""
        if t.convert is None:
            if t.name.startswith("camera_info/"):
                return lambda m, cam=t.camera: self._on_camera_info(cam, m)
            return {"instruction": self._on_instruction, "goal": self._on_goal}[t.name]

        def callback(msg, topic=t.topic, name=t.name, conv=t.convert):
            self._record(topic, msg)
            if name == "odom" and getattr(msg.header, "frame_id", ""):
                self.odom_frame = msg.header.frame_id
            if name.startswith("image/"):
                self.image_stamps[name] = convert.stamp_s(msg.header)
            if not self.inputs.put(name, conv, msg, self._now_s()):
                self.get_logger().warning(f"{topic}: {self.inputs.slots[name].error}", throttle_duration_sec=2.0)
        return callback

    def _on_camera_info(self, camera: str, msg: CameraInfo) -> None:
        try:
            intr = convert.camera_info_to_intrinsics(msg)
        except convert.MessageError as exc:
            self.get_logger().warning(f"camera_info of {camera}: {exc}", throttle_duration_sec=5.0)
            return
        if intr != self.nav.embodiment.camera(camera).intrinsics:
            self.nav.set_camera_intrinsics(camera, intr)
            self.get_logger().info(f"camera {camera}: intrinsics from camera_info ({intr.width}x{intr.height}, "
                                   f"fx {intr.fx:.1f})")

    def _on_instruction(self, msg: String) -> None:
        self._record(self.cfg.instruction_topic, msg)
        try:
            targets = self.nav.set_instruction(msg.data)
            self.instruction_error = ""
            self.targets_said = 0
            self.get_logger().info(f"instruction {msg.data!r} -> target{'s' if len(targets) > 1 else ''} "
                                   + ", then ".join(repr(t.text) for t in targets))
        except CerlpError as exc:   # not understood (a negation, an unknown class): the robot keeps its task
            self.instruction_error = f"instruction {msg.data!r} refused: {exc}"
        except ValueError as exc:
            self.instruction_error = f"VLN unavailable ({exc}); send a goal_pose instead"

    def _on_goal(self, msg: PoseStamped) -> None:
        self._record(self.cfg.goal_topic, msg)
        try:
            self.nav.set_goal_world(convert.pose_to_goal_xy(msg))
            self.instruction_error = ""
        except convert.MessageError as exc:
            self.instruction_error = str(exc)

    # -- the tick -------------------------------------------------------------------------------
    def _on_timer(self) -> None:
        now_s = self._now_s()
        problems = self.inputs.problems(now_s)
        if problems:
            self.publish_command(0.0, 0.0)
            self._status("stopped", "; ".join(problems))
            return
        try:
            self._tick(now_s)
        except Exception as exc:  # a failing pipeline stops the robot, it does not kill the node
            self.publish_command(0.0, 0.0)
            self._status("error", f"pipeline raised {type(exc).__name__}: {exc}")
            self.get_logger().error(f"tick failed: {type(exc).__name__}: {exc}", throttle_duration_sec=2.0)

    def _tick(self, now_s: float) -> None:
        t0 = time.perf_counter()
        out = self.nav.tick(tick_input(self.inputs, self.nav, now_s))
        tick_ms = (time.perf_counter() - t0) * 1e3
        lim = self.nav.embodiment.limits
        v, w = safe_command(out.cmd, lim.v_max, lim.w_max)
        self.publish_command(v, w)
        stamp = self.get_clock().now().to_msg()
        scan = convert.fill_laserscan(LaserScan(), out.scan, 1.0 / self.cfg.rate_hz)
        scan.header.stamp, scan.header.frame_id = stamp, self.cfg.base_frame
        self._publish(self.pub_scan, self.cfg.scan_out_topic, scan)
        self._publish_markers(out, stamp)
        detail = {"v_mps": round(v, 4), "w_radps": round(w, 4), "tick_ms": round(tick_ms, 1)}
        if self.image_stamps:  # the oldest camera frame this command was computed from
            detail["image_stamp_s"] = min(self.image_stamps.values())
        if out.goal_world is not None:
            detail["goal"] = [round(float(g), 3) for g in out.goal_world]
        if out.target:
            detail["target"] = out.target
        if out.decision_age_s is not None:      # a decision from beside the tick took effect (or was dropped)
            detail["decision_latency_ms"] = round(1e3 * out.decision_age_s, 1)
        if out.decision_note and out.decision_note != "applied":
            detail["decision"] = out.decision_note
        k, n = self.nav.target_progress
        if out.reached and n > 1 and k > self.targets_said:
            # An errand's target reached: said once on the status topic, then on to the next one.
            detail["target_reached"] = f"{k}/{n} {self.nav.high_level.target.text}"
            self.targets_said = k
            self.nav.next_target()
        if out.safety is not None and out.safety.action != "none":
            detail["safety"] = out.safety.to_dict()
        if self.instruction_error:  # a rejected instruction or goal: the robot keeps its current task
            detail["error"] = self.instruction_error
        self._status(out.status, json.dumps(detail))
        self.ticks += 1

    def _publish_markers(self, out, stamp) -> None:
        if self.ticks % 10 == 0:
            fp = PolygonStamped()
            fp.header.stamp, fp.header.frame_id = stamp, self.cfg.base_frame
            corners = self.nav.embodiment.body.corners_base()
            fp.polygon.points = [Point32(x=float(x), y=float(y), z=0.0) for x, y in corners]
            self._publish(self.pub_footprint, "cerlp/footprint", fp)
        if out.goal_world is not None:
            g = PoseStamped()
            g.header.stamp, g.header.frame_id = stamp, self.odom_frame
            g.pose.position.x, g.pose.position.y = float(out.goal_world[0]), float(out.goal_world[1])
            g.pose.orientation.w = 1.0
            self._publish(self.pub_goal, "cerlp/goal", g)
        if out.high_level is not None:
            self._publish(self.pub_scores, "cerlp/region_scores",
                          Float32MultiArray(data=[float(s) for s in np.asarray(out.high_level.scores.scores)]))

    # -- outputs --------------------------------------------------------------------------------
    def publish_command(self, v: float, w: float) -> None:
        lim = self.nav.embodiment.limits
        v, w = safe_command((v, w), lim.v_max, lim.w_max)
        if self.cfg.twist_stamped:
            msg = convert.fill_twist(TwistStamped(), v, w)
            msg.header.stamp, msg.header.frame_id = self.get_clock().now().to_msg(), self.cfg.base_frame
        else:
            msg = convert.fill_twist(Twist(), v, w)
        self._publish(self.pub_cmd, self.cfg.cmd_vel_topic, msg)

    def _status(self, state: str, detail: str) -> None:
        self._publish(self.pub_status, self.cfg.status_topic, String(data=f"{state}: {detail}"))

    def _publish(self, pub, topic: str, msg) -> None:
        pub.publish(msg)
        self._record(topic, msg)

    def _record(self, topic: str, msg) -> None:
        if self.bag is not None:
            with self._bag_lock:
                self.bag.write(topic, msg, self.get_clock().now().nanoseconds)

    def stop(self) -> None:
        """Zero the robot (a few times: the last messages of a dying process may be lost)."""
        for _ in range(3):
            self.publish_command(0.0, 0.0)
        self._status("stopped", "shutdown")

    def close(self) -> None:
        if self.nav.worker is not None:
            self.nav.worker.close()
        if self.bag is not None:
            self.bag.close()
