"""Procedural worlds for training and testing, every one from a seed.

Kinds: ``clutter`` (random cylinders and boxes), ``corridor`` (walls with doorways), ``gaps``
(a wall with narrow gaps sized from the body), ``barn_like`` (BARN's recipe: a 30x30 cellular
automaton field of 0.075 m cylinders behind a walled corridor, kept only if a 0.75 m square
robot can cross it). ``difficulty`` in [0, 1] is the curriculum knob: denser clutter, narrower
gaps and doorways, more smoothing-free noise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cerlp_vln.embodiment import Body
from cerlp_vln.sim.world_spec import WorldSpec, wall

KINDS = ("clutter", "corridor", "gaps", "barn_like")


@dataclass(frozen=True)
class Episode:
    """A world with a start pose (x, y, yaw) and a goal (x, y), world frame."""

    world: WorldSpec
    start: np.ndarray
    goal: np.ndarray


def _ring_walls(x0: float, y0: float, x1: float, y1: float, t: float = 0.1) -> list[np.ndarray]:
    return [wall(x0, y0, x1, y0, t), wall(x1, y0, x1, y1, t), wall(x1, y1, x0, y1, t), wall(x0, y1, x0, y0, t)]


def clutter(seed: int, difficulty: float = 0.5, size_m: float = 8.0, clear_m: float = 0.8) -> Episode:
    """Random cylinders and boxes in a walled square; start and goal at opposite corners, kept clear."""
    rng = np.random.default_rng(seed)
    n = int(10 + 50 * difficulty)
    start = np.array([0.8, 0.8, np.pi / 4])
    goal = np.array([size_m - 0.8, size_m - 0.8])
    pts = rng.uniform(0.3, size_m - 0.3, (3 * n, 2))
    keep = (np.hypot(*(pts - start[:2]).T) > clear_m) & (np.hypot(*(pts - goal).T) > clear_m)
    pts = pts[keep][:n]
    is_box = rng.random(len(pts)) < 0.3
    circles = np.c_[pts[~is_box], rng.uniform(0.08, 0.35, (~is_box).sum())]
    nb = int(is_box.sum())
    boxes = np.c_[pts[is_box], rng.uniform(0.08, 0.4, (nb, 2)), rng.uniform(-np.pi, np.pi, nb)]
    boxes = np.concatenate([boxes.reshape(-1, 5), *[w[None] for w in _ring_walls(0, 0, size_m, size_m)]])
    return Episode(WorldSpec(circles, boxes, name=f"clutter_{seed}"), start, goal)


def corridor(seed: int, difficulty: float = 0.5, body: Body | None = None) -> Episode:
    """A corridor crossed by walls, each with one doorway at a random place."""
    rng = np.random.default_rng(seed)
    body = body or Body(0.21, 0.21, 0.5, 0.4)
    width = 3.0
    length = 12.0
    door = body.width + 0.1 + (1.0 - difficulty) * 0.8      # doorway width (m)
    boxes = _ring_walls(0, 0, width, length)
    for y in np.arange(2.5, length - 1.5, 2.0):
        c = rng.uniform(door / 2 + 0.1, width - door / 2 - 0.1)
        boxes += [wall(0, y, c - door / 2, y), wall(c + door / 2, y, width, y)]
    return Episode(WorldSpec(boxes=np.array(boxes), name=f"corridor_{seed}"),
                   np.array([width / 2, 0.8, np.pi / 2]), np.array([width / 2, length - 0.8]))


def gaps(seed: int, difficulty: float = 0.5, body: Body | None = None) -> Episode:
    """A wall of cylinders with gaps from body width + 0.25 m (easy) down to + 0.04 m (hard)."""
    rng = np.random.default_rng(seed)
    body = body or Body(0.21, 0.21, 0.5, 0.4)
    gap = body.width + 0.04 + (1.0 - difficulty) * 0.21
    r = 0.1
    xs = []
    x = -3.0
    while x < 3.0:
        xs.append(x)
        x += 2 * r + (gap if rng.random() < 0.25 else 0.02)
    circles = np.c_[xs, np.full(len(xs), 3.0), np.full(len(xs), r)]
    boxes = np.array(_ring_walls(-3.2, 0.0, 3.2, 6.0))
    return Episode(WorldSpec(circles, boxes, name=f"gaps_{seed}"),
                   np.array([rng.uniform(-2, 2), 1.0, np.pi / 2]), np.array([rng.uniform(-2, 2), 5.0]))


def _smooth(grid: np.ndarray, iters: int) -> np.ndarray:
    for _ in range(iters):
        p = np.pad(grid, 1)
        nb = sum(p[1 + dr:p.shape[0] - 1 + dr, 1 + dc:p.shape[1] - 1 + dc]
                 for dr in (-1, 0, 1) for dc in (-1, 0, 1) if dr or dc)
        grid = np.where(nb >= 5, 1, np.where(nb <= 2, 0, grid))
    return grid


def _crossable(grid: np.ndarray, dilate: int = 2) -> bool:
    """Can a square of (2 dilate + 1) cells cross from column 0 to 29 (BARN's C-space test)?"""
    occ = grid.astype(bool)
    cs = occ.copy()
    for dr in range(-dilate, dilate + 1):
        for dc in range(-dilate, dilate + 1):
            cs |= np.roll(np.roll(occ, dr, 0), dc, 1)
    free = ~cs
    frontier = [(r, 0) for r in range(grid.shape[0]) if free[r, 0]]
    seen = set(frontier)
    while frontier:
        r, c = frontier.pop()
        if c == grid.shape[1] - 1:
            return True
        for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            q = (r + dr, c + dc)
            if 0 <= q[0] < grid.shape[0] and 0 <= q[1] < grid.shape[1] and free[q] and q not in seen:
                seen.add(q)
                frontier.append(q)
    return False


def barn_like(seed: int, difficulty: float = 0.5) -> WorldSpec:
    """A BARN-style world (same frame, start and goal as BARN; never one of BARN's worlds)."""
    rng = np.random.default_rng(seed)
    for _ in range(100):
        fill = 0.10 + 0.25 * difficulty
        grid = _smooth((rng.random((30, 30)) < fill).astype(int), int(rng.integers(1, 4)))
        grid[0, :] = grid[29, :] = 1
        if _crossable(grid):
            break
    r, c = np.nonzero(grid)
    circles = [np.c_[-4.425 + 0.15 * r, 5.175 + 0.15 * c]]
    ys = np.arange(0.075, 5.175, 0.15)
    circles += [np.c_[np.full(len(ys), -4.425), ys], np.c_[np.full(len(ys), -0.075), ys]]
    xs = np.arange(-4.275, -0.075, 0.15)
    circles.append(np.c_[xs, np.full(len(xs), 0.075)])
    xy = np.concatenate(circles)
    return WorldSpec(np.c_[xy, np.full(len(xy), 0.075)], name=f"barn_like_{seed}")


def episode(kind: str, seed: int, difficulty: float = 0.5, body: Body | None = None) -> Episode:
    """A seeded episode of one kind (``KINDS``)."""
    if kind == "clutter":
        return clutter(seed, difficulty)
    if kind == "corridor":
        return corridor(seed, difficulty, body)
    if kind == "gaps":
        return gaps(seed, difficulty, body)
    if kind == "barn_like":
        return Episode(barn_like(seed, difficulty), np.array([-2.25, 3.0, 1.57]), np.array([-2.25, 13.0]))
    raise ValueError(f"unknown world kind {kind!r} (known: {', '.join(KINDS)})")
