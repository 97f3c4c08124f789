"""A small picture of the episode maps for the recorder: images seen from above (x right, y up),
the frontiers and the chosen goal, in the world frame and in the images' pixels."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cerlp_vln.mapping.occupancy import OccupancyGrid


@dataclass(frozen=True)
class MapView:
    """occupancy: (h, w) uint8, 0 occupied, 128 unknown, 255 free; value: (h, w) uint8, the value
    map x 255 (0 where never scored). Pixel (u, v) holds world (origin_x + (u + 0.5) cell_m,
    origin_y + (h - v - 0.5) cell_m): row 0 is the largest y (north up)."""

    occupancy: np.ndarray
    value: np.ndarray
    origin_xy: np.ndarray
    cell_m: float
    frontiers_xy: np.ndarray        # (k, 2) world: each reachable frontier's goal cell
    goal_xy: np.ndarray | None      # the chosen frontier (None: the decision was not a frontier)
    path_world: np.ndarray | None   # (m, 2) the A* path to it

    def to_pixels(self, xy: np.ndarray) -> np.ndarray:
        """(..., 2) world points -> (u, v) pixel coordinates of the images."""
        p = (np.asarray(xy, dtype=float) - self.origin_xy) / self.cell_m - 0.5
        return np.stack([p[..., 0], self.occupancy.shape[0] - 1 - p[..., 1]], axis=-1)


def map_view(grid: OccupancyGrid, value: np.ndarray, frontiers_xy: np.ndarray, goal_xy: np.ndarray | None,
             path_world: np.ndarray | None, downsample: int = 2) -> MapView:
    """The maps ``downsample`` x coarser (the worst cell of each block: occupied over unknown over free)."""
    k = max(1, int(downsample))
    ny, nx = (grid.shape[0] // k) * k, (grid.shape[1] // k) * k
    occ = np.full(grid.shape, 255, dtype=np.uint8)
    occ[grid.unknown()] = 128
    occ[grid.occupied()] = 0
    occ = occ[:ny, :nx].reshape(ny // k, k, nx // k, k).min(axis=(1, 3))
    val = np.clip(value[:ny, :nx], 0.0, 1.0).reshape(ny // k, k, nx // k, k).max(axis=(1, 3))
    return MapView(occ[::-1].copy(), (255 * val[::-1]).astype(np.uint8), grid.origin.copy(), grid.resolution_m * k,
                   np.asarray(frontiers_xy, dtype=float).reshape(-1, 2),
                   None if goal_xy is None else np.asarray(goal_xy, dtype=float), path_world)
