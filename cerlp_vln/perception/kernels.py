"""The per-frame hot loops of perception, jitted with numba: visual-to-scan, simulated depth, scale correction.

Visual-to-scan is one pass over the pixels: height test first (most pixels are floor or above
the robot and stop there), then range, angle and the minimum per bin, with no temporary arrays.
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


# --- simulated relative depth (perception/depth/simulated.py): the same float32 arithmetic as
# numpy's, in one pass over the pixels instead of a temporary array per operation.

@numba.njit(cache=True, nogil=True, fastmath=False)
def inverse_depth_edges(depth: np.ndarray, inv: np.ndarray, jump: np.ndarray) -> None:
    """inv = 1/Z (0 where Z is not finite or not > 0); jump = 1 where inv differs from its left or
    upper neighbour by more than 10 % of its own value (floored at 1e-3 1/m). (H, W) arrays."""
    h, w = depth.shape
    one, floor_z, floor_inv, tenth = np.float32(1.0), np.float32(1e-6), np.float32(1e-3), np.float32(0.1)
    for i in range(h):
        for j in range(w):
            z = depth[i, j]
            inv[i, j] = one / max(z, floor_z) if (math.isfinite(z) and z > 0) else np.float32(0.0)
    for i in range(h):
        for j in range(w):
            v = inv[i, j]
            lim = np.float32(tenth * max(v, floor_inv))
            e = (j > 0 and abs(np.float32(v - inv[i, j - 1])) > lim) or (
                i > 0 and abs(np.float32(v - inv[i - 1, j])) > lim)
            jump[i, j] = 1 if e else 0


@numba.njit(cache=True, nogil=True, fastmath=False)
def relative_from_inverse(inv: np.ndarray, blurred: np.ndarray, band: np.ndarray, s1: float, s2: float,
                          noise: np.ndarray, noise_std: float, out: np.ndarray) -> None:
    """out = (x - s2) / s1 * float32(1 + noise_std * noise), x = blurred inside the band, else inv.
    ``noise`` (H, W) standard normals (float64), or an empty array for none; ``band`` empty: no blur."""
    h, w = inv.shape
    f1, f2 = np.float32(s1), np.float32(s2)
    blur, noisy = band.size > 0, noise.size > 0
    for i in range(h):
        for j in range(w):
            x = blurred[i, j] if blur and band[i, j] else inv[i, j]
            r = np.float32(np.float32(x - f2) / f1)
            if noisy:
                r = np.float32(r * np.float32(1.0 + noise_std * noise[i, j]))
            out[i, j] = r


@numba.njit(cache=True, nogil=True, fastmath=False)
def metric_from_relative(rel: np.ndarray, s1: float, s2: float, out: np.ndarray) -> None:
    """out = 1 / (s1 rel + s2) in float32 (numpy's roundings), NaN where that is not finite and > 0.
    1-D arrays (the caller flattens)."""
    f1, f2, one, nan = np.float32(s1), np.float32(s2), np.float32(1.0), np.float32(np.nan)
    for i in range(rel.size):
        den = np.float32(np.float32(f1 * rel[i]) + f2)
        out[i] = np.float32(one / den) if (math.isfinite(den) and den > 0) else nan
