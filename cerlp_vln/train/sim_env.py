"""``SimVecEnv``: the training environments on the batched 2D simulator (``train.env.VecEnv``).

Every environment runs its own episode: a procedural world from the stage's pool (BARN-like
cylinder fields, clutter, corridors with doorways, gap walls; never a BARN world, BARN is the
held-out evaluation), a body and limits drawn from the curriculum stage, a start with room
for that body and a goal the body can reach (checked on the expert's navigation function).
Control period 0.1 s and lidar noise as in ``evaluation.barn``; the lidar is 360 deg
(DRL-DCLP's, DCLP-FACTS sec. 1). Finished episodes are reset at once (auto-reset).

The env also answers ``expert_actions()``: the privileged planner's action (``train.expert``)
for the current state of every env, in the policy's action space, for imitation.
"""

from __future__ import annotations

import math

import numpy as np

from cerlp_vln.embodiment import Lidar, Mount
from cerlp_vln.planning.command import limit_command, scale_action
from cerlp_vln.geometry import lookahead_point
from cerlp_vln.planning.features import FeatureConfig, ScanHistory, pool_sectors, state_features
from cerlp_vln.sim.world2d import procedural
from cerlp_vln.sim.world2d.world import BatchedWorld
from cerlp_vln.embodiment import Body
from cerlp_vln.train import expert, pose_field
from cerlp_vln.train.camera_scan import MODES, SensorMix, camera_masks, degrade
from cerlp_vln.train.dwa_teacher import DwaTeacher
from cerlp_vln.train.curriculum import Stage, sample_bodies, sample_limits
from cerlp_vln.train.env import Obs, StepResult, dclp_reward

DT_S = 0.1
SAMPLE_TRIES = 200   # wide bodies in dense clutter are often infeasible: draw again
JACKAL_LIDAR = Lidar(beams=360, fov_deg=360.0, range_min=0.1, range_max=30.0, mount=Mount())
KIND_WEIGHTS = {"barn_like": 0.45, "clutter": 0.35, "corridor": 0.1, "gaps": 0.1}
EXPERT_FIELDS = ("xy", "pose", "dwa")
GOAL_MODES = ("final", "path", "mixed", "scan_path")
PEOPLE_AHEAD = 60    # periods (6 s) of the people's walks the expert looks ahead
V_FRACS = np.array([-0.3, 0.0, 0.2, 0.4, 0.6, 0.8, 1.0])
W_FRACS = np.linspace(-1.0, 1.0, 13)


ROOM_SEED0 = 10_000   # furnished rooms for training: seeds from here, never the evaluations' 0-299
EVAL_ROOMS = 300      # kind "eval_rooms" (evaluation only; no training config can name it): rooms 0-299


def make_world(kind: str, seed: int, difficulty: float, widest_m: float):
    """A procedural world; ``gaps`` and ``corridor`` are sized for the stage's widest body;
    ``rooms``: a furnished room (``sim.rooms``) as a robot of a random height collides with it,
    half of them split by a wall with a doorway; ``eval_rooms``: the same from the evaluation
    rooms (``eval vln``'s seeds 0-299), for point-to-point evaluations of bodies."""
    nominal = Body(0.3, 0.3, widest_m, 0.4)
    if kind == "rooms":
        return furnished_room(seed, difficulty, widest_m)
    if kind == "eval_rooms":
        return furnished_room(seed % EVAL_ROOMS, difficulty, widest_m, seed0=0, name="room")
    if kind == "apartments":
        return apartment(seed, difficulty, widest_m)
    return procedural.episode(kind, seed, difficulty, nominal)


def apartment(seed: int, difficulty: float, widest_m: float) -> procedural.Episode:
    """An apartment of ``sim.apartments`` (seed ``ROOM_SEED0 + seed``): 2-4 rooms joined by doorways
    of the widest body + 0.1 m (hard) to + 0.7 m (easy), as a robot of a random height collides."""
    from cerlp_vln.sim import apartments, rooms

    rng = np.random.default_rng([seed, 8])
    door = widest_m + 0.1 + (1.0 - difficulty) * 0.6
    room = apartments.generate_apartment(ROOM_SEED0 + seed % 1_000_000_000, door_width_m=door)
    spec = rooms.collision_world(room, float(rng.uniform(0.3, 0.8)), 0.05)
    spec = type(spec)(spec.circles, spec.boxes, name=f"train_apartment_{ROOM_SEED0 + seed % 1_000_000_000}")
    return procedural.Episode(spec, np.array(room.start_pose), np.array(room.start_pose[:2]))


def furnished_room(seed: int, difficulty: float, widest_m: float, seed0: int = ROOM_SEED0,
                   name: str = "train_room") -> procedural.Episode:
    """A room of ``sim.rooms`` (seed ``seed0 + seed``); with probability 1/2 a wall across it
    with one doorway of the widest body + 0.1 m (hard) to + 0.7 m (easy)."""
    from cerlp_vln.sim import rooms
    from cerlp_vln.sim.world_spec import WorldSpec, wall

    rng = np.random.default_rng([seed, 7])
    room_seed = seed0 + seed % 1_000_000_000
    room = rooms.generate_room(room_seed)
    spec = rooms.collision_world(room, float(rng.uniform(0.3, 0.8)), 0.05)
    lx, ly = room.size_m
    boxes = spec.boxes
    if rng.random() < 0.5:
        door = widest_m + 0.1 + (1.0 - difficulty) * 0.6
        x = lx * rng.uniform(0.35, 0.65)
        c = rng.uniform(door / 2 + 0.1, ly - door / 2 - 0.1)
        boxes = np.concatenate([boxes, [wall(x, 0.0, x, c - door / 2), wall(x, c + door / 2, x, ly)]])
    spec = WorldSpec(spec.circles, boxes, name=f"{name}_{room_seed}")
    return procedural.Episode(spec, np.array(room.start_pose), np.array([lx / 2, ly / 2]))


class SimVecEnv:
    """``n_envs`` seeded episodes in a pool of ``n_worlds`` procedural worlds per stage."""

    def __init__(self, n_envs: int, seed: int = 0, n_worlds: int = 32, features: FeatureConfig = FeatureConfig(),
                 lidar: Lidar = JACKAL_LIDAR, range_noise_m: float = 0.01, allow_reverse: bool = True,
                 kinds: dict[str, float] | None = None, margin_m: float = 0.03, fixed_bodies: np.ndarray | None = None,
                 fixed_limits: np.ndarray | None = None, expert_field: str = "xy", expert_holds: tuple[int, ...] = (),
                 history: int = 1, sensors: SensorMix = SensorMix(), goal_mode: str = "final",
                 lookahead_m: tuple[float, float] = (1.0, 3.0), episode_filter: str | None = None,
                 proximity_penalty: float = 0.0, proximity_margin_m: float = 0.1):
        """``expert_field``: ``xy``, the expert's point cost-to-go (the shipped policy's teacher),
        ``pose``, its cost-to-go over poses of the real footprint with the margin (``train.pose_field``),
        or ``dwa``, no privileged field: DWA + A* on the student's own scans (``train.dwa_teacher``).
        ``expert_holds``: shorter holds (steps) of a candidate command the expert admits when braking
        after them is clear; empty, with ``xy``: the shipped policy's teacher exactly."""
        self.expert_holds = np.asarray(sorted(expert_holds), dtype=np.int64)
        self.history = int(history)     # > 1: Obs.ranges is (n, history, n_sectors), newest first
        # goal_mode "path": the goal the policy sees is the point lookahead_m (drawn per episode) along
        # the shortest path to the goal (the expert's map: DWA's A* path stands in for it at run time,
        # planner dclp-path); "scan_path": the point along the A* path on the scans seen so far (what
        # dclp-path is given at run time); "final": the goal itself. The reward is always the goal's.
        if goal_mode not in GOAL_MODES:
            raise ValueError(f"goal_mode must be one of {', '.join(GOAL_MODES)} (mixed: half the episodes 'path'), "
                             f"got {goal_mode!r}")
        self.goal_mode, self.lookahead_range_m = goal_mode, lookahead_m
        self.paths: list[np.ndarray | None] = [None] * n_envs
        self.lookahead_m = np.full(n_envs, lookahead_m[1])
        self.sensors = sensors
        self.sensor_p = sensors.weights()
        self.sensor_mode = np.zeros(n_envs, np.int64)             # index into camera_scan.MODES
        self.sensor_seen = np.zeros((n_envs, lidar.beams), bool)   # the beams the cameras see
        self.sensor_scale = np.ones(n_envs)
        if expert_field not in EXPERT_FIELDS:
            raise ValueError(f"expert_field must be one of {', '.join(EXPERT_FIELDS)}, got {expert_field!r}")
        self.expert_field = expert_field
        self.teacher: DwaTeacher | None = None    # the DWA teacher's planners (also the scan_path goals)
        # Which field decides that an episode is feasible (and its time limit): the expert's own by
        # default; "xy" with the pose expert runs it on the very episodes the shipped teacher had.
        self.episode_filter = episode_filter or expert_field
        self.n_filter_fallbacks = 0     # episodes the pose field could not find, drawn by the point field
        # SAC's grazing cost: -penalty * (1 - clearance / margin) per step while the footprint is
        # closer than the margin to a lidar return (0: DRL-DCLP's reward exactly).
        self.proximity_penalty, self.proximity_margin_m = float(proximity_penalty), float(proximity_margin_m)
        self.n_envs = int(n_envs)
        self.n_worlds = int(n_worlds)
        self.features = features
        self.lidar = lidar
        self.range_noise_m = float(range_noise_m)
        self.allow_reverse = allow_reverse
        self.kinds = kinds or KIND_WEIGHTS
        self.margin_m = margin_m
        self.fixed_bodies, self.fixed_limits = fixed_bodies, fixed_limits
        self.stage: Stage | None = None
        self._pending = False
        self.rng = np.random.default_rng(seed)
        self.world_seed = seed * 100_003

    # --- stage and worlds -------------------------------------------------------------
    def set_stage(self, stage: Stage) -> None:
        self.stage = stage
        self._pending = True

    def _build(self) -> None:
        st = self.stage
        widest = 2.0 * st.half_width_m[1]
        names = list(self.kinds)
        p = np.array([self.kinds[k] for k in names])
        kinds = self.rng.choice(names, self.n_worlds, p=p / p.sum())
        self.episodes = []
        # Each world's difficulty is drawn from [d/2, d]: a stage keeps some easier worlds.
        diffs = self.rng.uniform(0.5 * st.world_difficulty, st.world_difficulty, self.n_worlds)
        for k, d in zip(kinds, diffs):
            self.world_seed += 1
            self.episodes.append((str(k), make_world(str(k), self.world_seed, float(d), widest)))
        self.grids = [expert.NavGrid(ep.world, np.stack([ep.start[:2], ep.goal, ep.goal + 2.0, ep.goal - 2.0]))
                      for _, ep in self.episodes]
        self.sim = BatchedWorld([ep.world for _, ep in self.episodes], self.n_envs, self.lidar, dt_s=DT_S)
        if self.teacher is None and (self.expert_field == "dwa" or self.goal_mode == "scan_path"):
            self.teacher = DwaTeacher(self.n_envs, self.sim.grid, DT_S)
        if self.expert_field == "pose":
            ny = max(int((g.ny - 1) * g.res_m / pose_field.RES_M) + 1 for g in self.grids)
            nx = max(int((g.nx - 1) * g.res_m / pose_field.RES_M) + 1 for g in self.grids)
            self.fields = np.full((self.n_envs, pose_field.N_HEADINGS, ny, nx), pose_field.BLOCKED, dtype=np.float32)
            self.field_geo = np.zeros((self.n_envs, 6))
        else:
            ny = max(g.ny for g in self.grids)
            nx = max(g.nx for g in self.grids)
            self.fields = np.zeros((self.n_envs, ny, nx), dtype=np.float32)
            self.field_geo = np.zeros((self.n_envs, 5))
        self.limit_steps = np.zeros(self.n_envs, dtype=np.int64)
        self.t = np.zeros(self.n_envs, dtype=np.int64)
        self.walk_grids: dict[int, object] = {}       # world index -> its walkers' FreeGrid, built on first use
        self._pending = False

    def _sample(self, e: int) -> None:
        """Draw world, body, limits, start, goal for env ``e`` until the body fits and can reach."""
        st = self.stage
        for attempt in range(2 * SAMPLE_TRIES):
            # The pose field's test is stricter (the margin everywhere, the start included): in dense
            # clutter with a wide body it can fail every try; then the point field decides, and the
            # expert starts by leaving the margin band.
            filt = self.episode_filter if attempt < SAMPLE_TRIES else "xy"
            if attempt == SAMPLE_TRIES:
                self.n_filter_fallbacks += 1
            w = int(self.rng.integers(self.n_worlds))
            kind, ep = self.episodes[w]
            grid = self.grids[w]
            body = (self.fixed_bodies[e] if self.fixed_bodies is not None else sample_bodies(st, 1, self.rng)[0])
            lim = (self.fixed_limits[e] if self.fixed_limits is not None else sample_limits(st, 1, self.rng)[0])
            lf, lr, hw = (float(x) for x in body)
            radius = math.hypot(max(lf, lr), hw)
            start, goal = self._start_goal(kind, ep, grid, radius, hw)
            if start is None:
                continue
            if self.expert_field == "pose":
                if filt == "xy":
                    fld = grid.field(goal, hw)
                    sij = grid.cell(start[:2])
                    c0 = float(fld[sij[1], sij[0]])
                    if c0 >= expert.REACHABLE_MAX:
                        continue
                pf = pose_field.PoseField(grid, self.sim.packed.args(), w, goal, body, lim,
                                          self.margin_m + pose_field.SLACK_M)
                if filt == "pose":
                    c0 = pf.value(start)
                    if c0 >= pose_field.REACHABLE_MAX:
                        continue
                self.fields[e] = pose_field.BLOCKED
                self.fields[e, :, : pf.ny, : pf.nx] = pf.values
                self.field_geo[e] = pf.geo
            else:
                fld = grid.field(goal, hw)
                sij = grid.cell(start[:2])
                c0 = float(fld[sij[1], sij[0]])
                if c0 >= expert.REACHABLE_MAX:
                    continue
                self.fields[e, : grid.ny, : grid.nx] = fld
                self.field_geo[e] = (grid.x0, grid.y0, grid.res_m, grid.nx, grid.ny)
            # Timeout: 3x the cost-to-go at v_max, at least 20 s, at most 100 s (BARN's).
            self.limit_steps[e] = int(np.clip(3.0 * c0 / lim[0] / DT_S + 100, 200, 1000))
            self.t[e] = 0
            self._sample_sensor(e)
            self.paths[e] = None
            if self.goal_mode == "path" or (self.goal_mode == "mixed" and self.rng.random() < 0.5):
                self._sample_path(e, grid, start, goal, hw)
            if self.teacher is not None:
                self.teacher.reset(e)
                self.lookahead_m[e] = self.rng.uniform(*self.lookahead_range_m)
            self.sim.reset([e], w, start[None], goal[None],
                           Body(lf, lr, 2.0 * hw, 0.4),
                           _limits(lim), self._crowd(w, start, goal, radius))
            return
        raise RuntimeError(f"could not sample a feasible episode in {2 * SAMPLE_TRIES} tries (stage too hard for its bodies?)")

    def _crowd(self, w: int, start: np.ndarray, goal: np.ndarray, radius_m: float):
        """The stage's moving obstacles for one episode in world ``w``: random walkers that start
        clear of the robot (its radius + 1 m) and of the goal; None in a static stage."""
        lo, hi = self.stage.pedestrians
        if hi == 0:
            return None
        from cerlp_vln.sim.pedestrians import PERSON_RADIUS_M, FreeGrid, random_walkers

        world = self.episodes[w][1].world
        if w not in self.walk_grids:           # the clearance grid is the costly part: once per world
            self.walk_grids[w] = FreeGrid(world, PERSON_RADIUS_M)
        n = int(self.rng.integers(lo, hi + 1))
        return random_walkers(world, n, self.rng, speed_mps=self.stage.pedestrian_speed_mps, legs=3,
                              keep_clear=[(start[0], start[1], radius_m + 1.0), (goal[0], goal[1], 0.6)],
                              grid=self.walk_grids[w]).with_behaviour(self.stage.pedestrian_behaviour)

    def people_ahead(self, periods: int) -> np.ndarray:
        """(n, periods, P, 3) where every env's people will be 1..periods control periods from now
        (the privileged expert's knowledge of their walks and of how they yield,
        ``CrowdBatch.ahead``); P = 0 when nobody walks."""
        s = self.sim
        if s.crowds.max_people == 0:
            return np.zeros((self.n_envs, 0, 0, 3))
        return np.ascontiguousarray(s.crowds.ahead(s.time_s, periods, DT_S))

    def _sample_path(self, e: int, grid, start: np.ndarray, goal: np.ndarray, hw: float) -> None:
        from cerlp_vln.grid_search import path_cells

        cells = path_cells(expert._step_cost(grid.esdf, hw, 0.3), grid.cell(start[:2]), grid.cell(goal), grid.res_m)
        path = np.array([goal]) if cells is None else (grid.x0, grid.y0) + cells * grid.res_m
        self.paths[e] = np.concatenate([path, [goal]])
        self.lookahead_m[e] = self.rng.uniform(*self.lookahead_range_m)

    def policy_goals(self, ids: np.ndarray | None = None) -> np.ndarray:
        """(k, 2) world-frame goals the policy is given: the goal, or the path's lookahead point."""
        ids = np.arange(self.n_envs) if ids is None else np.asarray(ids)
        goals = self.sim.goal[ids].copy()
        if self.goal_mode == "scan_path":
            return self.teacher.path_points(ids, self.sim.pose[ids], self.lookahead_m[ids], goals)
        if self.goal_mode != "final":
            for k, e in enumerate(ids):
                if self.paths[e] is not None:
                    goals[k] = lookahead_point(self.paths[e], self.sim.pose[e, :2], self.lookahead_m[e], 0.0)[0]
        return goals

    def _sample_sensor(self, e: int) -> None:
        mode = int(self.rng.choice(len(MODES), p=self.sensor_p)) if self.sensor_p[0] < 1.0 else 0
        self.sensor_mode[e] = mode
        if mode > 0:
            masks = camera_masks(self.lidar.beams)[MODES[mode]]
            self.sensor_seen[e] = masks[int(self.rng.integers(len(masks)))]
            self.sensor_scale[e] = 1.0 + self.rng.uniform(-1.0, 1.0) * self.sensors.scale_error

    def _start_goal(self, kind, ep, grid, radius, hw):
        r = self.rng
        if kind == "barn_like":
            start = np.array([r.uniform(-3.6, -0.9), r.uniform(1.0, 4.0), r.uniform(0.8, 2.3)])
            goal = np.array([r.uniform(-4.0, -0.5), r.uniform(10.5, 14.0)])
        elif kind in ("clutter", "rooms", "apartments"):
            x0, y0, x1, y1 = ep.world.bounds()
            lo, hi = np.array([x0 + 0.5, y0 + 0.5]), np.array([x1 - 0.5, y1 - 0.5])
            start = np.r_[r.uniform(lo, hi), r.uniform(-math.pi, math.pi)]
            goal = r.uniform(lo, hi)
            if np.hypot(*(goal - start[:2])) < (2.0 if kind == "rooms" else 3.0):
                return None, None
        else:
            start = ep.start + np.r_[r.uniform(-0.3, 0.3, 2), r.uniform(-0.4, 0.4)]
            goal = ep.goal + r.uniform(-0.3, 0.3, 2)
        if grid.clearance(start[:2]) <= radius + 0.05 or grid.clearance(goal) <= hw + 0.05:
            return None, None
        return start, goal

    # --- the VecEnv protocol ------------------------------------------------------------
    def reset(self, seed: int) -> Obs:
        self.rng = np.random.default_rng(seed)
        self.world_seed = seed * 100_003
        self._build()
        for e in range(self.n_envs):
            self._sample(e)
        self.d_prev = self.sim.dist.copy()
        obs = self._obs()
        if self.history > 1:
            self.hist = ScanHistory(self.n_envs, self.history, self.features.n_sectors)
            self.hist.reset(np.arange(self.n_envs), obs.ranges)
            obs = obs._replace(ranges=self.hist.frames.copy())
        return obs

    def _obs(self, ids: np.ndarray | None = None) -> Obs:
        s = self.sim
        ranges = s.ranges if ids is None else s.ranges[ids]
        if self.range_noise_m > 0:
            noisy = ranges + self.rng.normal(0.0, self.range_noise_m, ranges.shape).astype(np.float32)
            ranges = np.where(ranges >= self.lidar.range_max, self.lidar.range_max,
                              np.clip(noisy, self.lidar.range_min, self.lidar.range_max)).astype(np.float32)
        sl = slice(None) if ids is None else ids
        if self.sensor_p[0] < 1.0:
            ranges = degrade(ranges, self.sensor_mode[sl], self.sensor_seen[sl], self.sensor_scale[sl], self.sensors,
                             self.lidar.range_max, self.rng)
        pose, vel = s.pose[sl], s.vel[sl]
        body = np.stack([s.body[sl, 0], s.body[sl, 1], 0.5 * s.body[sl, 2]], axis=1).astype(np.float32)
        if self.teacher is not None:      # the teacher's map grows by what the student is given
            self.teacher.observe(np.arange(self.n_envs) if ids is None else ids, ranges, pose, vel, s.goal[sl],
                                 body, s.limits[sl])
        goal = self.policy_goals(ids)
        c, si = np.cos(pose[:, 2]), np.sin(pose[:, 2])
        d = goal - pose[:, :2]
        goal_base = np.stack([c * d[:, 0] + si * d[:, 1], -si * d[:, 0] + c * d[:, 1]], axis=1)
        return Obs(pool_sectors(ranges, s.grid, self.features), body,
                   state_features(goal_base, vel, s.limits[sl]))

    def commands(self, actions: np.ndarray) -> np.ndarray:
        """(n, 2) actions in [-1, 1] -> (n, 2) (v, w) the robot executes (as ``DclpPlanner``)."""
        desired = scale_action(actions, self.sim.limits, self.allow_reverse)
        return limit_command(desired, self.sim.vel, self.sim.limits, DT_S, self.allow_reverse)

    def step(self, actions: np.ndarray) -> StepResult:
        cmd = self.commands(actions)
        res = self.sim.step(cmd[:, 0], cmd[:, 1])
        self.hit_person = res.collided_person.copy()     # this step's collisions with people (before resets)
        reward, terminated, reached = dclp_reward(self.d_prev, res.dist_to_goal, res.collided)
        if self.proximity_penalty > 0:
            clear = footprint_clearance(self.sim.ranges, self.sim.beam_c, self.sim.beam_s, self.sim.body)
            graze = np.clip(1.0 - clear / self.proximity_margin_m, 0.0, 1.0) * ~terminated
            reward = (reward - self.proximity_penalty * graze).astype(np.float32)
        self.t += 1
        truncated = (self.t >= self.limit_steps) & ~terminated
        obs = self._obs()
        if self.history > 1:
            obs = obs._replace(ranges=self.hist.push(obs.ranges))
        final_obs = obs
        done = terminated | truncated
        if self._pending:                 # new stage: every episode restarts in the new worlds
            truncated = truncated | ~terminated
            done[:] = True
        if done.any():
            final_obs = Obs(*(a.copy() for a in obs))
            if self._pending:
                self._build()
            for e in np.flatnonzero(done):
                self._sample(int(e))
            ids = np.flatnonzero(done)
            new = self._obs(ids)
            if self.history > 1:               # a new episode's memory holds only its first scan
                self.hist.reset(ids, new.ranges)
                new = new._replace(ranges=self.hist.frames[ids].copy())
            for a, b in zip(obs, new):
                a[ids] = b
        self.d_prev = self.sim.dist.copy()
        return StepResult(obs, reward, terminated, truncated, final_obs, reached)

    # --- the privileged expert ------------------------------------------------------------
    def expert_actions(self) -> np.ndarray:
        """(n, 2) the expert's action in [-1, 1] for the current state of every env."""
        s = self.sim
        horizon = np.clip(np.ceil((1.2 * s.limits[:, 0] / s.limits[:, 2] + 1.5) / DT_S), 15, 40).astype(np.int64)
        out = np.zeros((self.n_envs, 2))
        if self.expert_field == "dwa":
            out = self.teacher.actions()
        elif self.expert_field == "pose" or len(self.expert_holds):
            fields, geo = self.fields, self.field_geo
            if self.expert_field == "xy":            # the point field as one heading
                fields, geo = fields[:, None], np.pad(geo, ((0, 0), (0, 1)))
            expert.expert_commands_v2(s.pose, s.vel, s.goal, s.body, s.limits, s.env_world, fields, geo,
                                      V_FRACS, W_FRACS, horizon, self.expert_holds, DT_S, self.margin_m, 0.3,
                                      *s.packed.args(), self.people_ahead(PEOPLE_AHEAD), out)
        else:
            if s.crowds.max_people:
                raise ValueError("moving obstacles need the v2 expert (expert_field: pose, or expert_holds)")
            expert.expert_commands(s.pose, s.vel, s.goal, s.body, s.limits, s.env_world, self.fields, self.field_geo,
                                   V_FRACS, W_FRACS, horizon, DT_S, self.margin_m, 0.3, *s.packed.args(), out)
        a = out / s.limits[:, :2]
        if not self.allow_reverse:
            a[:, 0] = 2.0 * a[:, 0] - 1.0
        return np.clip(a, -1.0, 1.0).astype(np.float32)


def footprint_clearance(ranges: np.ndarray, beam_c: np.ndarray, beam_s: np.ndarray, body: np.ndarray) -> np.ndarray:
    """(n,) distance (m) from each robot's rectangle to its nearest lidar return (lidar at the drive
    centre facing forward, as ``JACKAL_LIDAR``); body (n, 3) [L_front, L_rear, W] as ``BatchedWorld``."""
    x, y = ranges * beam_c, ranges * beam_s
    ex = np.maximum(np.maximum(x - body[:, :1], -body[:, 1:2] - x), 0.0)
    ey = np.maximum(np.abs(y) - 0.5 * body[:, 2:3], 0.0)
    return np.hypot(ex, ey).min(axis=1)


def _limits(lim: np.ndarray):
    from cerlp_vln.embodiment import Limits
    return Limits(float(lim[0]), float(lim[1]), float(lim[2]), float(lim[3]))
