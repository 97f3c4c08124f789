"""cerlp-vln: camera -> metric virtual scan -> dimension-configurable local planner -> VLN.

Importing the package loads numpy and small helpers only: torch, open_clip, transformers,
mujoco, rclpy and rerun are imported inside the adapters that use them.
"""

__version__ = "0.1.0"
