"""The transport-agnostic tick: camera frames + odometry (+ lidar) -> velocity command.

The episode runner (simulation) and the ROS node (a robot) both drive a ``Navigator``; it
knows nothing of how frames arrive. One tick, as DESIGN.md draws it:

    RGB -> depth model -> relative inverse depth -> scale correction -> metric depth
        -> visual-to-scan (+ lidar, fused by min) -> local planner -> (v, w)
    RGB -> region scorer -> the paper's rules -> goal in the world frame; stop rule -> reached

The high level runs at its own, slower rate; the local planner every tick on the latest goal.
Whatever goes wrong inside a tick, the command is finite and within the limits, and zero when
there is no goal, the goal is reached, or the planner failed.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from cerlp_vln.embodiment import Embodiment
from cerlp_vln.geometry import lookahead_point, se2_to_base, se2_to_world
from cerlp_vln.perception.scale import ScaleCorrection
from cerlp_vln.perception.visual_to_scan import VisualToScan
from cerlp_vln.planning.base import LocalPlanner, PlannerInput
from cerlp_vln.planning.command import rotation_shim, safe_command
from cerlp_vln.scan import Scan, clear_goal_base
from cerlp_vln.vln.explore import seen_from_m
from cerlp_vln.vln.stop import Approach

if TYPE_CHECKING:
    from cerlp_vln.planning.safety import SafetyLayer, SafetyStatus
    from cerlp_vln.vln.high_level import HighLevelPlanner, HighLevelStep


@dataclass
class TickInput:
    """What the robot (or the simulator) delivers for one tick."""

    time_s: float
    pose_world: np.ndarray                     # (3,) odometry x, y, yaw
    velocity: tuple[float, float]              # measured (v m/s, w rad/s)
    rgb: dict[str, np.ndarray] = field(default_factory=dict)        # camera -> (H, W, 3) uint8 RGB
    depth_m: dict[str, np.ndarray] = field(default_factory=dict)    # camera -> metric depth, when known
    segmentation: dict[str, np.ndarray] = field(default_factory=dict)  # simulation only (oracle scorer)
    lidar: Scan | None = None


@dataclass(frozen=True)
class FrameNeeds:
    """What one camera's frame must hold on a tick: a simulator renders only that."""

    rgb: bool = False
    depth: bool = False
    segmentation: bool = False


@dataclass(frozen=True)
class DecisionTiming:
    """When a high-level decision takes effect (ours; the paper's loop waits for each one).

    lockstep: the tick that asks for a decision waits for it and applies it at once (what every
        evaluation did before; rows do not depend on the machine).
    async: the tick asks and goes on with the goal it has; the decision is applied by the first
        tick at or after ``latency_s`` (None: the decision's measured wall time) past the time of
        the frames it was taken from, so a slow model's cost on the robot's behaviour can be
        measured in simulation. One older than ``max_age_s`` by then is dropped (and said), and a
        new one is asked for at once.
    """

    mode: str = field(default="lockstep", metadata={"choices": ("lockstep", "async")})
    latency_s: float | None = field(default=None, metadata={"min": 0.0, "max": 60.0})
    max_age_s: float = field(default=2.0, metadata={"min": 0.0, "exclusive_min": True, "max": 600.0})


@dataclass(frozen=True)
class _Pending:
    """A decision taken (async) and not yet applied: what it was taken from, and when it arrives."""

    step: "HighLevelStep"
    pose_world: np.ndarray
    scan: Scan
    taken_s: float
    arrives_s: float


@dataclass
class TickOutput:
    cmd: tuple[float, float]
    scan: Scan
    goal_world: np.ndarray | None
    reached: bool
    high_level: "HighLevelStep | None"          # set on ticks where the high level decided
    depth_m: dict[str, np.ndarray]
    timings_ms: dict[str, float]
    status: str = "ok"
    safety: "SafetyStatus | None" = None        # what the safety layer did to the planner's command
    # The virtual scan as the sensors gave it, before the episode map filled its blind part in
    # (``scan`` is what the planner got): logs keep this one, so ``replay --rescore`` rebuilds the map
    # the navigator built. None: the same as ``scan``.
    sensor_scan: Scan | None = None
    target: str = ""    # the target sought, "chair" or for an errand "2/3 sofa" ("" outside VLN mode)
    # async decisions: how old the decision applied on this tick was (s), or what became of it
    decision_age_s: float | None = None
    decision_note: str = ""


class Navigator:
    """One robot's pipeline.

    Args:
        depth_model: RGB -> relative inverse depth (``perception.depth``); None when metric depth
            arrives with the frame (an RGB-D camera), which is then used as is.
        corrections: per camera (s1, s2) of the depth model, from ``cerlp-vln calibrate``.
        high_level: the VLN planner (None: point-to-point, ``set_goal_world``).
        decision_period_s: time between high-level decisions.
        goal_tolerance_m: point-to-point goals count as reached within this distance.
        safety: the safety layer between the planner and the motors (None: the planner's command as is).
        decisions: when a high-level decision takes effect (``DecisionTiming``: lockstep by default).
        worker: with ``decisions.mode`` async, an ``app.decision_worker.DecisionWorker`` of the high
            level: decisions then run beside the tick in real time and are applied as they finish.
    """

    def __init__(self, embodiment: Embodiment, planner: LocalPlanner, depth_model: Any = None,
                 corrections: dict[str, ScaleCorrection] | None = None, high_level: "HighLevelPlanner | None" = None,
                 decision_period_s: float = 1.0, control_period_s: float = 0.1, goal_tolerance_m: float = 0.3,
                 safety: "SafetyLayer | None" = None, decisions: DecisionTiming = DecisionTiming(), worker=None):
        self.embodiment = embodiment
        self.planner = planner
        self.depth_model = depth_model
        self.corrections = corrections or {}
        if depth_model is not None:
            missing = [c.name for c in embodiment.cameras if c.name not in self.corrections]
            if missing:
                raise ValueError(f"no scale correction for camera(s) {missing}: run `cerlp-vln calibrate`")
        self.high_level = high_level
        self.decision_period_s = decision_period_s
        self.control_period_s = control_period_s
        self.goal_tolerance_m = goal_tolerance_m
        self.safety = safety
        self.decisions = decisions
        self.worker = worker if decisions.mode == "async" else None
        self._pending: _Pending | None = None       # an async decision on its way
        self._generation = 0                        # counts tasks: a worker's decision for an older one is dropped
        self.v2s = VisualToScan(embodiment)
        self.goal_world: np.ndarray | None = None
        self.reached = False
        self._vln = False  # VLN mode (an instruction is active) vs point-to-point (set_goal_world)
        self._next_decision_s = -math.inf
        self.path_world: np.ndarray | None = None   # the high level's path to a frontier (explore)
        self._hold = False      # the last decision said stand still (stop.hold_m)
        self._seen_from: np.ndarray | None = None    # per scan bin, for the planner's map (seen_from_m)

    @property
    def high_level(self) -> "HighLevelPlanner | None":
        return self._high_level

    @high_level.setter
    def high_level(self, high_level: "HighLevelPlanner | None") -> None:
        """A new high level brings its own stop config, so the approach after a stop follows it."""
        self._high_level = high_level
        # Driving on after the stop rule fired (stop.approach_m); None without a high level.
        self._approach = Approach(high_level.cfg.stop, self.embodiment.body.l_front) if high_level is not None else None

    def _new_task(self, goal_world: np.ndarray | None, vln: bool) -> None:
        """Forget the last goal, stop and decision: a new goal, instruction or errand target follows."""
        self.goal_world = goal_world
        self.path_world = None
        self.reached = False
        self._vln = vln
        self._next_decision_s = -math.inf
        if self._approach is not None:
            self._approach.reset()
        self._hold = False
        self._pending = None
        self._generation += 1

    def reset(self) -> None:
        self.planner.reset()
        self._new_task(None, False)
        if self.high_level is not None:
            self.high_level.reset()
        if self.safety is not None:
            self.safety.reset()

    def set_goal_world(self, goal_xy: np.ndarray) -> None:
        """Point-to-point mode: drive to this world-frame goal (ends VLN mode: the high level stops deciding)."""
        self._new_task(np.asarray(goal_xy, dtype=float).reshape(2), False)

    def set_instruction(self, instruction: str):
        """VLN mode: a new instruction (needs a high-level planner); returns its targets, in order.
        One that is not understood raises before anything changes: the robot keeps its task."""
        if self.high_level is None:
            raise ValueError("this navigator has no high-level planner (VLN mode)")
        targets = self.high_level.set_instruction(instruction)
        self._new_task(None, True)
        return targets

    def next_target(self):
        """After the stop of a target (``reached``): on to the instruction's next one, keeping the
        episode map; returns it, or None (nothing changes) when that was the last."""
        if self.high_level is None or not self._vln:
            return None
        target = self.high_level.next_target()
        if target is not None:
            self._new_task(None, True)
        return target

    @property
    def target_progress(self) -> tuple[int, int]:
        """(k, n): target k (1-based) of the instruction's n is sought now; (0, 0) without one."""
        hl = self.high_level
        if hl is None or not self._vln or not hl.targets:
            return 0, 0
        return min(hl.leg + 1, len(hl.targets)), len(hl.targets)

    @property
    def target_label(self) -> str:
        """The target sought now for a status line: "chair", or "2/3 sofa" on an errand."""
        k, n = self.target_progress
        if n == 0 or self.high_level.target is None:
            return ""
        return self.high_level.target.text if n == 1 else f"{k}/{n} {self.high_level.target.text}"

    def set_camera_intrinsics(self, name: str, intrinsics) -> None:
        """Replace one camera's intrinsics (a robot's ``camera_info`` overrides the configured ones)."""
        cams = tuple(dataclasses.replace(c, intrinsics=intrinsics) if c.name == name else c
                     for c in self.embodiment.cameras)
        self.embodiment = dataclasses.replace(self.embodiment, cameras=cams)
        self.v2s.embodiment = self.embodiment  # its ray cache is keyed by the whole Camera: no stale rays

    def _clear_goal(self, goal_world: np.ndarray, pose_world: np.ndarray, scan: Scan) -> np.ndarray:
        clearance = self.high_level.cfg.goal_clearance_m
        if clearance <= 0:
            return goal_world
        return se2_to_world(pose_world, clear_goal_base(se2_to_base(pose_world, goal_world), scan, clearance,
                                                        min_m=self.high_level.cfg.goal_min_m))

    def decision_due(self, time_s: float) -> bool:
        """Whether a tick at ``time_s`` runs the high level (a simulator renders segmentation only then)."""
        return (self.high_level is not None and self._vln and not self.reached and not self._approach.active
                and self._pending is None and not (self.worker is not None and self.worker.busy)
                and time_s >= self._next_decision_s)

    def _start_approach(self, inp: "TickInput", scan: Scan) -> bool:
        """After the stop rule fired: drive on to the approach's goal (``vln.stop.Approach``). False
        when the option is off or there is no room to approach (then the stop stands)."""
        goal = self._approach.start(inp.pose_world, scan, inp.time_s)
        if goal is None:
            return False
        self.goal_world, self.path_world = goal, None
        return True

    @property
    def depth_reads_rgb(self) -> bool:
        """Whether the depth model looks at the image (a real one does; the simulated one reads
        only the renderer's depth and says so with ``needs_rgb = False``)."""
        return self.depth_model is not None and getattr(self.depth_model, "needs_rgb", True)

    def frame_needs(self, time_s: float) -> dict[str, FrameNeeds]:
        """Per camera, what a tick at ``time_s`` reads: depth for the scan on every tick, RGB where
        the depth model reads it and for the high level's cameras when a decision is due, the
        segmentation (the oracle's input, logged with the decision) of those cameras then too."""
        decide = self.decision_due(time_s)
        # The cameras the high level scores (the policy explore: every one) when a decision is due.
        hl_cams = {c.name for c in self.high_level.cameras} if decide else set()
        rgb_all = self.depth_reads_rgb
        rgb_hl = decide and self.high_level.scorer.reads_rgb   # the oracle reads the segmentation only
        return {c.name: FrameNeeds(rgb=rgb_all or (rgb_hl and c.name in hl_cams), depth=True,
                                   segmentation=c.name in hl_cams) for c in self.embodiment.cameras}

    def metric_depths(self, inp: TickInput) -> dict[str, np.ndarray]:
        """Per camera metric depth: the depth model + its scale correction, or the given depth."""
        out = {}
        reads_rgb = self.depth_reads_rgb
        if self.depth_model is None:
            return {c.name: inp.depth_m[c.name] for c in self.embodiment.cameras if c.name in inp.depth_m}
        cams = [c.name for c in self.embodiment.cameras if c.name in (inp.rgb if reads_rgb else inp.depth_m)]
        if reads_rgb and hasattr(self.depth_model, "many"):     # every camera's image in one call
            rels = self.depth_model.many([inp.rgb[n] for n in cams])
        else:
            rels = [self.depth_model(inp.rgb.get(n) if reads_rgb else None, depth_m=inp.depth_m.get(n), camera=n)
                    for n in cams]
        for name, rel in zip(cams, rels):
            out[name] = self.corrections[name].metric_depth(rel)
        return out

    def tick(self, inp: TickInput) -> TickOutput:
        timings: dict[str, float] = {}
        t0 = time.perf_counter()
        depths = self.metric_depths(inp)
        t1 = time.perf_counter()
        scan = self.v2s(depths, inp.lidar)
        t2 = time.perf_counter()
        timings["depth"], timings["visual_to_scan"] = (t1 - t0) * 1e3, (t2 - t1) * 1e3
        hl_step = None
        sensor_scan = scan
        if self.high_level is not None and self._vln and not self.reached:
            scan = self.high_level.observe(scan, inp.pose_world)   # the episode map (explore), every tick
        age, note = None, ""
        if self.decision_due(inp.time_s):
            hl_step = self._decide(inp, scan, depths)
            timings["high_level"] = (time.perf_counter() - t2) * 1e3
        elif self._pending is not None:
            if self._pending.step is None:
                hl_step = self._finished(inp)
            if self._pending is not None and inp.time_s >= self._pending.arrives_s - 1e-9:
                age, note = self._arrive(inp, scan)
        if (self._approach is not None and self._approach.active and not self.reached
                and self._approach.done(inp.pose_world, self.goal_world, scan, inp.velocity, inp.time_s)):
            self.reached = True           # the approach after the stop is over: now it counts
        if self.path_world is not None and self._vln:
            # Follow the A* path (to a frontier, or a routed goal): the local planner gets a reachable point on it.
            self.goal_world = lookahead_point(self.path_world, inp.pose_world,
                                              self.high_level.cfg.explore.lookahead_m)[0]
        t3 = time.perf_counter()
        cmd, status, safety = (0.0, 0.0), "ok", None
        if self.goal_world is None:
            status = "no goal"
        elif self.reached:
            status = "reached"
        elif self._hold and self._vln:
            status = "holding"      # the stop rule confirms a target within reach: stand
        else:
            goal_base = se2_to_base(inp.pose_world, self.goal_world)
            if not self._vln and float(np.hypot(*goal_base)) < self.goal_tolerance_m:
                self.reached, status = True, "reached"
            else:
                lim = self.embodiment.limits
                turn = self._turn_to_goal(goal_base)
                if turn is not None:
                    cmd = turn
                else:
                    pin = PlannerInput(scan, goal_base, float(inp.velocity[0]), float(inp.velocity[1]),
                                       self.embodiment.body, lim, self.control_period_s, np.asarray(inp.pose_world),
                                       self._scan_seen_from(scan))
                    cmd = safe_command(self.planner.command(pin), lim.v_max, lim.w_max)
                timings["planner"] = (time.perf_counter() - t3) * 1e3
                if self.safety is not None:
                    t4 = time.perf_counter()
                    cmd, safety = self._safe(cmd, scan, inp)
                    timings["safety"] = (time.perf_counter() - t4) * 1e3
                    status = "recovering" if safety.recovering else status
        if status in ("no goal", "reached", "holding") and self.safety is not None:
            self.safety.reset_recovery()   # nothing to recover from
        timings.setdefault("planner", (time.perf_counter() - t3) * 1e3)
        return TickOutput(cmd, scan, self.goal_world, self.reached, hl_step, depths, timings, status, safety,
                          sensor_scan, self.target_label, age, note)

    def _decide(self, inp: TickInput, scan: Scan, depths: dict[str, np.ndarray]) -> "HighLevelStep | None":
        """A decision from this tick's frames: applied now (lockstep), or sent on its way (async)."""
        cam = self.high_level.camera.name
        # The views to score: the images, or for a scorer that reads none (the oracle) the segmentations.
        views = inp.rgb if self.high_level.scorer.reads_rgb else {n: inp.rgb.get(n) for n in inp.segmentation}
        if cam not in views:
            return None
        self._next_decision_s = inp.time_s + self.decision_period_s - 1e-9
        if self.worker is not None:     # real time: beside the tick, picked up when it finishes (_finished)
            self.worker.submit(self._generation, views, inp.pose_world, inp.segmentation, scan, depths)
            self._pending = _Pending(None, np.array(inp.pose_world, dtype=float), scan, inp.time_s, math.inf)
            return None
        t0 = time.perf_counter()
        hl_step = self.high_level.step_views(views, inp.pose_world, inp.segmentation, scan, depths)
        latency = 0.0
        if self.decisions.mode == "async":
            latency = self.decisions.latency_s if self.decisions.latency_s is not None else time.perf_counter() - t0
        if latency <= 0.0:       # lockstep (or async with no latency: the same)
            self._apply(hl_step, inp.pose_world, scan, inp, scan)
        else:
            self._pending = _Pending(hl_step, np.array(inp.pose_world, dtype=float), scan, inp.time_s,
                                     inp.time_s + latency)
        return hl_step

    def _finished(self, inp: TickInput) -> "HighLevelStep | None":
        """The worker's decision, if it has finished: due now (what it raised is raised here, so the
        tick fails and the robot stops)."""
        done = self.worker.poll()
        if done is None or done.generation != self._generation:
            return None                 # still deciding, or decided for a task that is no more
        if done.error is not None:
            self._pending = None
            raise done.error
        self._pending = dataclasses.replace(self._pending, step=done.step, arrives_s=inp.time_s)
        return done.step

    def _arrive(self, inp: TickInput, scan: Scan) -> tuple[float, str]:
        """The async decision on its way arrives: applied if still fresh, else dropped (and a new one
        asked for at once). Returns its age and what became of it."""
        p, self._pending = self._pending, None
        age = inp.time_s - p.taken_s
        if age > self.decisions.max_age_s:
            self._next_decision_s = -math.inf
            return age, f"decision of {age:.2f} s ago dropped (older than {self.decisions.max_age_s:g} s)"
        self._apply(p.step, p.pose_world, p.scan, inp, scan)
        return age, "applied"

    def _apply(self, hl_step: "HighLevelStep", decided_pose: np.ndarray, decided_scan: Scan, inp: TickInput,
               scan: Scan) -> None:
        """Take a decision's goal, path, hold and stop. Its goal is in the world frame and was cleared
        against the scan it was decided on, from the pose it was decided at; the route to it and the
        approach after a stop start from where the robot is now."""
        self.path_world = hl_step.path_world
        self._hold = hl_step.hold
        if self.path_world is None:
            self.goal_world = self._clear_goal(hl_step.goal_world, decided_pose, decided_scan)
            self.path_world = self.high_level.route(inp.pose_world, self.goal_world)
        self.reached = hl_step.reached and not self._start_approach(inp, scan)

    def _scan_seen_from(self, scan: Scan) -> np.ndarray | None:
        """Per bin of the planner's scan, how far along it no camera sees the scan's lowest height
        (a map is cleared only beyond it); None for a robot whose lidar sees every bin."""
        emb = self.embodiment
        if emb.lidar is not None or not emb.cameras:
            return None
        if self._seen_from is None or len(self._seen_from) != scan.grid.bins:
            self._seen_from = seen_from_m(scan.grid.angles(), emb.cameras, emb.scan.h_min, scan.range_max)
        return self._seen_from

    def _turn_to_goal(self, goal_base: np.ndarray) -> tuple[float, float] | None:
        """(0, w) towards a VLN goal more than ``rotate_to_goal_deg`` off the heading, else None (the
        local planner drives). The safety layer still checks the turn."""
        if not self._vln or self.high_level is None:
            return None
        return rotation_shim(goal_base, math.radians(self.high_level.cfg.rotate_to_goal_deg),
                             self.embodiment.limits.w_max)

    def _safe(self, cmd: tuple[float, float], scan: Scan, inp: TickInput):
        """The safety layer on the planner's command; a finished recovery asks the high level again."""
        cmd, safety = self.safety.filter(cmd, scan, inp.velocity, inp.time_s, self.control_period_s)
        if safety.recovered and self._vln:
            self._next_decision_s = -math.inf   # blocked where it was heading: let the high level choose again
        return cmd, safety
