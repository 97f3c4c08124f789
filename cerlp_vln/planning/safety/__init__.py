"""The safety layer behind every local planner (Nav2's order): velocity smoother -> collision
monitor (approach, stop and slowdown zones on the robot's rectangle) -> base, with recovery."""

from cerlp_vln.planning.safety.config import SafetyConfig, load_safety_config
from cerlp_vln.planning.safety.layer import SafetyLayer, SafetyStatus

__all__ = ["SafetyConfig", "SafetyLayer", "SafetyStatus", "load_safety_config"]
