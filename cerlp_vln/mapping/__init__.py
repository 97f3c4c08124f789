"""The episode's memory: an occupancy grid from the fused scans, its frontiers, a value map.

numpy / numba only, no simulator: the same maps run on a robot. After VLFM (Yokoyama et al.
2024), which keeps each map in its own module updated from (observation, pose).
"""
