"""A top-down value map of the region scores (VLFM, Yokoyama et al. 2024, Sec. IV-B).

At each decision, every camera's left / center / right score is written over that region's
wedge of the camera's horizontal field of view, out to the range the scan saw along each
bearing (what the camera actually looked at), and merged with what the map holds by a
confidence weight: c = cos^2 of the angle from the camera's optical axis (VLFM's weight), so a
view that looks straight at a cell counts more than one that sees it at the edge:

    v <- (c_old v_old + c v) / (c_old + c),     c_old <- (c_old^2 + c^2) / (c_old + c)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cerlp_vln.config import positive
from cerlp_vln.mapping.occupancy import OccupancyGrid
from cerlp_vln.scan import Scan


@dataclass(frozen=True)
class CameraWedges:
    """One camera's horizontal geometry in the base frame: the optical axis' yaw and the bearing
    edges of its three regions (left edge, left|center, center|right, right edge), rad, left positive."""

    axis_yaw_rad: float
    edges_rad: np.ndarray    # (4,) decreasing: regions are [edges[k+1], edges[k]]


@dataclass(frozen=True)
class ValueMapConfig:
    max_range_m: float = field(default=6.0, metadata=positive())   # scores are not written farther than this
    inspect_m: float = field(default=1.0, metadata=positive())     # a cell some camera saw from this near is inspected


class ValueMap:
    """(ny, nx) value and confidence, on the occupancy grid's cells."""

    def __init__(self, grid: OccupancyGrid, cfg: ValueMapConfig = ValueMapConfig()):
        self.grid = grid
        self.cfg = cfg
        self.value = np.zeros(grid.shape)
        self.confidence = np.zeros(grid.shape)
        self.inspected = np.zeros(grid.shape, dtype=bool)   # seen by some camera from within inspect_m
        self._view_key, self._view_scan, self._view_cache = None, None, None

    def update(self, scores: np.ndarray, wedges: CameraWedges, pose_world: np.ndarray, scan: Scan) -> None:
        """Write one camera's (3,) region scores over its wedges, seen from ``pose_world``."""
        view = self._view(pose_world, scan)
        if view is None:
            return
        (j0, j1, i0, i1), bearing, visible, dist = view
        off_axis = _wrap(bearing - wedges.axis_yaw_rad)
        e = _wrap(wedges.edges_rad - wedges.axis_yaw_rad)          # relative to the axis, decreasing
        in_fov = visible & (off_axis <= e[0]) & (off_axis >= e[3])
        self.inspected[j0:j1, i0:i1] |= in_fov & (dist <= self.cfg.inspect_m)
        region = np.where(off_axis > e[1], 0, np.where(off_axis > e[2], 1, 2))
        new_v = np.asarray(scores, dtype=float)[region]
        new_c = np.where(in_fov, np.cos(off_axis) ** 2, 0.0)
        v_old = self.value[j0:j1, i0:i1]
        c_old = self.confidence[j0:j1, i0:i1]
        total = c_old + new_c
        upd = in_fov & (total > 0)
        v_old[upd] = (c_old[upd] * v_old[upd] + new_c[upd] * new_v[upd]) / total[upd]
        c_old[upd] = (c_old[upd] ** 2 + new_c[upd] ** 2) / total[upd]

    def _view(self, pose_world: np.ndarray, scan: Scan):
        """The window of cells around the robot, each cell's bearing (base frame), whether the scan
        saw that far and its distance from the robot: the same for every camera of one decision,
        so computed once per pose and scan."""
        key = tuple(float(v) for v in pose_world)
        if self._view_scan is scan and self._view_key == key:
            return self._view_cache
        g = self.grid
        res = g.resolution_m
        x, y, yaw = key
        r_cells = int(np.ceil(self.cfg.max_range_m / res))
        rc = g.cell([x, y])
        j0, j1 = max(rc[1] - r_cells, 0), min(rc[1] + r_cells + 1, g.shape[0])
        i0, i1 = max(rc[0] - r_cells, 0), min(rc[0] + r_cells + 1, g.shape[1])
        view = None
        if j0 < j1 and i0 < i1:
            cy = g.origin[1] + (np.arange(j0, j1) + 0.5) * res
            cx = g.origin[0] + (np.arange(i0, i1) + 0.5) * res
            dx, dy = cx[None, :] - x, cy[:, None] - y
            dist = np.hypot(dx, dy)
            bearing = _wrap(np.arctan2(dy, dx) - yaw)                 # base frame
            # Seen: no farther than the scan's range along that bearing (plus a cell: the surface itself).
            k = scan.grid.bin_index(bearing)
            seen_m = np.where(k >= 0, scan.ranges[np.clip(k, 0, None)].astype(float), 0.0)
            visible = (dist <= np.minimum(seen_m + res, self.cfg.max_range_m)) & (dist > 0)
            view = ((j0, j1, i0, i1), bearing, visible, dist)
        self._view_key, self._view_scan, self._view_cache = key, scan, view
        return view


def _wrap(a: np.ndarray) -> np.ndarray:
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi
