"""The project's one grid shortest-path search: 8-connected Dijkstra / A* on a per-cell cost grid.

Cells are ``(i, j)`` = (column, row) of a ``(ny, nx)`` grid, as the planners index them; a step
is ``resolution_m`` long along an axis and ``sqrt(2) * resolution_m`` on a diagonal. Two cost
models, because the users were built on different ones and their results must not move:

* ``entry``: a step costs its length times the cost of the cell it enters (``move_base``-like:
  the global path of the DWA planner, the SPL shortest path);
* ``mean``: a step costs its length times the mean of its two cells' costs (scikit-image's
  ``MCP_Geometric``; the expert's cost-to-go).

Cells of non-finite cost are never entered (under the mean model a start cell of non-finite cost
is never left either; the entry model ignores the start cell's cost). Costs must be >= 0; A*
(``path_cells``) also needs every cost >= 1, which makes its straight-line heuristic admissible.

It is hand-written numba rather than scikit-image's ``MCP_Geometric`` by measurement
(``benchmarks/bench_grid_search.py``): the library took 5-17x as long as DWA's A* (it has no
heuristic, and sets up per call) and 1.4x on the expert's field, and it has only the mean model.
Its step-cost arithmetic and its heap order (priority, then flat cell index) decide between paths
of equal cost: changing either moves DWA's paths, and so BARN's rows.
"""

from __future__ import annotations

import heapq
import math

import numba
import numpy as np

_SQRT2 = math.sqrt(2.0)


@numba.njit(cache=True)
def _search(cost, g0, goal, target_i, target_j, resolution_m, mean_cost, heuristic):
    """Dijkstra (A* towards ``target`` when ``heuristic``) from the cells of finite ``g0`` (flat
    start costs: one cell at 0 for a single start) until a ``goal`` cell is closed, or over
    everything reachable. Returns the flat cost array (final where closed), the flat parent of
    each cell (-1: none) and the goal cell reached (-1: none)."""
    ny, nx = cost.shape
    flat = cost.ravel()
    g = g0.copy()
    parent = np.full(ny * nx, -1, dtype=np.int64)
    closed = np.zeros(ny * nx, dtype=np.bool_)
    diagonal_m = resolution_m * _SQRT2
    to_weight = 0.5 if mean_cost else 1.0
    heap = [(g[s], s) for s in np.flatnonzero(np.isfinite(g))]
    heapq.heapify(heap)
    while len(heap) > 0:
        _, u = heapq.heappop(heap)
        if closed[u]:
            continue
        closed[u] = True
        ui = u % nx
        uj = u // nx
        if goal[uj, ui]:
            return g, parent, u
        # A step costs step_m * (from_cost + to_weight * cost of the entered cell), branch-free;
        # halving is exact, so the mean model's sum equals 0.5 * (cost_u + cost_v) to the bit.
        gu = g[u]
        from_cost = 0.5 * flat[u] if mean_cost else 0.0
        for dj in range(-1, 2):
            vj = uj + dj
            if vj < 0 or vj >= ny:
                continue
            for di in range(-1, 2):
                vi = ui + di
                if (di == 0 and dj == 0) or vi < 0 or vi >= nx:
                    continue
                v = vj * nx + vi
                if closed[v]:
                    continue
                step_m = diagonal_m if di != 0 and dj != 0 else resolution_m
                nd = gu + step_m * (from_cost + to_weight * flat[v])
                if nd < g[v]:          # false for an infinite (or NaN) cost: the cell is a wall
                    g[v] = nd
                    parent[v] = u
                    h = resolution_m * math.sqrt((vi - target_i) ** 2 + (vj - target_j) ** 2) if heuristic else 0.0
                    heapq.heappush(heap, (nd + h, v))
    return g, parent, -1


@numba.njit(cache=True)
def _trace(parent, end, nx):
    """(k, 2) cells (i, j) from the search's start to ``end`` along the parents."""
    n = 0
    u = end
    while u != -1:
        n += 1
        u = parent[u]
    out = np.zeros((n, 2), dtype=np.int64)
    u = end
    for k in range(n - 1, -1, -1):
        out[k, 0] = u % nx
        out[k, 1] = u // nx
        u = parent[u]
    return out


def _check_cell(shape: tuple[int, int], ij) -> None:
    # The kernel does not check bounds: a cell off the grid would read outside it.
    if not (0 <= ij[0] < shape[1] and 0 <= ij[1] < shape[0]):
        raise ValueError(f"cell {tuple(ij)} is off the {shape[1]} x {shape[0]} grid")


def _run(cost: np.ndarray, start_ij, goal: np.ndarray, target_ij, resolution_m: float, mean_cost: bool,
         heuristic: bool):
    _check_cell(cost.shape, start_ij)
    if goal.shape != cost.shape:
        raise ValueError(f"goal mask {goal.shape} and cost grid {cost.shape} differ in shape")
    g0 = np.full(cost.size, np.inf)
    g0[int(start_ij[1]) * cost.shape[1] + int(start_ij[0])] = 0.0
    return _seeded(cost, g0, goal, target_ij, resolution_m, mean_cost, heuristic)


def _seeded(cost: np.ndarray, g0: np.ndarray, goal: np.ndarray, target_ij, resolution_m: float, mean_cost: bool,
            heuristic: bool):
    # One dtype per argument, so numba compiles (and caches) the kernel once.
    cost = np.ascontiguousarray(cost, dtype=np.float64)
    return _search(cost, np.ascontiguousarray(g0, dtype=np.float64).ravel(), np.ascontiguousarray(goal, dtype=np.bool_),
                   int(target_ij[0]), int(target_ij[1]), float(resolution_m), bool(mean_cost), bool(heuristic))


def path_cells(cost: np.ndarray, start_ij, goal_ij, resolution_m: float = 1.0) -> np.ndarray | None:
    """Cheapest path under the entry model by A* (every cost >= 1): (k, 2) cells (i, j) from
    start to goal, both included; None if the goal cannot be reached."""
    _check_cell(cost.shape, goal_ij)
    goal = np.zeros(cost.shape, dtype=np.bool_)
    goal[goal_ij[1], goal_ij[0]] = True
    _, parent, end = _run(cost, start_ij, goal, goal_ij, resolution_m, False, True)
    return None if end < 0 else _trace(parent, end, cost.shape[1])


def distance_to_region(cost: np.ndarray, start_ij, goal: np.ndarray, resolution_m: float = 1.0) -> float:
    """Cost under the entry model of the cheapest path from ``start_ij`` to any cell of the
    ``goal`` mask (ny, nx); inf if none can be reached. The search stops at the first goal cell."""
    g, _, end = _run(cost, start_ij, goal, start_ij, resolution_m, False, False)
    return math.inf if end < 0 else float(g[end])


def distance_from(cost: np.ndarray, start_cost: np.ndarray, resolution_m: float = 1.0) -> np.ndarray:
    """(ny, nx) cost under the entry model of the cheapest path to every cell from any cell of
    finite ``start_cost`` (ny, nx), that cell's own cost added (inf where unreachable): the leg
    after a region reached at those costs (an errand's shortest path through its targets)."""
    if start_cost.shape != cost.shape:
        raise ValueError(f"start costs {start_cost.shape} and cost grid {cost.shape} differ in shape")
    g, _, _ = _seeded(cost, start_cost, np.zeros(cost.shape, dtype=np.bool_), (0, 0), resolution_m, False, False)
    return g.reshape(cost.shape)


def cost_to_go(cost: np.ndarray, source_ij, resolution_m: float = 1.0) -> np.ndarray:
    """(ny, nx) cost under the mean model of the cheapest path between ``source_ij`` and every cell
    (the model is symmetric, so it is also the cost to go to the source); inf where unreachable."""
    g, _, _ = _run(cost, source_ij, np.zeros(cost.shape, dtype=np.bool_), source_ij, resolution_m, True, False)
    return g.reshape(cost.shape)
