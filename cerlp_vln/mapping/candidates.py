"""Candidates: places the value map says the target may be, not yet looked at from close by.

The region scores are coarse (a third of an image): a target seen small and far scores below
the rules' s_turn, and once the space around it is explored no frontier leads back to it. A
candidate is a cluster of occupied cells (surfaces the scan hit) whose value is at least
``min_value`` and which no camera has seen from within ``inspect_m``; its goal is the reachable
cell within ``view_m`` of it that is cheapest to get to. Going there looks at it from close: a
target then scores high and the paper's rules take over, anything else has been inspected.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cerlp_vln.mapping.frontiers import distance_cells
from cerlp_vln.mapping.occupancy import OccupancyGrid


@dataclass(frozen=True)
class CandidateConfig:
    """Values ours."""

    min_value: float = field(default=0.0, metadata={"min": 0.0, "max": 1.0})   # 0 = no candidates
    view_m: float = field(default=0.7, metadata={"min": 0.0, "exclusive_min": True})
    min_size_cells: int = field(default=2, metadata={"min": 1})


@dataclass(frozen=True)
class Candidate:
    goal_xy: np.ndarray       # (2,) world frame: the reachable cell to look from
    path_m: float             # path cost to it
    value: float              # the cluster's best value
    cells: np.ndarray         # (k, 2) cells (i, j) of the cluster


def find_candidates(grid: OccupancyGrid, value: np.ndarray, inspected: np.ndarray, dist: np.ndarray,
                    cfg: CandidateConfig) -> list[Candidate]:
    """Candidate clusters with a reachable view cell, cheapest first (``dist``: path cost from the
    robot to every cell, ``frontiers.reachability``)."""
    from scipy import ndimage
    if cfg.min_value <= 0:
        return []
    mask = grid.occupied() & (value >= cfg.min_value) & ~inspected
    labels, _ = ndimage.label(mask, structure=np.ones((3, 3), dtype=bool))
    out = []
    r = int(np.ceil(cfg.view_m / grid.resolution_m))
    for lab, sl in enumerate(ndimage.find_objects(labels), start=1):
        j0, j1 = max(sl[0].start - r, 0), min(sl[0].stop + r, grid.shape[0])
        i0, i1 = max(sl[1].start - r, 0), min(sl[1].stop + r, grid.shape[1])
        cluster = labels[j0:j1, i0:i1] == lab
        if cluster.sum() < cfg.min_size_cells:
            continue
        near = distance_cells(~cluster) * grid.resolution_m <= cfg.view_m
        d = np.where(near, dist[j0:j1, i0:i1], np.inf)
        k = int(np.argmin(d))
        if not np.isfinite(d.flat[k]):
            continue
        jj, ii = np.nonzero(cluster)
        goal = grid.center_world(np.array([i0 + k % d.shape[1], j0 + k // d.shape[1]]))
        out.append(Candidate(goal, float(d.flat[k]), float(value[j0:j1, i0:i1][cluster].max()),
                             np.stack([ii + i0, jj + j0], axis=1)))
    out.sort(key=lambda c: c.path_m)
    return out
