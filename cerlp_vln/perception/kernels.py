"""The per-frame hot loop of visual-to-scan, jitted with numba.

One pass over the pixels: height test first (most pixels are floor or above the robot and
stop there), then range, angle and the minimum per bin, with no temporary arrays.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, nogil=True, fastmath=False)
def project_min(depth: np.ndarray, rays: np.ndarray, origin: np.ndarray, h_min: float, h_max: float,
                range_min: float, range_max: float, fov_start: float, inc: float,
                full_circle: bool, ranges: np.ndarray) -> None:
    """ranges[k] = min(ranges[k], r) over pixels whose base-frame point passes the filters.

    depth (N,) optical z (m); rays (N, 3) base-frame rays; origin (3,) camera centre.
    """
    n_bins = ranges.shape[0]
    ox, oy, oz = origin[0], origin[1], origin[2]
    for i in range(depth.shape[0]):
        z_opt = depth[i]
        if not (z_opt > 0.0) or z_opt == np.inf:  # NaN fails the comparison
            continue
        z = oz + z_opt * rays[i, 2]
        if not (z > h_min and z < h_max):
            continue
        x = ox + z_opt * rays[i, 0]
        y = oy + z_opt * rays[i, 1]
        r = math.sqrt(x * x + y * y)
        if r < range_min or r >= range_max:
            continue
        k = int(math.floor((math.atan2(y, x) - fov_start) / inc))
        if full_circle:
            k = k % n_bins
        elif k < 0 or k >= n_bins:
            continue
        if r < ranges[k]:
            ranges[k] = r
