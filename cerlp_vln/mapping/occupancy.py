"""A log-odds occupancy grid in the world frame, built from fused virtual scans and odometry.

Each scan is ray cast from the drive centre: every cell a beam crosses before its return gets
``l_free``, the cell of the return ``l_occ`` (a beam with no return, ``range_max``, frees cells
out to ``no_return_free_m`` only, and only where a sensor looks: a camera ring's gaps and the
space past the depth a camera resolves hold ``range_max`` too). Log-odds are clamped to
``[l_min, l_max]`` so a cell seen wrongly once can change back (Thrun et al., Probabilistic
Robotics, Sec. 9.2). Cells never crossed stay at 0: unknown.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba
import numpy as np

from cerlp_vln.config import positive
from cerlp_vln.scan import Scan


# The episode map and its layers (value, inspected, distances) are allocated at its size: 4 million
# cells (2000 x 2000, 100 m across at 5 cm, a few hundred MB in all) is beyond any building's floor.
MAX_MAP_CELLS = 4_000_000


@dataclass(frozen=True)
class OccupancyConfig:
    """Grid geometry and log-odds increments (values ours; the resolution is the issue's 0.05 m)."""

    # 1 cm is finer than any depth camera resolves at range, 1 m coarser than any doorway.
    resolution_m: float = field(default=0.05, metadata={"min": 0.01, "max": 1.0})
    size_m: float = field(default=24.0, metadata=positive())        # square grid centred on the episode's start
    l_free: float = -0.4              # log-odds added to a cell a beam crosses
    l_occ: float = 0.85               # ... to the cell of a return
    l_min: float = -2.0
    l_max: float = 3.5
    free_below: float = -0.3          # a cell is free when its log-odds is below this, occupied above occ_above
    occ_above: float = 0.5
    no_return_free_m: float = field(default=3.0, metadata={"min": 0.0})  # beams without a return free this far

    def __post_init__(self) -> None:
        cells = math.ceil(self.size_m / self.resolution_m) ** 2
        if cells > MAX_MAP_CELLS:
            raise ValueError(f"size_m {self.size_m} at resolution_m {self.resolution_m} makes a map of "
                             f"{cells:.3g} cells (at most {MAX_MAP_CELLS:.0e}: {self.resolution_m * 2000:g} m across)")


@numba.njit(cache=True)
def _integrate(logodds, touched, ox, oy, res, x, y, yaw, angles, ranges, seen_from, range_max, no_return_m,
               l_free, l_occ, l_min, l_max):
    """Ray cast one scan into the grid (cell walk of Amanatides & Woo, exact for a segment); a
    beam frees only the cells it crosses beyond ``seen_from[k]`` (m; inf: the beam is unused)."""
    ny, nx = logodds.shape
    for k in range(angles.shape[0]):
        if not seen_from[k] < math.inf:
            continue
        r = ranges[k]
        hit = r < range_max
        length = r if hit else min(no_return_m, range_max)
        if length <= 0.0:
            continue
        a = yaw + angles[k]
        dx = math.cos(a)
        dy = math.sin(a)
        fx = (x - ox) / res
        fy = (y - oy) / res
        i = int(math.floor(fx))
        j = int(math.floor(fy))
        ex = (x + dx * length - ox) / res
        ey = (y + dy * length - oy) / res
        ei = int(math.floor(ex))
        ej = int(math.floor(ey))
        si = 1 if dx > 0 else -1
        sj = 1 if dy > 0 else -1
        tdx = abs(1.0 / dx) if dx != 0.0 else 1e30
        tdy = abs(1.0 / dy) if dy != 0.0 else 1e30
        tmx = ((i + 1 - fx) if dx > 0 else (fx - i)) * tdx if dx != 0.0 else 1e30
        tmy = ((j + 1 - fy) if dy > 0 else (fy - j)) * tdy if dy != 0.0 else 1e30
        n_steps = abs(ei - i) + abs(ej - j)
        unseen_cells = seen_from[k] / res     # the near part no sensor sees: left as it is
        for _ in range(n_steps):
            if 0 <= i < nx and 0 <= j < ny and min(tmx, tmy) > unseen_cells:
                v = logodds[j, i] + l_free
                logodds[j, i] = v if v > l_min else l_min
                touched[j, i] = True
            if tmx < tmy:
                tmx += tdx
                i += si
            else:
                tmy += tdy
                j += sj
        if 0 <= ei < nx and 0 <= ej < ny:
            v = logodds[ej, ei] + (l_occ if hit else l_free)
            logodds[ej, ei] = min(max(v, l_min), l_max)
            touched[ej, ei] = True


class GridFrame:
    """Where a world-frame grid of square cells lies: cell (i, j) = (column, row) holds world x in
    [origin_x + i res, origin_x + (i+1) res), y likewise; arrays over it are (ny, nx). The episode
    map (``OccupancyGrid``) and the global path's costmap (``planning.global_path``) are both one."""

    def __init__(self, origin_xy: np.ndarray, resolution_m: float, shape: tuple[int, int]):
        self.origin = np.asarray(origin_xy, dtype=float).reshape(2)
        self.resolution_m = float(resolution_m)
        self.shape = (int(shape[0]), int(shape[1]))

    @property
    def nx(self) -> int:
        return self.shape[1]

    @property
    def ny(self) -> int:
        return self.shape[0]

    def cell(self, xy: np.ndarray) -> np.ndarray:
        """(..., 2) world points -> integer (i, j) cells (may lie off the grid)."""
        return np.floor((np.asarray(xy, dtype=float) - self.origin) / self.resolution_m).astype(np.int64)

    def center_world(self, ij: np.ndarray) -> np.ndarray:
        """(..., 2) cells -> world coordinates of their centres."""
        return self.origin + (np.asarray(ij, dtype=float) + 0.5) * self.resolution_m

    def inside(self, ij: np.ndarray) -> np.ndarray:
        ij = np.asarray(ij)
        return (ij[..., 0] >= 0) & (ij[..., 0] < self.shape[1]) & (ij[..., 1] >= 0) & (ij[..., 1] < self.shape[0])


class OccupancyGrid(GridFrame):
    """(ny, nx) log-odds grid, ``size_m`` square, centred on ``center_xy``."""

    def __init__(self, cfg: OccupancyConfig, center_xy: np.ndarray):
        self.cfg = cfg
        n = int(math.ceil(cfg.size_m / cfg.resolution_m))
        super().__init__(np.asarray(center_xy, dtype=float).reshape(2) - 0.5 * n * cfg.resolution_m,
                         cfg.resolution_m, (n, n))
        self.logodds = np.zeros(self.shape)
        self.touched = np.zeros(self.shape, dtype=np.bool_)   # crossed by a beam at least once

    def integrate(self, scan: Scan, pose_world: np.ndarray, seen_from_m: np.ndarray | None = None) -> None:
        """Ray cast ``scan`` (base frame) taken at ``pose_world`` (x, y, yaw); ``seen_from_m`` (bins,)
        the range along each bin beyond which a sensor sees (inf: none does; None: all of every bin)."""
        c = self.cfg
        seen_from = (np.zeros(scan.grid.bins) if seen_from_m is None else
                     np.ascontiguousarray(seen_from_m, dtype=np.float64))
        x, y, yaw = (float(v) for v in pose_world)
        _integrate(self.logodds, self.touched, float(self.origin[0]), float(self.origin[1]), c.resolution_m,
                   x, y, yaw, np.ascontiguousarray(scan.grid.angles(), dtype=np.float64),
                   np.ascontiguousarray(scan.ranges, dtype=np.float64), seen_from, float(scan.range_max),
                   c.no_return_free_m, c.l_free, c.l_occ, c.l_min, c.l_max)

    def raycast(self, pose_world: np.ndarray, angles_rad: np.ndarray, max_m: float) -> np.ndarray:
        """(n,) distance from ``pose_world`` along each base-frame bearing to the first occupied
        cell, sampled every half cell (``max_m`` where there is none within it)."""
        x, y, yaw = (float(v) for v in pose_world)
        steps = np.arange(0.5 * self.resolution_m, max_m, 0.5 * self.resolution_m)
        a = yaw + np.asarray(angles_rad, dtype=float)[:, None]
        ij = self.cell(np.stack([x + np.cos(a) * steps, y + np.sin(a) * steps], axis=-1))
        inside = self.inside(ij)
        hit = np.zeros(inside.shape, dtype=bool)   # only the sampled cells: no full-grid mask per tick
        hit[inside] = self.logodds[ij[..., 1][inside], ij[..., 0][inside]] > self.cfg.occ_above
        return np.where(hit.any(axis=1), steps[np.argmax(hit, axis=1)], max_m)

    def free(self) -> np.ndarray:
        return self.logodds < self.cfg.free_below

    def occupied(self) -> np.ndarray:
        return self.logodds > self.cfg.occ_above

    def unknown(self) -> np.ndarray:
        """Never crossed by a beam (a crossed cell of log-odds near 0 is uncertain, not unexplored)."""
        return ~self.touched

    def explored_area_m2(self) -> float:
        return float(self.touched.sum()) * self.cfg.resolution_m ** 2

