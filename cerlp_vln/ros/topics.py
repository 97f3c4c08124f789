"""The topics the node subscribes to and the bag replay reads, written once (no rclpy import).

``input_topics(cfg, nav)`` lists, for a ``NodeConfig`` and the Navigator it runs, one
``TopicInput`` per topic: odometry; per camera the image (``Image``, or ``CompressedImage`` on
``<image topic>/compressed``), the depth topic (``depth: ground-truth | simulated``) and
camera_info (``use_camera_info``); the lidar (``use_lidar`` and the robot has one); the
instruction and the goal. An input with a converter is a stream the watchdog keeps
(``pipeline.LatestInputs``) and a tick requires (``pipeline.required_inputs``); one without
(camera_info, instruction, goal) is an event its consumer handles itself. The node maps
``kind`` to the rclpy message class; the bag replay matches the bag's topics without their
leading ``/``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

from cerlp_vln.perception.depth import RENDERER_DEPTHS
from cerlp_vln.ros import convert
from cerlp_vln.ros.params import NodeConfig
from cerlp_vln.scan import ScanGrid

# The message kinds of the table: the class name in its ROS package (the node imports these).
KINDS = ("Image", "CompressedImage", "CameraInfo", "Odometry", "LaserScan", "String", "PoseStamped")


@dataclass(frozen=True)
class TopicInput:
    """One subscribed topic: where, what it carries, how it becomes an input."""

    topic: str          # as configured: relative, remappable (the bag replay ignores a leading '/')
    name: str           # the input: odom | image/CAM | depth/CAM | camera_info/CAM | lidar | instruction | goal
    kind: str           # the message type, one of KINDS
    convert: Callable[[Any], Any] | None   # message -> the input's value; None: an event (see the module doc)
    sensor_qos: bool    # best-effort sensor QoS (a stream of sensor data), else reliable (commands)
    camera: str = ""    # the camera of image/, depth/ and camera_info/ inputs


def uses_depth_topic(cfg: NodeConfig) -> bool:
    """Whether the depth comes from the depth topic (metric: ground-truth; sim-ros relative: simulated)."""
    return cfg.depth in RENDERER_DEPTHS


def input_topics(cfg: NodeConfig, nav: Any) -> list[TopicInput]:
    """The inputs of the node for ``cfg`` and ``nav`` (a ``Navigator``), odometry first.

    The image converters check against the camera's size at conversion time (``nav.embodiment``
    of then: camera_info may have changed it)."""
    def hw(camera: str) -> tuple[int, int]:
        intr = nav.embodiment.camera(camera).intrinsics
        return intr.height, intr.width

    out = [TopicInput(cfg.odom_topic, "odom", "Odometry", convert.odometry_to_state, True)]
    for cam in nav.embodiment.cameras:
        n = cam.name
        image = cfg.camera_topic(cfg.image_topic, n)
        if cfg.compressed:
            out.append(TopicInput(image + "/compressed", f"image/{n}", "CompressedImage",
                                  lambda m, n=n: convert.compressed_to_rgb(m, hw(n)), True, n))
        else:
            out.append(TopicInput(image, f"image/{n}", "Image", lambda m, n=n: convert.image_to_rgb(m, hw(n)), True, n))
        if uses_depth_topic(cfg):
            out.append(TopicInput(cfg.camera_topic(cfg.depth_topic, n), f"depth/{n}", "Image",
                                  lambda m, n=n: convert.image_to_depth_m(m, hw(n)), True, n))
        if cfg.use_camera_info:
            out.append(TopicInput(cfg.camera_topic(cfg.camera_info_topic, n), f"camera_info/{n}", "CameraInfo",
                                  None, True, n))
    lidar = nav.embodiment.lidar
    if cfg.use_lidar and lidar is not None:
        grid = ScanGrid(lidar.beams, math.radians(lidar.fov_deg), lidar.range_min, lidar.range_max)
        out.append(TopicInput(cfg.lidar_topic, "lidar", "LaserScan",
                              lambda m: convert.laserscan_to_scan(m, grid), True))
    out.append(TopicInput(cfg.instruction_topic, "instruction", "String", None, False))
    out.append(TopicInput(cfg.goal_topic, "goal", "PoseStamped", None, False))
    return out
