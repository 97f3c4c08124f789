"""``cerlp-vln ros``: the navigation node on a ROS 2 Jazzy graph (a robot, or ``sim-ros``)."""

from __future__ import annotations

import argparse
from pathlib import Path

from cerlp_vln.errors import InputError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("ros", help="run the navigation node on ROS 2 (cameras + odom -> cmd_vel)",
                       description="The CeRLP/VLN pipeline as a ROS 2 node `cerlp_vln`: subscribes to each camera, "
                                   "odometry, an optional lidar, an instruction (VLN) or a goal pose "
                                   "(point-to-point); publishes cmd_vel, the virtual scan, a status line and "
                                   "markers. Parameters: the fields of cerlp_vln/ros/params.py:NodeConfig (docs/ros2.md). "
                                   "Options given here override the params file.")
    p.add_argument("--params-file", type=Path, help="ROS parameters YAML (cerlp_vln: ros__parameters: ...)")
    p.add_argument("--robot", help="robot config name or YAML")
    p.add_argument("--planner", help="local planner: dclp | dwa")
    p.add_argument("--depth", help="ground-truth | simulated | a depth model name / folder")
    p.add_argument("--scorer", choices=["auto", "clip", "none"], help="VLN scorer")
    p.add_argument("--clip-weights", help="open_clip pretrained tag or local checkpoint")
    p.add_argument("--bag", help="record the node's topics to this rosbag2 folder (MCAP)")
    p.add_argument("--use-sim-time", action="store_true", help="follow /clock (against `cerlp-vln sim-ros`)")
    p.add_argument("--ros-args", dest="ros_args", nargs=argparse.REMAINDER, default=[],
                   help="the rest goes to rclpy, e.g. --ros-args -r cmd_vel:=/robot/cmd_vel (last option)")
    p.set_defaults(func=run)


def ros_arguments(args: argparse.Namespace, names: list[str], config: type | None = None,
                  node_name: str = "cerlp_vln") -> list[str]:
    """``--ros-args --params-file F -p name:=value ...`` from the options (CLI over file).

    The params file is read as the bag replay reads it (``ros.params.load_params_file``: our
    YAML parser, the block of ``node_name`` or ``/**``, every key a field of ``config``, every
    value in range) before rclpy sees it: rcl would ignore an unknown key, or the whole file."""
    from cerlp_vln.ros.params import NodeConfig, load_params_file

    out = ["--ros-args"]
    if args.params_file is not None:
        if not args.params_file.is_file():
            raise InputError(f"{args.params_file}: no such params file")
        load_params_file(args.params_file, config or NodeConfig, node_name)
        out += ["--params-file", str(args.params_file)]
    for name in names:
        value = getattr(args, name, None)
        if value is not None:
            out += ["-p", f"{name}:={value}"]
    if getattr(args, "use_sim_time", False):
        out += ["-p", "use_sim_time:=true"]
    return out + list(args.ros_args)


def run(args: argparse.Namespace) -> int:

    try:
        from cerlp_vln.ros.node import NavigatorNode
        from cerlp_vln.ros.spin import spin_node
    except ImportError as exc:
        from cerlp_vln.ros import rclpy_missing

        raise rclpy_missing(exc) from None

    def ready(node) -> None:
        print(f"cerlp_vln node up: robot {node.nav.embodiment.name}, planner {node.cfg.planner}; "
              + "; ".join(node.notes), flush=True)

    # Two threads: the node's input streams are kept beside its control tick (ros/node.py's groups).
    return spin_node(NavigatorNode, ros_arguments(args, ["robot", "planner", "depth", "scorer", "clip_weights", "bag"]),
                     ready, threads=2)
