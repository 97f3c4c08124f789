"""The high-level planner of one episode: instruction -> per decision, scores -> goal, reached.

Composes a ``RegionScorer``, the camera's region headings, a policy (the paper's rules by
default) and the stop (``vln/stop.py``: the paper's rule and the gates of ours). The app calls ``step`` at ``decision_rate_hz`` and hands the
world-frame goal to the local planner every tick in between.
"""

from __future__ import annotations

import threading
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from cerlp_vln.embodiment import Camera
from cerlp_vln.errors import InputError
from cerlp_vln.scan import Scan
from cerlp_vln.vln.config import VlnConfig
from cerlp_vln.vln.explore import EpisodeMemory, side_command
from cerlp_vln.vln.instruction import Target, parse_targets
from cerlp_vln.vln.prompts import PromptSet, load_prompts
from cerlp_vln.vln.rules import HighLevelCommand, make_policy, region_headings_rad
from cerlp_vln.vln.scorer import RegionScorer, RegionScores, make_scorer
from cerlp_vln.vln.stop import StopJudge


@dataclass(frozen=True)
class HighLevelStep:
    """One decision: the command (base frame at decision time), its goal in the world frame,
    whether the stop rule fired, and the scores with their label (print it: it says when the
    scores are privileged or from random weights). The policy ``explore`` also gives every
    camera's scores, the A* path to a chosen frontier (the navigator follows it) and the
    frontiers it chose from."""

    command: HighLevelCommand
    goal_world: np.ndarray   # (2,) m
    reached: bool
    scores: RegionScores     # the front (configured) camera's
    policy: str
    views: dict[str, RegionScores] = field(default_factory=dict)   # camera -> scores (explore)
    path_world: np.ndarray | None = None    # (k, 2) path to the goal (rules "frontier", "inspect")
    frontiers: tuple = ()                   # mapping.frontiers.Frontier, reachable ones
    hold: bool = False                      # stand still until the next decision (stop.hold_m)


class HighLevelPlanner:
    """Scorer + region headings + policy + stop rule; the ``explore`` policy scores every camera
    in ``cameras`` (the configured one first) and keeps the episode's map (``observe``)."""

    def __init__(self, cfg: VlnConfig, camera: Camera, scorer: RegionScorer, prompts: PromptSet | None = None,
                 cameras: tuple[Camera, ...] = (), body_width_m: float = 0.5, all_beams_seen: bool = False,
                 floor_h_m: float = 0.0):
        self.cfg = cfg
        self.camera = camera
        self.scorer = scorer
        self.prompts = prompts if prompts is not None else load_prompts(cfg.prompts)
        self.headings_rad = region_headings_rad(camera)
        self.policy = make_policy(cfg.policy if cfg.policy != "explore" else "paper", cfg.rules, cfg.look_around)
        self.stop = StopJudge(cfg.stop, camera, cfg.rules.s_turn)
        self.targets: tuple[Target, ...] = ()   # the instruction's, in order
        self.leg = 0                            # the index of the one sought now
        self.seen_ahead = np.zeros(0)           # per target: its best score while an earlier one was sought
        others = tuple(c for c in cameras if c.name != camera.name)
        # The cameras each decision scores: the configured one, and with ``explore`` every other.
        self.cameras = (camera, *others) if cfg.policy == "explore" else (camera,)
        self._headings = {c.name: region_headings_rad(c) for c in self.cameras}
        self.memory = (EpisodeMemory(cfg.explore, body_width_m, self.cameras, all_beams_seen, floor_h_m)
                       if cfg.policy == "explore" else None)
        # A decision may run in a thread of its own (app/decision_worker.py): it holds this lock while it
        # reads and writes the map; the tick never waits on it (``observe`` keeps its scans for later).
        self._map_lock = threading.RLock()
        self._backlog: deque = deque(maxlen=100)    # (scan, pose) the tick could not integrate yet

    @property
    def policy_name(self) -> str:
        return self.cfg.policy

    @classmethod
    def from_config(cls, cfg: VlnConfig, camera: Camera, **scorer_kwargs: object) -> "HighLevelPlanner":
        """Build the configured scorer (``make_scorer(cfg.scorer, ...)``); kwargs override its config."""
        prompts = load_prompts(cfg.prompts)
        kwargs = cfg.scorer_kwargs()
        if "prompts" in kwargs:
            kwargs["prompts"] = prompts
        kwargs.update(scorer_kwargs)
        return cls(cfg, camera, make_scorer(cfg.scorer, **kwargs), prompts)

    @property
    def target(self) -> Target | None:
        """The target sought now (None before an instruction)."""
        return self.targets[self.leg] if self.leg < len(self.targets) else None

    def set_instruction(self, instruction: str) -> tuple[Target, ...]:
        """Parse a new instruction into its targets, in order (``parse_targets``: free text only for
        a scorer that reads images); the policy, the stop rule and the map start afresh."""
        targets = parse_targets(instruction, self.prompts, free_text=self.scorer.reads_rgb)  # raises first
        with self._map_lock:
            self.targets = targets
            self.reset()
        return self.targets

    def reset(self) -> None:
        with self._map_lock:
            self.leg = 0
            self.seen_ahead = np.zeros(len(self.targets))
            self.policy.reset()
            self.stop.reset()
            self._backlog.clear()
            if self.memory is not None:
                self.memory.reset(max(1, len(self.targets)))

    def next_target(self) -> Target | None:
        """After a target's stop: the next one (None, and nothing changes, when that was the last).
        The episode map and every target's value map are kept (what was seen on the way counts);
        the policy and the stop rule start afresh."""
        if self.leg + 1 >= len(self.targets):
            return None
        with self._map_lock:
            self.leg += 1
            self.policy.reset()
            self.stop.reset()
            if self.memory is not None:
                self.memory.next_leg(self.leg)
        return self.target

    def map_view(self, step: HighLevelStep):
        """The episode maps after ``step`` as a ``mapping.view.MapView`` (None without a map)."""
        if self.memory is None or self.memory.grid is None:
            return None
        from cerlp_vln.mapping.view import map_view

        fr = np.array([f.goal_xy for f in step.frontiers]).reshape(-1, 2)
        goal = step.goal_world if step.command.rule in ("frontier", "inspect") else None
        return map_view(self.memory.grid, self.memory.values.value, fr, goal, step.path_world)

    def observe(self, scan: Scan, pose_world: np.ndarray) -> Scan:
        """Every tick: the fused scan into the episode map (a no-op without one); returns the scan
        for the local planner, its blind bearings filled from the map (``explore.blind_fill_m``)."""
        if self.memory is None:
            return scan
        if not self._map_lock.acquire(blocking=False):    # a decision holds the map: later, unfilled now
            self._backlog.append((scan, np.array(pose_world, dtype=float)))
            return scan
        try:
            while self._backlog:
                self.memory.observe(*self._backlog.popleft())
            self.memory.observe(scan, pose_world)
            return self.memory.fill_blind(scan, pose_world)
        finally:
            self._map_lock.release()

    def route(self, pose_world: np.ndarray, goal_world: np.ndarray) -> np.ndarray | None:
        """The A* path to a goal the rules set (``explore.route_goals``), or None: drive to the goal itself."""
        return None if self.memory is None else self.memory.route(pose_world, goal_world)

    def step(self, rgb: np.ndarray, pose_world: np.ndarray, segmentation: np.ndarray | None = None,
             scan: Scan | None = None) -> HighLevelStep:
        """One decision from the configured camera's image and the robot pose (x, y, yaw) in the world frame."""
        return self.step_views({self.camera.name: rgb}, pose_world,
                               {} if segmentation is None else {self.camera.name: segmentation}, scan)

    def step_views(self, rgb: dict[str, np.ndarray], pose_world: np.ndarray,
                   segmentation: dict[str, np.ndarray] | None = None, scan: Scan | None = None,
                   depth_m: dict[str, np.ndarray] | None = None) -> HighLevelStep:
        """One decision from the images of ``self.cameras`` (those present; the configured one
        must be), all scored in one scorer call. An image may be None for a scorer that reads
        none (``reads_rgb`` False: the oracle scores the segmentation)."""
        if self.target is None:
            raise RuntimeError("set_instruction() before step()")
        segmentation = segmentation or {}
        names = [c.name for c in self.cameras if c.name in rgb]
        if self.camera.name not in names:
            raise InputError(f"no image of the high-level camera {self.camera.name!r} (have: {sorted(rgb)})")
        images, segs = [rgb[n] for n in names], [segmentation.get(n) for n in names]
        # names[0] is the configured camera: the stop's gates score views made from its image.
        extra = self.stop.extra_views(images[0], segs[0], (depth_m or {}).get(self.camera.name))
        images += [im for im, _ in extra]
        segs += [sg for _, sg in extra]
        later = self.targets[self.leg + 1:] if self.memory is not None and scan is not None else ()
        scored, *ahead = self.scorer.score_targets(images, (self.target, *later), segs)   # the slow part: unlocked
        with self._map_lock:
            return self._decide(scored[:len(names)], scored[len(names):], ahead, names, pose_world, scan)

    def _decide(self, scored: list[RegionScores], extra: list[RegionScores], ahead: list, names: list[str],
                pose_world: np.ndarray, scan: Scan | None) -> HighLevelStep:
        """The rules, the stop and the map's part of a decision, from its scores."""
        views = dict(zip(names, scored))
        front = views[self.camera.name]
        cmd = self.policy.decide(front.scores, self.headings_rad)
        verdict = self.stop.judge(cmd, extra, scan)
        reached = verdict.reached
        if self.memory is not None and scan is not None:
            self._remember(views, pose_world, scan)
            for k, sc in enumerate(ahead, start=self.leg + 1):   # the later targets' value maps
                seen = dict(zip(names, sc))
                self._remember(seen, pose_world, scan, k)
                self.seen_ahead[k] = max(self.seen_ahead[k], max(float(v.scores.max()) for v in seen.values()))
        if self.memory is None or cmd.rule != "explore":
            # The paper's decision, exactly, whenever its rules see the target (S_max > s_turn).
            goal = cmd.goal_world(pose_world)
            if self.memory is not None:
                self.memory.sighted(goal)
            return HighLevelStep(cmd, goal, reached, front, self.cfg.policy, views, hold=verdict.hold)
        return self._explore(cmd, views, pose_world, scan, reached)

    def _remember(self, views: dict[str, RegionScores], pose_world: np.ndarray, scan: Scan,
                  leg: int | None = None) -> None:
        """Every decision, whatever decides it: every camera's scores into the value map of target
        ``leg`` (None: the one sought now) (VLFM writes each step; a sighting the front camera's
        rules acted on is then not forgotten)."""
        if self.memory.grid is None:
            self.memory.observe(scan, pose_world)
        for name, sc in views.items():
            self.memory.write_scores(name, sc.scores, pose_world, scan, leg)

    def _explore(self, cmd: HighLevelCommand, views: dict[str, RegionScores], pose_world: np.ndarray,
                 scan: Scan | None, reached: bool) -> HighLevelStep:
        mem = self.memory
        if mem.grid is None:   # no map without a scan (a bare image stream): the paper's step
            return HighLevelStep(cmd, cmd.goal_world(pose_world), reached, views[self.camera.name],
                                 self.cfg.policy, views)
        front = views[self.camera.name]
        if mem.cfg.side_cameras:
            sides = [(views[n].scores.max(), n) for n in views if n != self.camera.name]
            for _, name in sorted(sides, reverse=True):
                side = side_command(views[name].scores, self._headings[name], self.cfg.rules)
                if side is not None:
                    goal = side.goal_world(pose_world)
                    mem.sighted(goal)
                    return HighLevelStep(side, goal, reached, front, "explore", views)
        recall = mem.recall(pose_world, cmd)
        if recall is not None:
            return HighLevelStep(recall, recall.goal_world(pose_world), reached, front, "explore", views)
        choice = mem.choose(pose_world, cmd, self.cfg.rules)
        return HighLevelStep(choice.command, choice.goal_world, reached, front, "explore", views,
                             choice.path_world, choice.frontiers)
