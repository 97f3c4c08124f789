"""``BatchedWorld``: many 2D environments stepped together by the numba kernels.

State lives here as plain arrays (batch axis first); the kernels in ``kernels.py`` do the work.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Sequence

import numpy as np

from cerlp_vln.embodiment import Body, Lidar, Limits
from cerlp_vln.scan import Scan, ScanGrid
from cerlp_vln.sim.pedestrians import Crowd, CrowdBatch
from cerlp_vln.sim.world2d import kernels
from cerlp_vln.sim.world_spec import WorldSpec
from cerlp_vln.sim.yielding import BACK_OFF_S, PATIENCE_S, YIELD_GAP_M


@dataclass(frozen=True)
class PackedWorlds:
    """Worlds flattened for the kernels (layout in ``kernels`` module docstring)."""

    circ: np.ndarray
    box: np.ndarray
    world_i: np.ndarray
    world_f: np.ndarray
    cell_start: np.ndarray
    cell_items: np.ndarray

    def args(self) -> tuple:
        return (self.circ, self.box, self.world_i, self.world_f, self.cell_start, self.cell_items)


def auto_cell_m(spec: WorldSpec) -> float:
    """Grid cell size: about one object per cell, within [0.2, 2] m (a cheap walk, short lists)."""
    x0, y0, x1, y1 = spec.bounds()
    area = max((x1 - x0) * (y1 - y0), 1e-6)
    return float(np.clip(math.sqrt(area / max(spec.n_objects, 1)), 0.2, 2.0))


def pack_worlds(worlds: Sequence[WorldSpec], cell_m: float | None = None) -> PackedWorlds:
    """Flatten worlds into the kernels' arrays, each with its own uniform grid."""
    circ_all, box_all, wi, wf, starts, items = [], [], [], [], [], []
    n_circ = n_box = cell_base = n_items = 0
    for spec in worlds:
        cs = cell_m if cell_m is not None else auto_cell_m(spec)
        x0, y0, x1, y1 = spec.bounds()
        x0, y0 = x0 - 1e-6, y0 - 1e-6
        nx = max(int(math.ceil((x1 - x0) / cs)) + 1, 1)
        ny = max(int(math.ceil((y1 - y0) / cs)) + 1, 1)
        lists: list[list[int]] = [[] for _ in range(nx * ny)]

        def insert(item: int, lo: np.ndarray, hi: np.ndarray) -> None:
            i0, j0 = np.floor((lo - (x0, y0)) / cs).astype(int)
            i1, j1 = np.floor((hi - (x0, y0)) / cs).astype(int)
            for j in range(max(j0, 0), min(j1, ny - 1) + 1):
                for i in range(max(i0, 0), min(i1, nx - 1) + 1):
                    lists[j * nx + i].append(item)

        for k, (x, y, r) in enumerate(spec.circles):
            insert(n_circ + k, np.array([x - r, y - r]), np.array([x + r, y + r]))
        corners = spec.box_corners()
        for k in range(len(spec.boxes)):
            insert(-(n_box + k) - 1, corners[k].min(axis=0), corners[k].max(axis=0))
        circ_all.append(spec.circles)
        b = spec.boxes
        box_all.append(np.stack([b[:, 0], b[:, 1], b[:, 2], b[:, 3], np.cos(b[:, 4]), np.sin(b[:, 4])], 1))
        wi.append((nx, ny, cell_base))
        wf.append((x0, y0, cs))
        for lst in lists:
            starts.append(n_items)
            items.extend(lst)
            n_items += len(lst)
        n_circ += len(spec.circles)
        n_box += len(spec.boxes)
        cell_base += nx * ny
    starts.append(n_items)
    return PackedWorlds(
        circ=np.ascontiguousarray(np.concatenate(circ_all) if circ_all else np.zeros((0, 3))),
        box=np.ascontiguousarray(np.concatenate(box_all) if box_all else np.zeros((0, 6))),
        world_i=np.asarray(wi, dtype=np.int64).reshape(-1, 3),
        world_f=np.asarray(wf, dtype=np.float64).reshape(-1, 3),
        cell_start=np.asarray(starts, dtype=np.int64),
        cell_items=np.asarray(items, dtype=np.int64))


def beam_angles(lidar: Lidar) -> np.ndarray:
    """(beams,) beam angles in the lidar frame: the ``ScanGrid`` bin centres (rad)."""
    return ScanGrid(lidar.beams, math.radians(lidar.fov_deg), lidar.range_min, lidar.range_max).angles()


class StepResult(NamedTuple):
    """What ``BatchedWorld.step`` returns (views of the world's arrays; copy to keep)."""

    ranges: np.ndarray     # (n_envs, beams) float32, lidar frame, range_max where nothing is hit
    pose: np.ndarray       # (n_envs, 3) x, y, yaw in the world frame (m, rad)
    velocity: np.ndarray   # (n_envs, 2) v (m/s), w (rad/s) actually executed this period
    collided: np.ndarray   # (n_envs,) bool: footprint touches or overlaps an obstacle or a person
    dist_to_goal: np.ndarray  # (n_envs,) distance from the drive centre to the goal (m)
    collided_person: np.ndarray  # (n_envs,) bool: of those, the ones touching a person (a moving circle)


class BatchedWorld:
    """Many differential-drive robots with a planar lidar, each in one of a list of worlds.

    API (what the RL trainer and the evaluator use):
      ``BatchedWorld(worlds, n_envs, lidar, dt_s)``: ``worlds`` a list of ``WorldSpec``.
      ``reset(env_ids, world_ids, starts, goals, bodies, limits, crowds=None) -> StepResult``:
      per-env world index, start pose (k, 3), goal (k, 2), ``Body`` / ``Limits`` (one or k of
      each), the people who walk there (``sim.pedestrians.Crowd``, one or k, None: nobody);
      velocity 0 and the env's clock at 0.
      ``step(v_cmd, w_cmd) -> StepResult``: commands (n_envs,) are clipped to each env's
      acceleration window and velocity limits, the pose follows the exact arc for ``dt_s``, then
      collision (exact rectangle vs circles and boxes), lidar and goal distance are computed.
      ``scan(e) -> Scan``: env ``e``'s ranges as a ``Scan`` (the lidar frame; the base frame
      when the lidar is mounted at the drive centre facing forward).
      ``active`` (n_envs,) bool: envs with ``False`` are not stepped (finished episodes).
      ``people(e) -> (P, 3)``: where env ``e``'s people are now (x, y, radius).
    Collision is checked at the end of each period (10 Hz in BARN, as the challenge does), with
    the people where they are at that time; the scan sees them there too.
    """

    def __init__(self, worlds: Sequence[WorldSpec], n_envs: int, lidar: Lidar, dt_s: float = 0.1,
                 cell_m: float | None = None):
        if not worlds:
            raise ValueError("BatchedWorld needs at least one world")
        self.worlds = list(worlds)
        self.packed = pack_worlds(self.worlds, cell_m)
        self.n_envs = int(n_envs)
        self.lidar = lidar
        self.dt_s = float(dt_s)
        self.grid = ScanGrid(lidar.beams, math.radians(lidar.fov_deg), lidar.range_min, lidar.range_max)
        ang = beam_angles(lidar)
        self.beam_c, self.beam_s = np.cos(ang), np.sin(ang)
        # Evenly spaced beams (ScanGrid's bin centres) let the kernel test a person against only
        # the beams it spans; 0: test them all.
        da = float(ang[1] - ang[0]) if len(ang) > 1 else 0.0
        self.beam_a0, self.beam_da = float(ang[0]), da if np.allclose(np.diff(ang), da, rtol=0, atol=1e-12) else 0.0
        self.mount = np.array([lidar.mount.x, lidar.mount.y, lidar.mount.yaw], dtype=np.float64)
        n = self.n_envs
        self.pose = np.zeros((n, 3))
        self.vel = np.zeros((n, 2))
        self.goal = np.zeros((n, 2))
        self.body = np.tile([0.2, 0.2, 0.3], (n, 1)).astype(np.float64)
        self.limits = np.tile([1.0, 1.0, 1.0, 1.0], (n, 1)).astype(np.float64)
        self.env_world = np.zeros(n, dtype=np.int64)
        self.ranges = np.full((n, lidar.beams), lidar.range_max, dtype=np.float32)
        self.collided = np.zeros(n, dtype=np.bool_)
        self.collided_person = np.zeros(n, dtype=np.bool_)
        self.dist = np.zeros(n)
        self.active = np.ones(n, dtype=np.bool_)
        self.ticks = np.zeros(n, dtype=np.int64)   # each env's clock, in periods: where its people are
        self.crowds = CrowdBatch(n)
        self.ped = np.zeros((n, 0, 3))

    def _result(self) -> StepResult:
        return StepResult(self.ranges, self.pose, self.vel, self.collided, self.dist, self.collided_person)

    @property
    def time_s(self) -> np.ndarray:
        """(n_envs,) each env's time since its reset (s): whole periods, no summed drift."""
        return self.ticks * self.dt_s

    def people(self, e: int) -> np.ndarray:
        """(P, 3) x, y, radius of env ``e``'s people now (a copy; P = 0 when nobody walks there)."""
        return self.ped[e, : self.crowds.count[e]].copy()

    def reset(self, env_ids: Sequence[int] | np.ndarray, world_ids: Sequence[int] | np.ndarray | int,
              starts: np.ndarray, goals: np.ndarray, bodies: Body | Sequence[Body],
              limits: Limits | Sequence[Limits], crowds: Crowd | Sequence[Crowd | None] | None = None) -> StepResult:
        """Place the listed envs at their starts, at rest, with their people at time 0, and observe them."""
        ids = np.asarray(env_ids, dtype=np.int64).ravel()
        k = len(ids)
        wids = np.broadcast_to(np.asarray(world_ids, dtype=np.int64), (k,))
        if np.any((wids < 0) | (wids >= len(self.worlds))):
            raise ValueError(f"world ids must be in [0, {len(self.worlds)})")
        bodies = [bodies] * k if isinstance(bodies, Body) else list(bodies)
        limits = [limits] * k if isinstance(limits, Limits) else list(limits)
        self.env_world[ids] = wids
        self.pose[ids] = np.broadcast_to(np.asarray(starts, dtype=np.float64), (k, 3))
        self.goal[ids] = np.broadcast_to(np.asarray(goals, dtype=np.float64), (k, 2))
        self.vel[ids] = 0.0
        self.body[ids] = [(b.l_front, b.l_rear, b.width) for b in bodies]
        self.limits[ids] = [(m.v_max, m.w_max, m.a_v_max, m.a_w_max) for m in limits]
        self.active[ids] = True
        self.ticks[ids] = 0
        crowds = [crowds] * k if crowds is None or isinstance(crowds, Crowd) else list(crowds)
        if len(crowds) != k:
            raise ValueError(f"reset: {len(crowds)} crowds for {k} envs")
        if self.crowds.max_people or any(c is not None and len(c) for c in crowds):
            self.crowds.set(ids, crowds)
        self.ped = self.crowds.circles(self.time_s)
        kernels.observe_batch(ids, self.pose, self.body, self.env_world, self.goal, self.beam_c, self.beam_s,
                              self.beam_a0, self.beam_da, self.mount, self.lidar.range_min, self.lidar.range_max,
                              *self.packed.args(), self.ped, self.ranges, self.collided, self.collided_person, self.dist)
        return self._result()

    def step(self, v_cmd: np.ndarray, w_cmd: np.ndarray) -> StepResult:
        """Advance every active env by one control period ``dt_s``."""
        v = np.ascontiguousarray(np.broadcast_to(np.asarray(v_cmd, dtype=np.float64), (self.n_envs,)))
        w = np.ascontiguousarray(np.broadcast_to(np.asarray(w_cmd, dtype=np.float64), (self.n_envs,)))
        if not (np.all(np.isfinite(v)) and np.all(np.isfinite(w))):
            raise ValueError("velocity commands must be finite")
        self.ticks[self.active] += 1
        if self.crowds.max_people:       # the people where they are at the end of the period ...
            nxt = self.crowds.circles(self.time_s)
            # ... unless they yield: who would step within YIELD_GAP_M of the robot (where they see
            # it now) waits, and stands where it was; who has waited PATIENCE_S walks back a while.
            c = self.crowds
            if c.yields.any():
                # where a step back would take those giving way (their path time runs backwards)
                back = c.circles(self.time_s, extra_lag_s=2.0 * self.dt_s) if c.retreat_s.any() else nxt
                if kernels.yield_to_robots(c.lag_s, c.wait_s, c.retreat_s, self.ped, nxt, back, c.yields, self.pose,
                                           self.vel, self.body, self.active, self.dt_s, YIELD_GAP_M, PATIENCE_S,
                                           BACK_OFF_S):
                    nxt = c.circles(self.time_s)
            self.ped = nxt
        kernels.step_batch(self.pose, self.vel, v, w, self.body, self.limits, self.dt_s, self.env_world,
                           self.goal, self.beam_c, self.beam_s, self.beam_a0, self.beam_da, self.mount,
                           self.lidar.range_min, self.lidar.range_max, *self.packed.args(), self.ped, self.ranges,
                           self.collided, self.collided_person, self.dist, self.active)
        return self._result()

    def scan(self, e: int) -> Scan:
        """Env ``e``'s latest ranges as a ``Scan`` (a copy)."""
        return Scan(self.grid, self.ranges[e].copy())
