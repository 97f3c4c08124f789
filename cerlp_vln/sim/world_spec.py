"""A renderer-neutral description of a planar world of circles and oriented boxes.

The 2D simulator, a MuJoCo 3D renderer and the VLN room generator all read the same
``WorldSpec``: obstacles are vertical extrusions of a circle ``(x, y, r)`` or an oriented box
``(cx, cy, half_x, half_y, yaw)`` in the world frame (REP-103, metres, radians). A wall is a
thin box. Optional per-object heights (m) and class labels are carried along for renderers.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def _as_rows(a: np.ndarray | list, cols: int, what: str) -> np.ndarray:
    arr = np.asarray(a, dtype=np.float64).reshape(-1, cols) if np.size(a) else np.zeros((0, cols))
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} has non-finite entries")
    return arr


@dataclass(frozen=True)
class WorldSpec:
    """Obstacles of one world.

    circles: (n, 3) x, y, radius (m). boxes: (m, 5) cx, cy, half_x, half_y, yaw (m, rad).
    circle_heights / box_heights: (n,) / (m,) heights (m) or None. labels: one per circle then
    one per box, or empty. name: for messages and file names.
    """

    circles: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    boxes: np.ndarray = field(default_factory=lambda: np.zeros((0, 5)))
    circle_heights: np.ndarray | None = None
    box_heights: np.ndarray | None = None
    labels: tuple[str, ...] = ()
    name: str = "world"

    def __post_init__(self) -> None:
        object.__setattr__(self, "circles", _as_rows(self.circles, 3, f"{self.name}: circles"))
        object.__setattr__(self, "boxes", _as_rows(self.boxes, 5, f"{self.name}: boxes"))
        if np.any(self.circles[:, 2] <= 0):
            raise ValueError(f"{self.name}: circle radii must be positive")
        if np.any(self.boxes[:, 2:4] <= 0):
            raise ValueError(f"{self.name}: box half sizes must be positive")
        for attr, n in (("circle_heights", len(self.circles)), ("box_heights", len(self.boxes))):
            h = getattr(self, attr)
            if h is not None:
                h = np.asarray(h, dtype=np.float64).ravel()
                if h.shape != (n,):
                    raise ValueError(f"{self.name}: {attr} must have {n} entries, got {h.shape}")
                object.__setattr__(self, attr, h)
        if self.labels and len(self.labels) != len(self.circles) + len(self.boxes):
            raise ValueError(f"{self.name}: labels must name every circle and box or none")

    @property
    def n_objects(self) -> int:
        return len(self.circles) + len(self.boxes)

    def box_corners(self) -> np.ndarray:
        """(m, 4, 2) world-frame corners of every box, counter-clockwise."""
        cx, cy, hx, hy, yaw = self.boxes.T
        local = np.stack([np.stack([hx, hy], -1), np.stack([-hx, hy], -1),
                          np.stack([-hx, -hy], -1), np.stack([hx, -hy], -1)], axis=1)
        c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
        x = cx[:, None] + c * local[..., 0] - s * local[..., 1]
        y = cy[:, None] + s * local[..., 0] + c * local[..., 1]
        return np.stack([x, y], axis=-1)

    def bounds(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) of all obstacles; a unit square at the origin if empty."""
        lo, hi = [], []
        if len(self.circles):
            lo.append(self.circles[:, :2] - self.circles[:, 2:3])
            hi.append(self.circles[:, :2] + self.circles[:, 2:3])
        if len(self.boxes):
            corners = self.box_corners().reshape(-1, 2)
            lo.append(corners)
            hi.append(corners)
        if not lo:
            return (-0.5, -0.5, 0.5, 0.5)
        mn = np.min(np.concatenate(lo), axis=0)
        mx = np.max(np.concatenate(hi), axis=0)
        return (float(mn[0]), float(mn[1]), float(mx[0]), float(mx[1]))


def wall(x0: float, y0: float, x1: float, y1: float, thickness_m: float = 0.1) -> np.ndarray:
    """(5,) box row of a straight wall from (x0, y0) to (x1, y1)."""
    length = float(np.hypot(x1 - x0, y1 - y0))
    return np.array([(x0 + x1) / 2, (y0 + y1) / 2, length / 2 + thickness_m / 2, thickness_m / 2,
                     np.arctan2(y1 - y0, x1 - x0)])
