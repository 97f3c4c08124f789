"""Policy ``explore`` (ours, not the paper's): the paper's rules whenever they see the target,
and otherwise the frontier of the episode map that is worth most, reached along an A* path.

The paper leaves search open ("otherwise d_cmd = 3 m straight ahead"). Here, as VLFM
(Yokoyama et al. 2024) and the modular ObjectNav of Gervet et al. (2023) do:

1. the front camera's scores go through the paper's rules; when S_max > s_turn the decision is
   the paper's, unchanged (and the stop rule is the paper's, on the same scores);
2. else, when another camera (DMR1 has three) sees the target above s_turn, head for that
   region with the paper's distance rules (rule ``side``);
3. else, for ``recall_decisions`` decisions after the last sighting, its goal (rule ``recall``);
4. else, the goal is the reachable frontier of largest ``value_weight * value - distance_weight
   * path_m`` (value: the value map's best cell on the frontier), reached along an A* path on
   the occupancy grid inflated by half the body width (rule ``frontier``); the navigator hands
   the local planner a point ``lookahead_m`` along that path, refreshed every tick; with
   ``candidates.min_value`` > 0, the value map's candidates (``mapping/candidates.py``: surfaces of
   some value no camera has seen from close by) compete on the same utility (rule ``inspect``);
5. with no reachable frontier left, the paper's exploring step (rule ``explore``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cerlp_vln.embodiment import Camera
from cerlp_vln.geometry import se2_to_base
from cerlp_vln.mapping.candidates import CandidateConfig, find_candidates
from cerlp_vln.mapping.frontiers import (Frontier, FrontierConfig, find_frontiers, nearest_open_cell, plan_path,
                                         reachability, traversal_cost)
from cerlp_vln.mapping.occupancy import OccupancyConfig, OccupancyGrid
from cerlp_vln.mapping.value_map import CameraWedges, ValueMap, ValueMapConfig
from cerlp_vln.scan import Scan
from cerlp_vln.vln.rules import HighLevelCommand, RulesConfig, paper_command


ROUTE_SNAP_MARGIN_M = 0.25   # ExploreConfig.route_goals: how much farther than the inflation a goal may move


@dataclass(frozen=True)
class ExploreConfig:
    """Settings of the ``explore`` policy (values ours)."""

    value_weight: float = field(default=4.0, metadata={"min": 0.0})       # utility per unit of value ...
    distance_weight: float = field(default=0.25, metadata={"min": 0.0})   # ... against this per m of path
    min_goal_m: float = field(default=0.6, metadata={"min": 0.0})         # nearer frontiers count as visited
    lookahead_m: float = field(default=1.0, metadata={"min": 0.0, "exclusive_min": True})
    side_cameras: bool = True       # head for a side camera's sighting above s_turn
    # Keep heading for the last sighting's goal for up to this many decisions in which no camera sees
    # the target (0 = off): turning towards a side camera's sighting takes the target out of that
    # camera before the front one has it, and a frontier decision in between turns the robot back.
    recall_decisions: int = field(default=0, metadata={"min": 0})
    occupancy: OccupancyConfig = OccupancyConfig()
    frontiers: FrontierConfig = FrontierConfig()
    candidates: CandidateConfig = CandidateConfig()   # places of some value not yet seen from close by
    # Ours (0 = off): what no camera's horizontal field holds now (the bearings none covers, range_max:
    # "free", and the near part of those at a field's edge, before ``seen_from_m(..., None, ...)``)
    # gets the episode map's obstacles out to this far, for the local planner and the safety layer; a
    # robot with one narrow camera otherwise turns blind into what it passed a moment ago.
    blind_fill_m: float = field(default=0.0, metadata={"min": 0.0})
    # Ours (off: the local planner gets the goal itself): a goal with no path of its own (the rules'
    # near/mid/far, side, recall, the paper's exploring step) is reached along an A* path on the
    # episode map, as a frontier is; the straight line to it can pass a gap narrower than the body.
    route_goals: bool = False
    value: ValueMapConfig = ValueMapConfig()


def camera_wedges(camera: Camera, columns: tuple[int, int] | None = None) -> CameraWedges:
    """The camera's optical-axis yaw and its three regions' bearing edges, in the base frame (the
    rays through the principal row at the image's column edges 0, W/3, 2W/3, W); with ``columns``
    (u0, u1), the thirds of that crop instead (as ``rules.region_columns`` splits it)."""
    k = camera.intrinsics
    u0, u1 = columns if columns is not None else (0, k.width)
    x = np.array([u0 + round(n * (u1 - u0) / 3) for n in range(4)], dtype=float) - 0.5
    rays = np.stack([(x - k.cx) / k.fx, np.zeros(4), np.ones(4)], axis=1) @ camera.base_from_optical[:3, :3].T
    axis = np.array([0.0, 0.0, 1.0]) @ camera.base_from_optical[:3, :3].T
    return CameraWedges(math.atan2(axis[1], axis[0]), np.arctan2(rays[:, 1], rays[:, 0]))


def seen_from_m(angles_rad: np.ndarray, cameras: tuple[Camera, ...], floor_h_m: float | None, range_max_m: float,
                step_m: float = 0.02) -> np.ndarray:
    """(bins,) range along each scan bearing (from the drive centre) beyond which some camera's
    image holds the point at height ``floor_h_m`` (the lowest the scan counts, so an obstacle there
    is in view; None: at each camera's own height, so its horizontal field of view only); ``inf``
    where the bearing's far end is out of every view.

    A bearing inside a camera's field of view as seen from the drive centre is not seen near the
    body: a camera ahead of the centre (DMR6: 0.15 m) does not see the first metre of a bearing at
    its field's edge, nor the floor below its image (0.3 m ahead of DMR6's camera, 0.2 m high)."""
    rho = np.arange(step_m, range_max_m + 0.5 * step_m, step_m)
    a = np.asarray(angles_rad, dtype=float)[:, None]
    ground = np.stack([rho * np.cos(a), rho * np.sin(a), np.zeros((len(a), len(rho)))], axis=-1)
    seen = np.zeros(ground.shape[:2], dtype=bool)
    for cam in cameras:
        pts = ground + (0.0, 0.0, cam.mount.z if floor_h_m is None else floor_h_m)
        t = np.linalg.inv(cam.base_from_optical)
        p = pts @ t[:3, :3].T + t[:3, 3]
        k = cam.intrinsics
        z = np.where(p[..., 2] > 1e-6, p[..., 2], np.nan)
        u, v = k.fx * p[..., 0] / z + k.cx, k.fy * p[..., 1] / z + k.cy
        with np.errstate(invalid="ignore"):
            seen |= (u >= -0.5) & (u <= k.width - 0.5) & (v >= -0.5) & (v <= k.height - 0.5)
    # The last sample out of view: everything beyond it is seen.
    last_unseen = len(rho) - 1 - np.argmax(~seen[:, ::-1], axis=1)
    out = np.where(seen[:, -1], rho[np.minimum(last_unseen + 1, len(rho) - 1)], np.inf)
    return np.where(seen.all(axis=1), 0.0, out)


@dataclass(frozen=True)
class ExploreChoice:
    """What the exploration step decided, for the navigator and the recorder."""

    command: HighLevelCommand
    goal_world: np.ndarray
    path_world: np.ndarray | None      # (k, 2) A* path to the goal (rules "frontier", "inspect")
    frontiers: tuple[Frontier, ...]


class EpisodeMemory:
    """The episode's occupancy grid and one value map per target of its instruction (an errand's
    later targets are scored on the way), and the frontier choice on the grid and the value map
    of the target sought now (``leg``)."""

    def __init__(self, cfg: ExploreConfig, body_width_m: float, cameras: tuple[Camera, ...],
                 all_beams_seen: bool = False, floor_h_m: float = 0.0):
        self.cfg = cfg
        self.floor_h_m = floor_h_m               # the scan's lowest height (the embodiment's scan.h_min)
        self.body_width_m = body_width_m
        self.cameras = cameras
        self.wedges = {c.name: camera_wedges(c) for c in cameras}
        self.all_beams_seen = all_beams_seen     # a lidar covers every bin
        self.grid: OccupancyGrid | None = None
        self.value_maps: list[ValueMap] = []     # per target, made with the grid
        self.n_targets = 1
        self.leg = 0
        self._seen_from: np.ndarray | None = None   # per bin, where the cameras see the floor (seen_from_m)
        self._fill_from: np.ndarray | None = None   # ... where a camera's horizontal field holds the bearing
        self._sighting: np.ndarray | None = None   # world goal of the last decision that saw the target
        self._unseen = 0                           # decisions since, in which nothing saw it

    def reset(self, n_targets: int = 1) -> None:
        self.grid = None
        self.value_maps = []
        self.n_targets, self.leg = n_targets, 0
        self._sighting, self._unseen = None, 0

    @property
    def values(self) -> ValueMap | None:
        """The value map of the target sought now (None before the first scan)."""
        return self.value_maps[self.leg] if self.value_maps else None

    def next_leg(self, leg: int) -> None:
        """The errand goes on to target ``leg``: the grid and its value map are kept, the last
        sighting (of the previous target) is forgotten."""
        self.leg = min(leg, self.n_targets - 1)
        self._sighting, self._unseen = None, 0

    def sighted(self, goal_world: np.ndarray) -> None:
        """A decision saw the target (the paper's rules or a side camera) and set this goal."""
        self._sighting, self._unseen = np.asarray(goal_world, dtype=float).copy(), 0

    def recall(self, pose_world: np.ndarray, front: HighLevelCommand) -> HighLevelCommand | None:
        """Nothing sees the target now: the last sighting's goal while ``recall_decisions`` allows
        and the robot is not there yet (rule ``recall``), else None."""
        if self._sighting is None:
            return None
        self._unseen += 1
        goal_base = se2_to_base(np.asarray(pose_world, dtype=float), self._sighting)
        d = float(np.hypot(*goal_base))
        if self._unseen > self.cfg.recall_decisions or d < self.cfg.min_goal_m:
            self._sighting = None
            return None
        return HighLevelCommand(math.atan2(goal_base[1], goal_base[0]), d, front.s_max, front.best_region,
                                front.scores, "recall")

    def observe(self, scan: Scan, pose_world: np.ndarray) -> None:
        """Ray cast one fused scan (every tick); the first one centres the grid on the robot."""
        if self.grid is None:
            self.grid = OccupancyGrid(self.cfg.occupancy, np.asarray(pose_world)[:2])
            self.value_maps = [ValueMap(self.grid, self.cfg.value) for _ in range(self.n_targets)]
        if self._seen_from is None or len(self._seen_from) != scan.grid.bins:
            a, zero = scan.grid.angles(), np.zeros(scan.grid.bins)
            self._seen_from = zero if self.all_beams_seen else seen_from_m(a, self.cameras, self.floor_h_m, scan.range_max)
            self._fill_from = zero if self.all_beams_seen else seen_from_m(a, self.cameras, None, scan.range_max)
        self.grid.integrate(scan, pose_world, self._seen_from)

    def fill_blind(self, scan: Scan, pose_world: np.ndarray) -> Scan:
        """``scan`` with what no camera's horizontal field holds now (all of an uncovered bearing, the
        near part of one at a field's edge) set to the map's obstacles there, out to ``blind_fill_m``
        (as is when off, before the first scan, or when a lidar or a camera ring covers every bin).
        The floor just before the body, below the images, is not filled: measured, the map's stale
        cells there made DMR1 stand stuck more often than they saved it."""
        if self.cfg.blind_fill_m <= 0 or self.grid is None or self._fill_from is None:
            return scan
        blind = self._fill_from > 0
        if not blind.any():
            return scan
        ranges = scan.ranges.copy()
        limit = np.minimum(self._fill_from[blind], self.cfg.blind_fill_m)
        held = self.grid.raycast(pose_world, scan.grid.angles()[blind], min(self.cfg.blind_fill_m, scan.range_max))
        ranges[blind] = np.where(held < limit, np.minimum(ranges[blind], held), ranges[blind])
        return Scan(scan.grid, ranges.astype(np.float32))

    def write_scores(self, camera: str, scores: np.ndarray, pose_world: np.ndarray, scan: Scan,
                     leg: int | None = None) -> None:
        """One camera's scores of target ``leg`` (None: the one sought now) into its value map."""
        self.value_maps[self.leg if leg is None else leg].update(scores, self.wedges[camera], pose_world, scan)

    def route(self, pose_world: np.ndarray, goal_world: np.ndarray) -> np.ndarray | None:
        """``route_goals``: the A* path from the robot to the open cell nearest ``goal_world`` (within
        the body's inflation, plus a margin for cells not yet mapped free) on the cost grid frontiers
        are reached on, then the goal itself; None (drive to the goal itself) when off, before the
        first scan, or with no path."""
        if not self.cfg.route_goals or self.grid is None:
            return None
        xy = np.asarray(pose_world, dtype=float)[:2]
        half = 0.5 * self.body_width_m
        goal = np.asarray(goal_world, dtype=float)[:2]
        cost = traversal_cost(self.grid, half, self.cfg.frontiers, xy)
        end = nearest_open_cell(self.grid, cost, goal, half + self.cfg.frontiers.clearance_m + ROUTE_SNAP_MARGIN_M)
        path = None if end is None else plan_path(self.grid, cost, xy, end)
        # The last step, from the open cell into the inflated zone to the goal itself, is the local
        # planner's: ending at the open cell left DWA standing short of targets.
        return None if path is None else np.vstack([path, goal])

    def choose(self, pose_world: np.ndarray, front: HighLevelCommand, rules: RulesConfig) -> ExploreChoice:
        """The frontier or candidate decision (step 4), or the paper's exploring step when none is left."""
        xy = np.asarray(pose_world, dtype=float)[:2]
        cost, dist = reach = reachability(self.grid, xy, self.body_width_m, self.cfg.frontiers)
        frontiers, _ = find_frontiers(self.grid, xy, self.body_width_m, self.cfg.frontiers, reach)
        goals = [(f, float(self.values.value[f.cells[:, 1], f.cells[:, 0]].max()), "frontier") for f in frontiers]
        goals += [(c, c.value, "inspect") for c in find_candidates(self.grid, self.values.value, self.values.inspected,
                                                                  dist, self.cfg.candidates)]
        best, best_u, rule = None, -math.inf, "frontier"
        for g, value, kind in goals:
            if g.path_m < self.cfg.min_goal_m:
                continue
            u = self.cfg.value_weight * value - self.cfg.distance_weight * g.path_m
            if u > best_u:
                best, best_u, rule = g, u, kind
        path = None if best is None else plan_path(self.grid, cost, xy, best.goal_xy)
        if path is None:
            cmd = paper_command(np.asarray(front.scores), np.zeros(3), rules)   # straight ahead
            return ExploreChoice(cmd, cmd.goal_world(pose_world), None, tuple(frontiers))
        goal_base = se2_to_base(np.asarray(pose_world, dtype=float), best.goal_xy)
        cmd = HighLevelCommand(math.atan2(goal_base[1], goal_base[0]), float(np.hypot(*goal_base)), front.s_max,
                               front.best_region, front.scores, rule)
        return ExploreChoice(cmd, best.goal_xy.copy(), path, tuple(frontiers))


def side_command(scores: np.ndarray, headings_rad: np.ndarray, rules: RulesConfig) -> HighLevelCommand | None:
    """A side camera's sighting as the paper's rules would treat it on the front camera (None below s_turn)."""
    cmd = paper_command(scores, headings_rad, rules)
    if cmd.rule == "explore":
        return None
    return HighLevelCommand(cmd.theta_cmd_rad, cmd.d_cmd_m, cmd.s_max, cmd.best_region, cmd.scores, "side")
