"""The scan shared by sensors and planners: what ``sensor_msgs/LaserScan`` holds.

Bin rule: a scan of ``n`` bins over ``fov`` (centred on the base x axis) splits the field into
``n`` equal sectors; ``ranges[k]`` is at angle ``angle_min + k * angle_increment`` (the sector's
centre, as LaserScan places beams) and holds the minimum range of all returns whose angle lies
in ``[centre - inc/2, centre + inc/2)``. A 360 deg scan wraps around; in a narrower scan an
angle outside the field (``angle_max + inc/2`` included) is dropped, never written past the end.
A bin with no return holds ``range_max`` (Alg. 2); returns below ``range_min`` or beyond
``range_max`` are dropped, as ``pointcloud_to_laserscan`` does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cerlp_vln.geometry import wrap_angle


@dataclass(frozen=True)
class ScanGrid:
    """The angular layout of a scan (no data)."""

    bins: int
    fov_rad: float = 2.0 * math.pi
    range_min: float = 0.0
    range_max: float = 10.0

    @property
    def angle_increment(self) -> float:
        return self.fov_rad / self.bins

    @property
    def angle_min(self) -> float:
        return -self.fov_rad / 2.0 + self.angle_increment / 2.0

    @property
    def angle_max(self) -> float:
        return self.angle_min + (self.bins - 1) * self.angle_increment

    @property
    def full_circle(self) -> bool:
        return abs(self.fov_rad - 2.0 * math.pi) < 1e-9

    def angles(self) -> np.ndarray:
        """(bins,) centre angle of every bin (rad)."""
        return self.angle_min + self.angle_increment * np.arange(self.bins)

    def bin_index(self, angle_rad: np.ndarray) -> np.ndarray:
        """Bin of each angle; -1 where it falls outside a partial field of view."""
        k = np.floor((np.asarray(angle_rad) + self.fov_rad / 2.0) / self.angle_increment).astype(np.int64)
        if self.full_circle:
            return k % self.bins
        return np.where((k >= 0) & (k < self.bins), k, -1)

    def empty(self) -> "Scan":
        return Scan(self, np.full(self.bins, self.range_max, dtype=np.float32))


@dataclass(frozen=True)
class Scan:
    """A planar scan in the base frame. ``ranges`` is float32, ``range_max`` where nothing was seen."""

    grid: ScanGrid
    ranges: np.ndarray

    # LaserScan field names, so a ROS user reads them unchanged.
    @property
    def angle_min(self) -> float:
        return self.grid.angle_min

    @property
    def angle_max(self) -> float:
        return self.grid.angle_max

    @property
    def angle_increment(self) -> float:
        return self.grid.angle_increment

    @property
    def range_min(self) -> float:
        return self.grid.range_min

    @property
    def range_max(self) -> float:
        return self.grid.range_max

    def points_base(self) -> np.ndarray:
        """(k, 2) x, y of the bins that saw something (range < range_max)."""
        hit = self.ranges < self.grid.range_max
        a = self.grid.angles()[hit]
        r = self.ranges[hit].astype(float)
        return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)

    def to_laserscan_dict(self) -> dict:
        """The ``sensor_msgs/LaserScan`` fields (no header), JSON-ready."""
        return {
            "angle_min": self.angle_min,
            "angle_max": self.angle_max,
            "angle_increment": self.angle_increment,
            "range_min": self.range_min,
            "range_max": self.range_max,
            "ranges": [round(float(r), 4) for r in self.ranges],
        }


def scan_from_points(points_xy: np.ndarray, grid: ScanGrid) -> Scan:
    """Polar-bin (k, 2) base-frame points into a scan by minimum range (Alg. 2, step 3)."""
    ranges = np.full(grid.bins, grid.range_max, dtype=np.float32)
    if len(points_xy):
        x, y = points_xy[:, 0], points_xy[:, 1]
        r = np.hypot(x, y)
        k = grid.bin_index(np.arctan2(y, x))
        keep = (k >= 0) & (r >= grid.range_min) & (r < grid.range_max)
        np.minimum.at(ranges, k[keep], r[keep].astype(np.float32))
    return Scan(grid, ranges)


def fuse_min(scans: list[Scan]) -> Scan:
    """Several scans on one grid -> one, by minimum per bin (cameras + lidar)."""
    if not scans:
        raise ValueError("fuse_min needs at least one scan")
    grid = scans[0].grid
    for s in scans[1:]:
        if s.grid != grid:
            raise ValueError(f"cannot fuse scans on different grids: {grid} vs {s.grid}; rebin first")
    return Scan(grid, np.minimum.reduce([s.ranges for s in scans]))


def rebin(scan: Scan, grid: ScanGrid, x: float = 0.0, y: float = 0.0, yaw: float = 0.0) -> Scan:
    """Re-express a scan taken at sensor pose (x, y, yaw) in the base frame, on another grid."""
    hit = scan.ranges < scan.grid.range_max
    a = scan.grid.angles()[hit] + yaw
    r = scan.ranges[hit].astype(float)
    pts = np.stack([x + r * np.cos(a), y + r * np.sin(a)], axis=1)
    return scan_from_points(pts, grid)


def clear_goal_base(goal_base: np.ndarray, scan: Scan, clearance_m: float, half_cone_rad: float = 0.17,
                    min_m: float = 0.1) -> np.ndarray:
    """The goal moved back along its bearing to ``clearance_m`` before the nearest return within
    +-``half_cone_rad`` of it (never behind the robot: at least ``min_m`` out)."""
    dist = float(np.hypot(*goal_base))
    if dist <= 1e-6:
        return goal_base
    bearing = math.atan2(goal_base[1], goal_base[0])
    d_ang = wrap_angle(scan.grid.angles() - bearing)
    near = scan.ranges[np.abs(d_ang) <= half_cone_rad]
    free = float(near.min()) - clearance_m if near.size else dist
    if free >= dist:
        return goal_base
    return goal_base * (max(free, min(min_m, dist)) / dist)
