"""``cerlp-vln sim-ros``: the embedded simulator as a robot on ROS 2 (clock, cameras, odom; takes cmd_vel)."""

from __future__ import annotations

import argparse
from pathlib import Path

from cerlp_vln.commands.options import number, seed


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sim-ros", help="publish the simulator's clock, cameras, odometry over ROS 2; take cmd_vel",
                       description="A seeded room of the embedded simulator stepped at rate_hz of simulated time: "
                                   "publishes /clock, odom, <camera>/image_raw + camera_info, the lidar (if the "
                                   "robot has one) and PRIVILEGED ground-truth depth; applies cmd_vel. Run "
                                   "`cerlp-vln ros --use-sim-time` against it exactly as against a robot. "
                                   "Parameters: cerlp_vln/ros/params.py:SimConfig (node name sim_ros).")
    p.add_argument("--params-file", type=Path, help="ROS parameters YAML (sim_ros: ros__parameters: ...)")
    p.add_argument("--robot", help="robot config name or YAML (default: dmr1)")
    p.add_argument("--seed", type=seed, help="room seed, >= 0 (default: 0)")
    from cerlp_vln.ros.params import MAX_REAL_TIME_FACTOR

    p.add_argument("--real-time-factor", type=number(above=0.0, maximum=MAX_REAL_TIME_FACTOR),
                   help=f"simulated seconds per wall second, at most, > 0 and <= {MAX_REAL_TIME_FACTOR:g} (default: 1)")
    p.add_argument("--bag", help="record the bridge's topics to this rosbag2 folder (MCAP)")
    p.add_argument("--ros-args", dest="ros_args", nargs=argparse.REMAINDER, default=[],
                   help="the rest goes to rclpy, e.g. --ros-args -r odom:=/sim/odom (last option)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cerlp_vln.commands.ros import ros_arguments

    try:
        from cerlp_vln.ros.sim_bridge import SimBridge, free_goal
        from cerlp_vln.ros.spin import spin_node
    except ImportError as exc:
        from cerlp_vln.ros import rclpy_missing

        raise rclpy_missing(exc) from None

    def ready(node) -> None:
        b = node.emb.body
        goal = free_goal(node.room, max(b.l_front, b.l_rear, b.width / 2) + 0.3, node.cfg.seed)
        x, y, yaw = node.room.start_pose
        print(f"sim_ros up: robot {node.emb.name}, room seed {node.cfg.seed} ({node.room.size_m[0]:.1f} x "
              f"{node.room.size_m[1]:.1f} m), start ({x:.2f}, {y:.2f}, {yaw:.2f}); a free goal: "
              f"({goal[0]:.2f}, {goal[1]:.2f}) in frame {node.cfg.odom_frame}", flush=True)

    from cerlp_vln.ros.params import SimConfig

    return spin_node(SimBridge, ros_arguments(args, ["robot", "seed", "real_time_factor", "bag"], SimConfig, "sim_ros"),
                     ready)
