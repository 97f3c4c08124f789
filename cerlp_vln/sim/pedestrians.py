"""People who walk: circles on waypoint paths, as a pure function of the episode's time.

A ``Pedestrian`` stands at its first waypoint until ``start_s`` (behind a table, in a doorway),
then walks its polyline at ``speed_mps``: once (and stands at the end) or back and forth. Where it
is at time t is ``positions`` (a numba kernel over envs and people). The 2D world steps it for
collisions and scans, and the MuJoCo scene poses the cameras' people from the 2D world's, so the two
agree at every tick. A person who ``yields`` waits while its next step would bring it within
``YIELD_GAP_M`` of the robot (the 2D world adds the wait to its clock); after ``PATIENCE_S`` of
waiting it gives way, walking back the way it came for ``BACK_OFF_S``, then walks on, as people in a
corridor do. A blind one walks on.

The generators draw seeded people that walk around the furniture (A* on a clearance grid):
``random_walkers`` anywhere free (DynaBARN-style moving obstacles, training), and the paper's
"pedestrians who suddenly appear" scenarios around a robot's start: ``crossing`` in front,
``oncoming`` towards it, ``emerging`` from where the robot cannot see it (behind a wall or a
shelf, or from beside it).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Sequence

import numba
import numpy as np

from cerlp_vln.grid_search import path_cells
from cerlp_vln.sim.shortest_path import clearance_m
from cerlp_vln.sim.world_spec import WorldSpec
from cerlp_vln.sim.yielding import BACK_OFF_S, PATIENCE_S, check_behaviour

PERSON_RADIUS_M = 0.27      # a person seen from above, shoulders included (~0.25-0.3 m)
PERSON_HEIGHT_M = 1.7
N_PARAMS = 5               # Crowd.params columns
SCENARIOS = ("crossing", "oncoming", "emerging")


@dataclass(frozen=True)
class Pedestrian:
    """One person. waypoints: (K, 2) world frame (m), K >= 1 (one: stands there)."""

    waypoints: np.ndarray
    speed_mps: float = 1.0
    radius_m: float = PERSON_RADIUS_M
    start_s: float = 0.0          # stands at waypoints[0] until then
    back_and_forth: bool = False  # False: walks the path once, then stands at its end
    height_m: float = PERSON_HEIGHT_M
    name: str = "person"
    # True: waits while its next step would bring it within YIELD_GAP_M of a robot, gives way after
    # PATIENCE_S (as people do); False: walks its path whatever is in the way (DynaBARN's moving obstacles).
    yields: bool = False

    def __post_init__(self) -> None:
        w = np.asarray(self.waypoints, dtype=np.float64).reshape(-1, 2)
        if len(w) == 0 or not np.all(np.isfinite(w)):
            raise ValueError(f"{self.name}: waypoints must be a non-empty (K, 2) array of finite metres")
        for what, v, lo in (("speed_mps", self.speed_mps, 0.0), ("radius_m", self.radius_m, 1e-3),
                            ("start_s", self.start_s, 0.0), ("height_m", self.height_m, 1e-3)):
            if not (math.isfinite(v) and v >= lo):
                raise ValueError(f"{self.name}: {what} must be >= {lo}, got {v}")
        object.__setattr__(self, "waypoints", w)

    @property
    def path_length_m(self) -> float:
        return float(np.hypot(*np.diff(self.waypoints, axis=0).T).sum()) if len(self.waypoints) > 1 else 0.0


@dataclass(frozen=True)
class Crowd:
    """The people of one episode, packed for ``positions``: padded to the longest path."""

    people: tuple[Pedestrian, ...] = ()
    waypoints: np.ndarray = field(init=False, repr=False)   # (P, K, 2), the last waypoint repeated
    arc_m: np.ndarray = field(init=False, repr=False)       # (P, K) arc length at each waypoint
    params: np.ndarray = field(init=False, repr=False)      # (P, 5) speed, start_s, back_and_forth, radius, yields

    def __post_init__(self) -> None:
        people = tuple(self.people)
        object.__setattr__(self, "people", people)
        k = max((len(p.waypoints) for p in people), default=1)
        wp = np.zeros((len(people), k, 2))
        for i, p in enumerate(people):
            wp[i, : len(p.waypoints)] = p.waypoints
            wp[i, len(p.waypoints):] = p.waypoints[-1]
        seg = np.hypot(*np.moveaxis(np.diff(wp, axis=1), -1, 0)) if k > 1 else np.zeros((len(people), 0))
        object.__setattr__(self, "waypoints", wp)
        object.__setattr__(self, "arc_m", np.concatenate([np.zeros((len(people), 1)), np.cumsum(seg, axis=1)], 1))
        object.__setattr__(self, "params", np.array([[p.speed_mps, p.start_s, float(p.back_and_forth), p.radius_m,
                                                       float(p.yields)] for p in people]).reshape(-1, N_PARAMS))

    def __len__(self) -> int:
        return len(self.people)

    def with_behaviour(self, behaviour: str) -> Crowd:
        """The same people, all ``blind`` or all ``yielding`` (``BEHAVIOURS``)."""
        check_behaviour(behaviour, "pedestrian behaviour")
        return Crowd(tuple(dataclasses.replace(p, yields=behaviour == "yielding") for p in self.people))

    def positions(self, t_s: float) -> np.ndarray:
        """(P, 2) where each person is at time ``t_s`` (s since the episode began)."""
        return positions(self.waypoints[None], self.arc_m[None], self.params[None], np.array([t_s]))[0]

    def circles(self, t_s: float) -> np.ndarray:
        """(P, 3) x, y, radius at ``t_s``: what the 2D world collides with and scans."""
        return np.concatenate([self.positions(t_s), self.params[:, 3:4]], axis=1)


@numba.njit(cache=True)
def people_positions(waypoints, arc_m, params, t_s, lag_s, out):
    """``out`` (n, P, 3): x, y, radius of the people of ``n`` envs at the envs' times ``t_s`` (n,).

    waypoints (n, P, K, 2), arc_m (n, P, K) and params (n, P, >= 4: speed, start_s, back_and_forth,
    radius) as ``sim.pedestrians.Crowd`` packs them; lag_s (n, P): time each person has waited for a
    robot so far (0 for people who never yield). ``world2d.reference.positions_reference`` is the oracle.
    """
    n, n_people, k = arc_m.shape
    for e in range(n):
        for p in range(n_people):
            speed = params[e, p, 0]
            total = arc_m[e, p, k - 1]
            s = speed * max(t_s[e] - lag_s[e, p] - params[e, p, 1], 0.0)
            if params[e, p, 2] > 0.5 and total > 0.0:
                s = total - abs(s % (2.0 * total) - total)      # back and forth: a triangle wave
            else:
                s = min(s, total)
            x = waypoints[e, p, 0, 0]
            y = waypoints[e, p, 0, 1]
            if k > 1:
                lo, hi = 0, k           # lo: how many waypoints lie at or before s (arc is sorted)
                while lo < hi:
                    mid = (lo + hi) // 2
                    if arc_m[e, p, mid] <= s:
                        lo = mid + 1
                    else:
                        hi = mid
                i = min(max(lo - 1, 0), k - 2)
                a0 = arc_m[e, p, i]
                a1 = arc_m[e, p, i + 1]
                f = (s - a0) / (a1 - a0) if a1 > a0 else 0.0
                x = waypoints[e, p, i, 0] + f * (waypoints[e, p, i + 1, 0] - waypoints[e, p, i, 0])
                y = waypoints[e, p, i, 1] + f * (waypoints[e, p, i + 1, 1] - waypoints[e, p, i, 1])
            out[e, p, 0] = x
            out[e, p, 1] = y
            out[e, p, 2] = params[e, p, 3]



def positions(waypoints: np.ndarray, arc_m: np.ndarray, params: np.ndarray, t_s: np.ndarray,
              lag_s: np.ndarray | None = None) -> np.ndarray:
    """(n, P, 2) positions of the people of ``n`` episodes at their own times ``t_s`` (n,).

    waypoints (n, P, K, 2), arc_m (n, P, K), params (n, P, N_PARAMS) as packed by ``Crowd``;
    lag_s (n, P): how long each has waited for a robot (default none). The numba kernel
    ``people_positions``; ``world2d.reference.positions_reference`` is its oracle.
    """
    return _circles(waypoints, arc_m, params, t_s, lag_s)[..., :2]


def _circles(waypoints, arc_m, params, t_s, lag_s=None) -> np.ndarray:
    n, n_people = arc_m.shape[:2]
    out = np.empty((n, n_people, 3))
    lag = np.zeros((n, n_people)) if lag_s is None else np.ascontiguousarray(lag_s, dtype=np.float64)
    people_positions(np.ascontiguousarray(waypoints, dtype=np.float64), np.ascontiguousarray(arc_m, dtype=np.float64),
                             np.ascontiguousarray(params, dtype=np.float64),
                             np.ascontiguousarray(np.broadcast_to(np.asarray(t_s, dtype=np.float64), (n,))), lag, out)
    return out


class CrowdBatch:
    """The crowds of ``n`` envs of a batched world, padded to the largest (people and waypoints)."""

    def __init__(self, n_envs: int):
        self.n = int(n_envs)
        self.waypoints = np.zeros((self.n, 0, 1, 2))
        self.arc_m = np.zeros((self.n, 0, 1))
        self.params = np.zeros((self.n, 0, N_PARAMS))
        self.lag_s = np.zeros((self.n, 0))            # path time each person has lost to the robot
        self.wait_s = np.zeros((self.n, 0))           # ... how long it has waited in a row
        self.retreat_s = np.zeros((self.n, 0))        # ... how long it will still walk back
        self.count = np.zeros(self.n, dtype=np.int64)

    @property
    def yields(self) -> np.ndarray:
        """(n, P) bool: who waits for the robot (``Pedestrian.yields``)."""
        return self.params[..., 4] > 0.5

    @property
    def max_people(self) -> int:
        return self.waypoints.shape[1]

    def set(self, env_ids: Sequence[int] | np.ndarray, crowds: Sequence[Crowd | None]) -> None:
        """Give each listed env its crowd (None or empty: nobody)."""
        p = max([self.max_people] + [len(c) for c in crowds if c is not None])
        k = max([self.waypoints.shape[2]] + [c.waypoints.shape[1] for c in crowds if c is not None and len(c)])
        self._grow(p, k)
        for e, c in zip(np.asarray(env_ids, dtype=np.int64).ravel(), crowds):
            self.params[e] = 0.0          # radius 0: an empty slot
            self.lag_s[e] = self.wait_s[e] = self.retreat_s[e] = 0.0
            self.count[e] = 0 if c is None else len(c)
            if c is None or not len(c):
                continue
            m, kk = c.waypoints.shape[:2]
            self.waypoints[e, :m, :kk] = c.waypoints
            self.waypoints[e, :m, kk:] = c.waypoints[:, -1:]
            self.arc_m[e, :m, :kk] = c.arc_m
            self.arc_m[e, :m, kk:] = c.arc_m[:, -1:]
            self.params[e, :m] = c.params

    def _grow(self, p: int, k: int) -> None:
        if (p, k) == self.waypoints.shape[1:3]:
            return
        p0, k0 = self.waypoints.shape[1:3]
        wp = np.zeros((self.n, p, k, 2))
        arc = np.zeros((self.n, p, k))
        wp[:, :p0, :k0], arc[:, :p0, :k0] = self.waypoints, self.arc_m
        if k0:   # keep old paths valid: repeat their last waypoint into the new columns
            wp[:, :p0, k0:] = self.waypoints[:, :, -1:]
            arc[:, :p0, k0:] = self.arc_m[:, :, -1:]
        params = np.zeros((self.n, p, N_PARAMS))
        params[:, :p0] = self.params
        self.waypoints, self.arc_m, self.params = wp, arc, params
        self.lag_s, self.wait_s, self.retreat_s = (np.pad(a, ((0, 0), (0, p - p0)))
                                                   for a in (self.lag_s, self.wait_s, self.retreat_s))

    def circles(self, t_s: np.ndarray, extra_lag_s: float = 0.0) -> np.ndarray:
        """(n, P, 3) x, y, radius of every env's people at the env's own time (radius 0: no one),
        with the waits so far (a time ahead: where they will be if nobody waits any more), plus
        ``extra_lag_s`` of path time lost."""
        if self.max_people == 0:
            return np.zeros((self.n, 0, 3))
        return _circles(self.waypoints, self.arc_m, self.params, t_s, self.lag_s + extra_lag_s)

    def ahead(self, t_s: np.ndarray, periods: int, dt_s: float) -> np.ndarray:
        """(n, periods, P, 3): ``circles`` 1..periods control periods after ``t_s``, for someone who
        knows how people yield: one waiting now goes on waiting until its patience runs out, then
        walks back ``BACK_OFF_S``; one walking back goes on doing so; the others walk on."""
        if self.max_people == 0:
            return np.zeros((self.n, periods, 0, 3))
        out = np.empty((self.n, periods, self.max_people, 3))
        waiting = self.wait_s > 0.0
        stand_s = np.where(waiting, PATIENCE_S - self.wait_s, 0.0)        # still to wait, then ...
        back_s = np.where(waiting, BACK_OFF_S, self.retreat_s)            # ... to walk back
        for k in range(1, periods + 1):
            tau = k * dt_s
            extra = np.minimum(tau, stand_s) + 2.0 * np.clip(tau - stand_s, 0.0, back_s)
            out[:, k - 1] = _circles(self.waypoints, self.arc_m, self.params, np.asarray(t_s) + tau, self.lag_s + extra)
        return out


# --- generators -------------------------------------------------------------------------------

class FreeGrid:
    """Cells of a world where a person of ``radius_m`` (+ slack) stands clear, for A* walks."""

    def __init__(self, world: WorldSpec, radius_m: float, bounds: tuple[float, float, float, float] | None = None,
                 resolution_m: float = 0.1, slack_m: float = 0.05):
        x0, y0, x1, y1 = bounds if bounds is not None else world.bounds()
        self.res, self.x0, self.y0 = resolution_m, x0, y0
        xs = np.arange(x0, x1 + 1e-9, resolution_m)
        ys = np.arange(y0, y1 + 1e-9, resolution_m)
        gx, gy = np.meshgrid(xs, ys)
        self.points = np.stack([gx.ravel(), gy.ravel()], 1)
        clear = clearance_m(world, self.points) if world.n_objects else np.full(len(self.points), np.inf)
        self.free = (clear >= radius_m + slack_m).reshape(gx.shape)
        self.shape = gx.shape

    def cell(self, xy) -> tuple[int, int]:
        i = int(np.clip(round((xy[0] - self.x0) / self.res), 0, self.shape[1] - 1))
        j = int(np.clip(round((xy[1] - self.y0) / self.res), 0, self.shape[0] - 1))
        return i, j

    def is_free(self, xy) -> bool:
        i, j = self.cell(xy)
        return bool(self.free[j, i])

    def random_free(self, rng: np.random.Generator, keep=None) -> np.ndarray | None:
        """A free point (where ``keep(points) -> bool`` holds, if given), or None."""
        ok = self.free.ravel().copy()
        if keep is not None:
            ok &= keep(self.points)
        idx = np.flatnonzero(ok)
        return None if len(idx) == 0 else self.points[rng.choice(idx)].copy()

    def walk(self, a: np.ndarray, b: np.ndarray, spacing_m: float = 0.5) -> np.ndarray | None:
        """Waypoints of a shortest walk from a to b around the obstacles, or None."""
        ia, ib = self.cell(a), self.cell(b)
        if not (self.free[ia[1], ia[0]] and self.free[ib[1], ib[0]]):
            return None
        cells = path_cells(np.where(self.free, 1.0, np.inf), ia, ib, self.res)
        if cells is None:
            return None
        pts = np.stack([self.x0 + cells[:, 0] * self.res, self.y0 + cells[:, 1] * self.res], 1)
        step = max(1, int(round(spacing_m / self.res)))
        keep = np.unique(np.r_[np.arange(0, len(pts), step), len(pts) - 1])
        return pts[keep]


def random_walkers(world: WorldSpec, n: int, rng: np.random.Generator, *,
                   bounds: tuple[float, float, float, float] | None = None, speed_mps: tuple[float, float] = (0.3, 1.2),
                   keep_clear: Sequence[tuple[float, float, float]] = (), legs: int = 4,
                   radius_m: float = PERSON_RADIUS_M, grid: FreeGrid | None = None) -> Crowd:
    """``n`` people walking back and forth along seeded random walks through the free space.

    keep_clear: (x, y, radius) discs no walk starts in (the robot's start, its goal); a walk
    that finds no route is drawn again, a person that finds none after 20 draws is left out.
    grid: ``FreeGrid(world, radius_m, bounds)`` built once, for callers that draw many crowds
    in the same world (training resets).
    """
    grid = grid if grid is not None else FreeGrid(world, radius_m, bounds)

    def away(points: np.ndarray) -> np.ndarray:
        ok = np.ones(len(points), bool)
        for x, y, r in keep_clear:
            ok &= np.hypot(points[:, 0] - x, points[:, 1] - y) >= r
        return ok

    people = []
    for k in range(n):
        for _ in range(20):
            p = grid.random_free(rng, away)
            if p is None:
                break
            path = [p[None]]
            for _ in range(legs):
                q = grid.random_free(rng)
                seg = grid.walk(path[-1][-1], q) if q is not None else None
                if seg is not None and len(seg) > 1:
                    path.append(seg[1:])
            wp = np.concatenate(path)
            if len(wp) > 1:
                people.append(Pedestrian(wp, float(rng.uniform(*speed_mps)), radius_m, 0.0, True,
                                         name=f"walker{k}"))
                break
    return Crowd(tuple(people))


def scenario_pedestrian(kind: str, world: WorldSpec, start_pose: Sequence[float], rng: np.random.Generator, *,
                        speed_mps: tuple[float, float] = (0.8, 1.3), name: str = "person",
                        robot_speed_mps: float = 0.5) -> Pedestrian | None:
    """One person of a scenario around a robot starting at ``start_pose`` (x, y, yaw), or None
    where the room leaves no place for it.

    crossing: walks across the robot's heading 1.5-3.5 m ahead, timed to pass when a robot at
        ``robot_speed_mps`` would be there; oncoming: starts 3-5 m ahead and walks towards the
        start; emerging: waits unseen (behind something taller than a person, or beside the robot
        out of a forward camera's view), then steps across the robot's way after 1-6 s.
    """
    if kind not in SCENARIOS:
        raise ValueError(f"unknown pedestrian scenario {kind!r} (known: {', '.join(SCENARIOS)})")
    x, y, yaw = (float(v) for v in start_pose)
    fwd, left = np.array([math.cos(yaw), math.sin(yaw)]), np.array([-math.sin(yaw), math.cos(yaw)])
    origin = np.array([x, y])
    grid = FreeGrid(world, PERSON_RADIUS_M)
    speed = float(rng.uniform(*speed_mps))
    for _ in range(30):
        if kind == "crossing":
            ahead = float(rng.uniform(1.5, 3.5))
            side = float(rng.choice([-1.0, 1.0]))
            half = float(rng.uniform(1.5, 2.5))
            a, b = origin + ahead * fwd + side * half * left, origin + ahead * fwd - side * half * left
            start_s = max(0.0, ahead / robot_speed_mps - half / speed)
        elif kind == "oncoming":
            ahead = float(rng.uniform(3.0, 5.0))
            a = origin + ahead * fwd + float(rng.uniform(-0.4, 0.4)) * left
            b = origin + float(rng.uniform(-0.3, 0.3)) * left
            start_s = float(rng.uniform(0.0, 2.0))
        else:
            a, b = _hidden_spot(world, grid, origin, fwd, left, rng)
            if a is None:
                return None
            start_s = float(rng.uniform(1.0, 6.0))
        wp = grid.walk(a, b)
        if wp is not None and len(wp) > 1 and np.hypot(*(wp[0] - origin)) > 1.2:
            return Pedestrian(wp, speed, PERSON_RADIUS_M, start_s, False, name=name)
    return None


def _occluders(world: WorldSpec, min_height_m: float) -> WorldSpec:
    """The objects at least ``min_height_m`` tall (all, where the world has no heights): what hides
    a standing person from a camera (a sofa does not)."""
    def tall(h, n):
        return np.ones(n, bool) if h is None else np.asarray(h) >= min_height_m
    return WorldSpec(circles=world.circles[tall(world.circle_heights, len(world.circles))],
                     boxes=world.boxes[tall(world.box_heights, len(world.boxes))])


def _sight_blocked(occluders: WorldSpec, origin: np.ndarray, points: np.ndarray, short_m: float,
                   step_m: float = 0.05) -> np.ndarray:
    """(n,) whether the sight line from ``origin`` to each point, stopped ``short_m`` before it,
    passes through an occluder (sampled every ``step_m``: walls are 0.1 m thick)."""
    rel = points - origin
    d = np.hypot(rel[:, 0], rel[:, 1])
    t = np.linspace(0.0, 1.0, max(2, int(np.ceil(d.max() / step_m)) + 1))
    reach = np.clip((d - short_m) / np.maximum(d, 1e-9), 0.0, 1.0)
    samples = origin + (t[None, :, None] * reach[:, None, None]) * rel[:, None, :]
    return (clearance_m(occluders, samples.reshape(-1, 2)).reshape(len(points), -1) < 0).any(axis=1)


def _hidden_spot(world: WorldSpec, grid: FreeGrid, origin: np.ndarray, fwd: np.ndarray, left: np.ndarray,
                 rng: np.random.Generator) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Where a person waits unseen from the robot's start, and where it then walks to, across the way
    1.2-2.5 m ahead. Unseen: behind something taller than a person (a wall by a doorway, a shelf), or
    out of a forward camera's view (more than 70 deg off the heading) within 3 m, to step into it."""
    walls = _occluders(world, PERSON_HEIGHT_M)

    def hidden(points: np.ndarray) -> np.ndarray:
        rel = points - origin
        ahead, lateral = rel @ fwd, rel @ left
        d = np.hypot(rel[:, 0], rel[:, 1])
        out = (d > 1.0) & (d < 3.0) & (ahead > -0.5) & (np.abs(np.arctan2(lateral, ahead)) > math.radians(70))
        near = (ahead > 1.5) & (ahead < 5.0) & (np.abs(lateral) < 3.0)
        idx = np.flatnonzero(near & ~out)
        if len(idx) and walls.n_objects:
            out[idx] = _sight_blocked(walls, origin, points[idx], 2 * PERSON_RADIUS_M)
        return out

    a = grid.random_free(rng, hidden)
    if a is None:
        return None, None
    side = float(np.sign((a - origin) @ left) or 1.0)
    b = origin + float(rng.uniform(1.2, 2.5)) * fwd - side * float(rng.uniform(0.5, 1.5)) * left
    return a, b


def scenario_crowd(world: WorldSpec, start_pose: Sequence[float], n: int, seed: int | Sequence[int],
                   kinds: Sequence[str] = SCENARIOS, robot_speed_mps: float = 0.5) -> Crowd:
    """``n`` people of the scenarios ``kinds`` in turn (crossing, oncoming, emerging, crossing, ...),
    seeded; a scenario the room has no place for falls back to a random walker."""
    rng = np.random.default_rng(seed)
    people = []
    for k in range(n):
        p = scenario_pedestrian(kinds[k % len(kinds)], world, start_pose, rng, name=f"person{k}",
                                robot_speed_mps=robot_speed_mps)
        if p is None:
            walkers = random_walkers(world, 1, rng, keep_clear=[(start_pose[0], start_pose[1], 1.5)]).people
            p = walkers[0] if walkers else None
        if p is not None:
            people.append(p)
    return Crowd(tuple(people))
