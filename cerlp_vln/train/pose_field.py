"""The expert's cost-to-go over poses (x, y, yaw) of the real rectangle, not over points.

Why: the point field (``expert.NavGrid.field``) lets a cell through when its clearance exceeds
the body's half-width, but a long body, or one with a clearance margin, may not fit there, or not
turn there. Measured on the held-out BARN-like set (full-hard stage): every expert timeout was
the robot standing still in front of such a gap, at a local minimum of the point field
(``benchmarks/eval_expert.py``). Here the field is over the configuration space of the footprint:

  * states: a ``res_m`` grid of drive-centre positions x ``N_HEADINGS`` yaws; a state is free
    when the rectangle grown by the clearance margin touches nothing (the simulator's exact
    kernel), in the margin band when only the bare rectangle is free (dear: the expert leaves it),
    blocked otherwise;
  * moves: forward and backward along the heading (the 16-direction lattice: (1, 0), (2, 1),
    (1, 1), ...; a knight move also checks the two cells it passes), and turning in place by one
    heading step (the yaw halfway must not be blocked either: a wide body's corners sweep ~0.2 m); a backward metre costs ``REVERSE_FACTOR`` forward ones, a radian of turning
    ``v_max / w_max`` metres (the same time), a step near obstacles up to twice its length;
  * Dijkstra backwards from every heading of the cells within the goal radius.

``pose_value`` reads it at a continuous pose: the least over the 8 surrounding states of their
cost plus the distance to them (blocked states never leak their cost into a free neighbour).
"""

from __future__ import annotations

import heapq
import math

import numba
import numpy as np

from cerlp_vln.sim.world2d.kernels import footprint_collides as _collides

N_HEADINGS = 16
RES_M = 0.1
REVERSE_FACTOR = 2.0
BAND_COST = 1.0e4          # per metre inside the margin band: one 0.1 m step = 1000 m of free travel
BLOCKED = 1.0e7            # the value of a blocked state (finite: arithmetic stays finite)
SOFT_M = 0.3               # beyond the half-width, within this, a step costs up to twice its length
# The field's footprint is grown by the arc checker's margin plus this: a robot between lattice
# poses (0.05 m, 11 deg off at most) still fits where the field's path goes.
SLACK_M = 0.05
REACHABLE_MAX = 400.0      # a start below this reaches the goal without entering the margin band

# Lattice step per heading k (yaw = k * 22.5 deg), in cells (di, dj).
_STEPS = np.array([(1, 0), (2, 1), (1, 1), (1, 2), (0, 1), (-1, 2), (-1, 1), (-2, 1),
                   (-1, 0), (-2, -1), (-1, -1), (-1, -2), (0, -1), (1, -2), (1, -1), (2, -1)], dtype=np.int64)


@numba.njit(cache=True)
def _classify(w, x0, y0, res, nx, ny, lf, lr, hw, margin, esdf, e_x0, e_y0, e_res, circ, box, world_i, world_f,
              cell_start, cell_items):
    """(2K, ny, nx) int8 at yaws k * pi / K: 0 free with the margin, 1 in the margin band, 2 blocked.
    Even k are the lattice's headings; odd k lie halfway between two, to check the sweep of a turn.
    The point distance field prunes: beyond the grown rectangle's circumradius a cell is free at
    every yaw; within the bare inscribed radius it is blocked at every yaw."""
    K2 = 2 * _STEPS.shape[0]
    out = np.zeros((K2, ny, nx), dtype=np.int8)
    r_out = math.sqrt(max(lf, lr) ** 2 + hw ** 2) + margin
    r_in = min(min(lf, lr), hw)
    eny, enx = esdf.shape
    for j in range(ny):
        y = y0 + j * res
        ej = min(max(int((y - e_y0) / e_res + 0.5), 0), eny - 1)
        for i in range(nx):
            x = x0 + i * res
            ei = min(max(int((x - e_x0) / e_res + 0.5), 0), enx - 1)
            d = esdf[ej, ei]
            if d > r_out:
                continue
            if d < r_in:
                for k in range(K2):
                    out[k, j, i] = 2
                continue
            for k in range(K2):
                th = k * 2.0 * math.pi / K2
                if _collides(w, x, y, th, lf + margin, lr + margin, hw + margin, circ, box, world_i, world_f,
                             cell_start, cell_items):
                    if _collides(w, x, y, th, lf, lr, hw, circ, box, world_i, world_f, cell_start, cell_items):
                        out[k, j, i] = 2
                    else:
                        out[k, j, i] = 1
    return out


@numba.njit(cache=True)
def _dijkstra(state, mid, soft, goal_i, goal_j, goal_r_cells, res, rot_cost):
    """Backward Dijkstra over (K, ny, nx) states; mid (K, ny, nx) the yaw halfway to the next heading
    (a turn k <-> k + 1 sweeps it: it must not be blocked); soft (ny, nx) per-cell cost multipliers."""
    K, ny, nx = state.shape
    n = K * ny * nx
    g = np.full(n, BLOCKED, dtype=np.float64)
    closed = np.zeros(n, dtype=np.bool_)
    heap = [(0.0, 0)]
    heap.pop()
    r = int(math.ceil(goal_r_cells))
    for dj in range(-r, r + 1):
        for di in range(-r, r + 1):
            i, j = goal_i + di, goal_j + dj
            if 0 <= i < nx and 0 <= j < ny and di * di + dj * dj <= goal_r_cells * goal_r_cells:
                for k in range(K):
                    if state[k, j, i] < 2:
                        s = (k * ny + j) * nx + i
                        g[s] = 0.0
                        heapq.heappush(heap, (0.0, s))
    while len(heap) > 0:
        gu, u = heapq.heappop(heap)
        if closed[u]:
            continue
        closed[u] = True
        k = u // (ny * nx)
        j = (u // nx) % ny
        i = u % nx
        # Entering u costs its multiplier: the margin band is dear, the open cheap.
        mult = BAND_COST if state[k, j, i] == 1 else soft[j, i]
        di, dj = _STEPS[k, 0], _STEPS[k, 1]
        length = res * math.sqrt(di * di + dj * dj)
        for sign in (-1, 1):
            # sign -1: predecessor behind u, reaching u by driving forward; +1: ahead, by reversing
            pi, pj = i + sign * di, j + sign * dj
            if not (0 <= pi < nx and 0 <= pj < ny) or state[k, pj, pi] == 2:
                continue
            if abs(di) + abs(dj) == 3:       # a knight move passes two cells: both must not be blocked
                sx, sy = i + pi, j + pj          # twice the midpoint: the two cells around it
                if state[k, sy // 2, sx // 2] == 2 or state[k, (sy + 1) // 2, (sx + 1) // 2] == 2:
                    continue
            p = (k * ny + pj) * nx + pi
            if closed[p]:
                continue
            c = gu + length * mult * (1.0 if sign < 0 else REVERSE_FACTOR)
            if c < g[p]:
                g[p] = c
                heapq.heappush(heap, (c, p))
        for dk in (-1, 1):
            kk = (k + dk) % K
            if state[kk, j, i] == 2 or mid[k if dk > 0 else kk, j, i] == 2:
                continue
            p = (kk * ny + j) * nx + i
            if closed[p]:
                continue
            c = gu + rot_cost * (mult if state[k, j, i] == 1 else 1.0)
            if c < g[p]:
                g[p] = c
                heapq.heappush(heap, (c, p))
    return g.reshape((K, ny, nx)).astype(np.float32)


class PoseField:
    """The cost-to-go over poses of one body with one clearance margin to one goal."""

    def __init__(self, grid, sim_args: tuple, world_id: int, goal_xy: np.ndarray, body: np.ndarray,
                 limits: np.ndarray, margin_m: float, goal_radius_m: float = 0.2, res_m: float = RES_M):
        """grid: the world's ``expert.NavGrid`` (bounds and point distance field); sim_args: the
        batched world's packed arrays (``BatchedWorld.packed.args()``); body (3,) [L_front, L_rear,
        W/2]; limits (4,) [v_max, w_max, ...]."""
        self.res_m = res_m
        self.x0, self.y0 = grid.x0, grid.y0
        self.nx = int(math.floor((grid.nx - 1) * grid.res_m / res_m)) + 1
        self.ny = int(math.floor((grid.ny - 1) * grid.res_m / res_m)) + 1
        lf, lr, hw = (float(b) for b in body)
        both = _classify(int(world_id), self.x0, self.y0, res_m, self.nx, self.ny, lf, lr, hw, float(margin_m),
                         grid.esdf, grid.x0, grid.y0, grid.res_m, *sim_args)
        self.state, mid = np.ascontiguousarray(both[0::2]), np.ascontiguousarray(both[1::2])
        e = grid.esdf[:: int(round(res_m / grid.res_m)), :: int(round(res_m / grid.res_m))][: self.ny, : self.nx]
        e = e.astype(np.float64)
        soft = np.where(e < hw + SOFT_M, 1.0 + np.clip(hw + SOFT_M - e, 0.0, SOFT_M) / SOFT_M, 1.0)
        gi, gj = (int(v) for v in np.clip(np.floor((np.asarray(goal_xy) - (self.x0, self.y0)) / res_m + 0.5),
                                          0, [self.nx - 1, self.ny - 1]))
        self.rot_cost_m = float(limits[0] / limits[1]) * 2.0 * math.pi / N_HEADINGS
        self.values = _dijkstra(self.state, mid, np.ascontiguousarray(soft), gi, gj, goal_radius_m / res_m, res_m,
                                self.rot_cost_m)

    @property
    def geo(self) -> np.ndarray:
        """[x0, y0, res, nx, ny, radians-to-metres of turning] for ``pose_value``."""
        return np.array([self.x0, self.y0, self.res_m, self.nx, self.ny, self.rot_cost_m * N_HEADINGS / (2 * math.pi)])

    def value(self, pose: np.ndarray) -> float:
        return float(pose_value(self.values, self.geo, float(pose[0]), float(pose[1]), float(pose[2])))


@numba.njit(cache=True, inline="always")
def pose_value(f, geo, x, y, th):
    """Cost-to-go at a continuous pose: min over the 8 surrounding lattice states of their value
    plus the straight distance and the turn to them; off the grid, the border plus 10x the way out."""
    K, ny, nx = f.shape
    x0, y0, res, m_per_rad = geo[0], geo[1], geo[2], geo[5]
    fx = (x - x0) / res
    fy = (y - y0) / res
    out = 0.0
    if fx < 0.0:
        out -= fx * res
        fx = 0.0
    elif fx > nx - 1.001:
        out += (fx - nx + 1.001) * res
        fx = nx - 1.001
    if fy < 0.0:
        out -= fy * res
        fy = 0.0
    elif fy > ny - 1.001:
        out += (fy - ny + 1.001) * res
        fy = ny - 1.001
    i, j = int(fx), int(fy)
    step = 2.0 * math.pi / K
    ft = (th % (2.0 * math.pi)) / step
    k0 = int(ft) % K
    best = BLOCKED
    for dk in range(2):
        k = (k0 + dk) % K
        dth = abs(ft - (k0 + dk)) * step
        for dj in range(2):
            for di in range(2):
                v = f[k, j + dj, i + di]
                if v >= BLOCKED:
                    continue
                d = res * math.sqrt((fx - i - di) ** 2 + (fy - j - dj) ** 2)
                c = v + d + m_per_rad * dth
                if c < best:
                    best = c
    return best + 10.0 * out
