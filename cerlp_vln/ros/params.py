"""The node's and the simulator bridge's parameters: one frozen dataclass each, declared once.

ROS parameters carry the dataclass field names unchanged, so a ``--params-file`` (the usual
``node_name: {ros__parameters: {...}}`` YAML, ``/**`` for any node) and the CLI options set
the same values. Topic names hold ``{camera}`` where there is one per camera; all are relative
(remappable, namespaced). No rclpy import here: ``declare`` takes the node.
"""

from __future__ import annotations

import contextlib
import dataclasses
import string
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from cerlp_vln.config import from_dict, load_yaml, positive
from cerlp_vln.errors import CerlpError, ConfigError

# Above these a timer spins a core for nothing: a navigator tick takes milliseconds, and the
# simulator renders every camera on each step.
MAX_NODE_RATE_HZ = 100.0
MAX_SIM_RATE_HZ = 1000.0
MAX_REAL_TIME_FACTOR = 100.0
# Parameters rclpy adds to every node (they are not ours to check).
ROS_OWN_PARAMETERS = ("use_sim_time", "start_type_description_service")


@dataclass(frozen=True)
class NodeConfig:
    """``cerlp-vln ros``: what the node runs and which topics it uses."""

    robot: str = "dmr1"                  # robot config name or YAML (configs/robots)
    planner: str = "dclp"                # local planner: dclp | dwa
    # ground-truth (the metric depth topic: an RGB-D camera, or sim-ros) | simulated | a depth model name / folder
    depth: str = "depth-anything-v2-small"
    calibration: tuple[str, ...] = ()  # per camera "NAME=cal.yaml" from `cerlp-vln calibrate` (depth models)
    scorer: str = "auto"                 # auto (CLIP if its weights load, else point-to-point only) | clip | none
    clip_weights: str = ""               # open_clip pretrained tag or local checkpoint
    vln_config: str = "default"          # configs/vln/NAME.yaml or a path
    safety: str = "default"              # safety layer: configs/safety/NAME.yaml or a path; "off": none
    # async: high-level decisions run in a thread of their own and the control tick never waits for
    # one (app/decision_worker.py); lockstep: each decision inside the tick that asks for it
    decisions: str = field(default="async", metadata={"choices": ("async", "lockstep")})
    decision_max_age_s: float = field(default=2.0, metadata=positive(max=600.0))   # async: older ones are dropped
    rate_hz: float = field(default=10.0, metadata=positive(max=MAX_NODE_RATE_HZ))   # control ticks per second
    stale_timeout_s: float = field(default=0.5, metadata=positive())   # older inputs stop the robot
    goal_tolerance_m: float = field(default=0.3, metadata=positive())  # point-to-point: reached within this
    twist_stamped: bool = False          # publish geometry_msgs/TwistStamped instead of Twist
    compressed: bool = False             # subscribe to sensor_msgs/CompressedImage on image_topic + "/compressed"
    use_camera_info: bool = True         # camera_info overrides the configured intrinsics
    use_lidar: bool = True               # fuse lidar_topic when the robot config has a lidar
    image_topic: str = "{camera}/image_raw"
    camera_info_topic: str = "{camera}/camera_info"
    depth_topic: str = "{camera}/depth/image_raw"   # 32FC1 m or 16UC1 mm; used with depth: ground-truth | simulated
    odom_topic: str = "odom"
    lidar_topic: str = "scan"
    instruction_topic: str = "instruction"          # std_msgs/String: VLN mode
    goal_topic: str = "goal_pose"                   # geometry_msgs/PoseStamped (odometry frame): point-to-point
    cmd_vel_topic: str = "cmd_vel"
    scan_out_topic: str = "virtual_scan"            # the fused virtual scan, sensor_msgs/LaserScan
    status_topic: str = "cerlp/status"              # std_msgs/String
    base_frame: str = "base_link"
    bag: str = ""                                   # record the node's topics to this rosbag2 folder (MCAP)

    def camera_topic(self, pattern: str, camera: str) -> str:
        return pattern.format(camera=camera)


@dataclass(frozen=True)
class SimConfig:
    """``cerlp-vln sim-ros``: the embedded simulator as a robot on the ROS graph."""

    robot: str = "dmr1"
    seed: int = field(default=0, metadata={"min": 0})    # room seed (sim/rooms.py generate_room)
    # cameras render at this width (intrinsics scaled, published in camera_info); MuJoCo's framebuffer bounds it
    render_width: int = field(default=320, metadata={"min": 16, "max": 4096})
    rate_hz: float = field(default=10.0, metadata=positive(max=MAX_SIM_RATE_HZ))  # simulation steps per second of sim time
    real_time_factor: float = field(default=1.0, metadata=positive(max=MAX_REAL_TIME_FACTOR))  # sim s per wall s, at most
    cmd_timeout_s: float = field(default=0.5, metadata=positive())         # older cmd_vel: the robot brakes
    publish_depth: bool = True           # simulator ground-truth depth (32FC1) per camera: PRIVILEGED
    publish_lidar: bool = True           # the simulated lidar as LaserScan, when the robot has one
    twist_stamped: bool = False
    image_topic: str = "{camera}/image_raw"
    camera_info_topic: str = "{camera}/camera_info"
    depth_topic: str = "{camera}/depth/image_raw"
    odom_topic: str = "odom"
    lidar_topic: str = "scan"
    cmd_vel_topic: str = "cmd_vel"
    status_topic: str = "sim/status"
    odom_frame: str = "odom"
    base_frame: str = "base_link"
    bag: str = ""


def declare(node: Any, cls: type) -> Any:
    """Declare every field of ``cls`` as a ROS parameter (default: the field's) and read them back."""
    from rcl_interfaces.msg import ParameterDescriptor

    values = {}
    defaults = cls()
    loose = ParameterDescriptor(dynamic_typing=True)  # `rate_hz: 10` in a file is fine; from_dict checks types
    for f in fields(cls):
        default = getattr(defaults, f.name)
        if isinstance(default, tuple):  # an empty default has no type: say it is a string array
            from rclpy.parameter import Parameter

            p = node.declare_parameter(f.name, Parameter.Type.STRING_ARRAY)
            values[f.name] = list(p.value or [])
        else:
            values[f.name] = node.declare_parameter(f.name, default, loose).value
    source = f"ROS parameters of node {node.get_name()!r}"
    # rclpy keeps a parameter it was given but nobody declared, silently (`robto: dmr2`, `-p robto:=dmr2`).
    given = getattr(node, "_parameter_overrides", {})
    unknown = sorted(set(given) - {f.name for f in fields(cls)} - set(ROS_OWN_PARAMETERS))
    if unknown:
        raise ConfigError(source, unknown[0], f"unknown parameter (expected one of: "
                                              f"{', '.join(f.name for f in fields(cls))})")
    return checked(from_dict(cls, values, source), source)


def checked(cfg: Any, source: str) -> Any:
    """``cfg`` after the checks a field's metadata cannot say: every ``*_topic`` pattern holds no
    field but ``{camera}`` (``{cam}`` was a KeyError at the first camera)."""
    for f in fields(cfg):
        if f.name.endswith("_topic"):
            _check_topic_pattern(getattr(cfg, f.name), source, f.name)
    return cfg


def _check_topic_pattern(pattern: str, source: str, key: str) -> None:
    try:
        names = [name for _, name, _, _ in string.Formatter().parse(pattern) if name is not None]
    except ValueError as exc:
        raise ConfigError(source, key, f"bad braces in {pattern!r}: {exc}") from None
    if not pattern.strip() or any(name != "camera" for name in names):
        raise ConfigError(source, key, f"{pattern!r}: a topic name, where {{camera}} (and no other field) "
                                       "stands for each camera's name")


@contextlib.contextmanager
def parameter_blamed(name: str, value: Any):
    """Inside, an error of what the parameter ``name`` named (a robot file, a VLN config) names
    the parameter too: ``parameter robot = nosuch: nosuch: no such file ...``."""
    try:
        yield
    except CerlpError as exc:
        raise ConfigError(f"parameter {name} = {value}", None, str(exc)) from None


def load_params_file(path: str | Path, cls: type, node_name: str = "cerlp_vln") -> Any:
    """Read a ROS ``--params-file`` YAML into ``cls`` without a ROS graph (bag replay).

    Uses the ``ros__parameters`` of ``node_name`` (or of ``/**``); unknown keys are errors.
    """
    data = load_yaml(path)
    for key in (node_name, f"/{node_name}", "/**"):
        block = data.get(key)
        if isinstance(block, dict) and isinstance(block.get("ros__parameters"), dict):
            params = {k: v for k, v in block["ros__parameters"].items() if k not in ROS_OWN_PARAMETERS}
            return checked(from_dict(cls, params, str(path)), str(path))
    raise ConfigError(str(path), node_name, "no `ros__parameters` for this node (or for /**)")


def with_overrides(cfg: Any, **kw: Any) -> Any:
    """``cfg`` with the given (not None) fields replaced: CLI options over the params file."""
    return dataclasses.replace(cfg, **{k: v for k, v in kw.items() if v is not None})
