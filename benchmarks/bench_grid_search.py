"""Grid search: the three hand-written searches ``cerlp_vln.grid_search`` replaced vs the shared one
(and scikit-image's ``MCP_Geometric``, the library it was measured against), same run, interleaved.

Each use on its realistic grid (ratio = old / new; > 1: the shared search is faster):
  * dwa: the A* alone on DWA's cost grid (0.05 m cells over BARN's start/goal box plus 6 m
    margin, 241 x 441) with a whole barn_like world marked as seen; ``path_cells`` vs ``_astar``;
  * expert: the expert's whole cost-to-go field in a clutter world (226 x 226); ``NavGrid.field``
    vs ``_cost_to_go`` (the per-cell costs are numpy now, about 0.3 ms of it);
  * spl: ``shortest_to_target`` whole (masks, then the search) in room 0, chair, 0.1 m cells;
    the shared search vs the old pure-Python loop of ``shortest_path_m``, swapped in.
The library column is ``MCP_Geometric`` set up per call, ``find_costs`` with ``ends`` and
``find_all_ends=False`` where one goal or a region ends the search (DWA: plus ``traceback``).

Measured 2026-12-15 (2 cores shared with other jobs, load about 3; numba 0.68.1, scikit-image
0.26.0; ``--repeats 40``), median ms:
    use       grid        old     new   ratio   skimage
    dwa       241 x 441   1.67    1.72  0.97x    8.22
    expert    226 x 226  10.06   10.35  0.97x   14.02
    spl        79 x 64    7.89    1.43  5.51x    3.12
Across runs at that load dwa was 0.92-1.01x and expert 0.86-0.98x (the search alone within ~2%
of before; the numpy cell costs add ~3%); on 46 grids DWA built in 6 real BARN trials the A* took
0.43 ms both before and after (0.99x; scikit-image 7.5 ms). The library is 5-17x slower than the
A* (no heuristic, set-up per call) and 1.4x slower on the expert's field, and has only the mean
cost model, so the one search is the hand-written numba one.

Usage: python benchmarks/bench_grid_search.py [--repeats 20]
"""

from __future__ import annotations

import argparse
import heapq
import math
from contextlib import contextmanager

import numba
import numpy as np


from cerlp_vln import grid_search
from cerlp_vln.evaluation.vln import shortest_to_target
from cerlp_vln.planning.global_path import GlobalPathCfg, Costmap
from cerlp_vln.sim import barn, shortest_path
from cerlp_vln.sim.rooms import generate_room
from cerlp_vln.sim.world2d import procedural
from cerlp_vln.timing import interleaved_median_s
from cerlp_vln.train import expert


# --- REFERENCE ONLY: the three searches as they were before grid_search (commit 12ef230) --------
@numba.njit(cache=True)
def old_astar(cost, start, goal):
    """planning/global_path.py ``_astar``: 8-connected A* over per-cell entry costs (>= 1)."""
    ny, nx = cost.shape
    g = np.full(ny * nx, np.inf)
    parent = np.full(ny * nx, -1, dtype=np.int64)
    closed = np.zeros(ny * nx, dtype=np.bool_)
    s = start[1] * nx + start[0]
    t = goal[1] * nx + goal[0]
    g[s] = 0.0
    heap = [(0.0, s)]
    while len(heap) > 0:
        _, u = heapq.heappop(heap)
        if closed[u]:
            continue
        closed[u] = True
        if u == t:
            break
        ui = u % nx
        uj = u // nx
        for dj in range(-1, 2):
            for di in range(-1, 2):
                if di == 0 and dj == 0:
                    continue
                vi = ui + di
                vj = uj + dj
                if vi < 0 or vi >= nx or vj < 0 or vj >= ny:
                    continue
                v = vj * nx + vi
                if closed[v]:
                    continue
                step = 1.4142135623730951 if di != 0 and dj != 0 else 1.0
                nd = g[u] + step * cost[vj, vi]
                if nd < g[v]:
                    g[v] = nd
                    parent[v] = u
                    h = math.sqrt((vi - goal[0]) ** 2 + (vj - goal[1]) ** 2)
                    heapq.heappush(heap, (nd + h, v))
    if not closed[t]:
        return np.zeros((0, 2), dtype=np.int64)
    n = 0
    u = t
    while u != -1:
        n += 1
        u = parent[u]
    out = np.zeros((n, 2), dtype=np.int64)
    u = t
    for k in range(n - 1, -1, -1):
        out[k, 0] = u % nx
        out[k, 1] = u // nx
        u = parent[u]
    return out


@numba.njit(cache=True)
def old_cost_to_go(esdf, gi, gj, hw, soft, res):
    """train/expert.py ``_cost_to_go``: Dijkstra from the goal, step = length * mean cell cost."""
    ny, nx = esdf.shape
    w = np.empty((ny, nx), dtype=np.float64)
    for j in range(ny):
        for i in range(nx):
            e = esdf[j, i]
            if e < hw:
                w[j, i] = expert.LETHAL_COST
            elif e < hw + soft:
                w[j, i] = 1.0 + (hw + soft - e) / soft
            else:
                w[j, i] = 1.0
    cost = np.full(ny * nx, np.inf)
    done = np.zeros(ny * nx, dtype=np.bool_)
    s = gj * nx + gi
    cost[s] = 0.0
    heap = [(0.0, s)]
    sq2 = math.sqrt(2.0)
    while len(heap) > 0:
        c, u = heapq.heappop(heap)
        if done[u]:
            continue
        done[u] = True
        ui, uj = u % nx, u // nx
        for dj in (-1, 0, 1):
            vj = uj + dj
            if vj < 0 or vj >= ny:
                continue
            for di in (-1, 0, 1):
                vi = ui + di
                if (di == 0 and dj == 0) or vi < 0 or vi >= nx:
                    continue
                v = vj * nx + vi
                if done[v]:
                    continue
                step = res * (sq2 if di != 0 and dj != 0 else 1.0) * 0.5 * (w[uj, ui] + w[vj, vi])
                nc = c + step
                if nc < cost[v]:
                    cost[v] = nc
                    heapq.heappush(heap, (nc, v))
    return cost.reshape(ny, nx).astype(np.float32)


def old_spl_dijkstra(free, goal, j0, i0, resolution_m):
    """sim/shortest_path.py ``shortest_path_m``'s search: pure-Python Dijkstra to a goal region."""
    ny, nx = free.shape
    dist = np.full(free.shape, np.inf)
    dist[j0, i0] = 0.0
    heap = [(0.0, j0, i0)]
    steps = [(dj, di, math.hypot(dj, di) * resolution_m) for dj in (-1, 0, 1) for di in (-1, 0, 1) if dj or di]
    while heap:
        d, j, i = heapq.heappop(heap)
        if d > dist[j, i]:
            continue
        if goal[j, i]:
            return d
        for dj, di, w in steps:
            jj, ii = j + dj, i + di
            if 0 <= jj < ny and 0 <= ii < nx and free[jj, ii] and d + w < dist[jj, ii]:
                dist[jj, ii] = d + w
                heapq.heappush(heap, (d + w, jj, ii))
    return math.inf
# --- end of reference ----------------------------------------------------------------------------


def median_ms(fns: list, repeats: int) -> list[float]:
    return [1e3 * t for t in interleaved_median_s(fns, repeats)]


@contextmanager
def swapped(module, name: str, fn):
    """``module.name`` is ``fn`` inside the block (to time a use with another search in it)."""
    kept = getattr(module, name)
    setattr(module, name, fn)
    try:
        yield
    finally:
        setattr(module, name, kept)


def mcp_costs(cost: np.ndarray, start_ij, ends_ij=None):
    """scikit-image's MCP_Geometric on the same grid (it indexes cells (row, column))."""
    from skimage.graph import MCP_Geometric

    m = MCP_Geometric(cost)
    ends = None if ends_ij is None else [(j, i) for i, j in ends_ij]
    costs, _ = m.find_costs([(start_ij[1], start_ij[0])], ends, find_all_ends=False)
    return m, costs


def dwa_case():
    """The search alone on DWA's grid between BARN's start and goal with a whole barn_like world
    seen (0.05 m cells); the library's run includes its traceback of the path."""
    start, goal = np.array(barn.START_POSE[:2]), np.array(barn.GOAL_XY)
    grid = Costmap(GlobalPathCfg(), start, goal, inscribed_m=0.25)     # Jackal: 0.5 m wide
    grid.update(procedural.barn_like(3, 0.7).circles[:, :2])
    cost, s, g = grid.cost_grid(), grid.cell(start), grid.cell(goal)
    assert np.array_equal(old_astar(cost, s, g), grid_search.path_cells(cost, s, g))
    return (cost.shape, lambda: old_astar(cost, s, g), lambda: grid_search.path_cells(cost, s, g),
            lambda: mcp_costs(cost, s, [g])[0].traceback((g[1], g[0])))


def expert_case():
    """The expert's whole field for a 0.3 m half-width body in a clutter world (as ``SimVecEnv``)."""
    ep = procedural.clutter(7, 0.7)
    nav = expert.NavGrid(ep.world, np.stack([ep.start[:2], ep.goal, ep.goal + 2.0, ep.goal - 2.0]))
    gi, gj = nav.cell(ep.goal)
    assert np.array_equal(old_cost_to_go(nav.esdf, gi, gj, 0.3, 0.3, nav.res_m), nav.field(ep.goal, 0.3))

    def library():
        with swapped(expert.grid_search, "cost_to_go", lambda c, ij, res_m: mcp_costs(c * res_m, ij)[1]):
            return nav.field(ep.goal, 0.3)
    return (nav.esdf.shape, lambda: old_cost_to_go(nav.esdf, gi, gj, 0.3, 0.3, nav.res_m),
            lambda: nav.field(ep.goal, 0.3), library)


def spl_case():
    """``shortest_to_target`` whole (free and goal masks, then the search) in room 0 to within
    1 m of its chair (5.9 m, the longest of rooms 0-35), DMR1 (0.4 m wide), 0.1 m cells."""
    room = generate_room(0, target_class="chair")

    def old_search(cost, start_ij, goal, resolution_m):
        return old_spl_dijkstra(np.isfinite(cost), goal, start_ij[1], start_ij[0], resolution_m)

    def library_search(cost, start_ij, goal, resolution_m):
        cost = cost * resolution_m
        cost[start_ij[1], start_ij[0]] = resolution_m      # MCP charges half the start cell's cost
        return float(mcp_costs(cost, start_ij, [(i, j) for j, i in zip(*np.nonzero(goal))])[1][goal].min())

    def run(search):
        with swapped(shortest_path, "distance_to_region", search):
            return shortest_to_target(room, "chair", 0.4, 1.0)
    seen = {}

    def probe(cost, *args):                             # the check below also reads the grid's size
        seen["shape"] = cost.shape
        return grid_search.distance_to_region(cost, *args)
    assert run(old_search) == run(probe)
    return (seen["shape"], lambda: run(old_search), lambda: run(grid_search.distance_to_region),
            lambda: run(library_search))


def main(repeats: int) -> None:
    try:
        import skimage
        lib = f"scikit-image {skimage.__version__}"
    except ImportError:
        lib = None
    print(f"grid search, median of {repeats} (ms); ratio = old / new; numba {numba.__version__}, {lib or 'no scikit-image'}")
    print(f"{'use':8} {'grid':>10} {'old':>8} {'new':>8} {'ratio':>7} {'skimage':>8}")
    for name, case in (("dwa", dwa_case), ("expert", expert_case), ("spl", spl_case)):
        shape, old, new, library = case()
        t_old, t_new, *t_lib = median_ms([old, new, library] if lib else [old, new], repeats)
        shown = f"{t_lib[0]:8.2f}" if lib else f"{'-':>8}"
        print(f"{name:8} {shape[1]:>4} x {shape[0]:<4} {t_old:8.2f} {t_new:8.2f} {t_old / t_new:6.2f}x {shown}")

if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=20)
    main(ap.parse_args().repeats)
