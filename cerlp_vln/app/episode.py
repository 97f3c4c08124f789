"""One VLN episode in the embedded simulator: a seeded MuJoCo scene (a room or an apartment,
``sim/scenes.py``), a 2D world for motion and collisions, the Navigator in the loop at 10 Hz of
simulated time, everything recorded.

Outcomes: ``reached`` (the stop rule fired with some part of an object of the named class
within ``reach_m`` and ``facing_deg`` of the heading: ``judge_stop``), ``wrong_object`` (it
fired anywhere else), ``collision``, ``timeout``. An errand ("find a chair, then a sofa") goes on
to the next target after each stop judged ``reached``, with the same episode map; it is
``reached`` when every target is, and each target's outcome, time and path are in
``EpisodeSummary.targets`` (those never sought: ``skipped``).
With ``pedestrians``, people of the paper's "pedestrians who suddenly appear" scenarios walk the
room (``sim/pedestrians.py``): the 2D world collides with them and the cameras see them, at the
same place every tick; a collision says whether it was with a person (``extra["hit"]``).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from cerlp_vln.app.navigator import FrameNeeds, Navigator, TickInput
from cerlp_vln.app.records import REGIONS, EpisodeSummary, TickRecord, path_length_m
from cerlp_vln.embodiment import Embodiment, Lidar
from cerlp_vln.errors import InputError
from cerlp_vln.geometry import wrap_angle
from cerlp_vln.sim.world_spec import WorldSpec


# The scan's depth (simulated or ground truth) is rendered only as wide as the scan needs ("auto"):
# the least width at which the centre pixel, the widest in angle, still spans no more than one scan
# bin, so every bin of the camera's view gets a pixel column (DMR1: 221 of its 320 px for 1 deg bins);
# but never below half the camera's width: thin things (chair legs) fall between coarser pixels,
# and a robot that does not see them collides with them (docs/evaluation.md has the figures).
SCAN_WIDTH_AUTO = "auto"


@dataclass(frozen=True)
class EpisodeConfig:
    """How an episode is run and judged (defaults are ours; the paper's real-world rule is 2 m)."""

    max_time_s: float = 90.0
    control_period_s: float = 0.1
    reach_m: float = 1.0            # stop within this of the target object's surface
    facing_deg: float = 45.0        # ... with the object within this of the heading
    render_width: int = 320         # cameras render at this width (intrinsics scaled), for speed
    scan_width: int | str | None = SCAN_WIDTH_AUTO   # depth for the scan rendered this wide (px, or
                                    # "auto") when the depth source reads no RGB; None: at render_width
    pedestrians: int = 0            # people stepping into the robot's way (sim.pedestrians scenarios), seeded
    pedestrian_behaviour: str = "yielding"   # they wait for the robot as people do; "blind": they walk on


@dataclass
class EpisodeResult:
    summary: EpisodeSummary
    target: str
    room_seed: int
    robot: str
    poses: np.ndarray
    stop_pose: np.ndarray | None
    wall_time_s: float
    extra: dict = field(default_factory=dict)
    decisions: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # (n, 2) sim time s, S_max per decision
    room: object = None              # the generated scene (sim.rooms.Room) the episode ran in
    scene_kind: str = "room"
    stage_ms: dict = field(default_factory=dict)   # wall time per stage over the episode (profiling)

    def to_dict(self) -> dict:
        return {**self.summary.to_dict(), "target": self.target, "room_seed": self.room_seed,
                "scene_kind": self.scene_kind, "robot": self.robot,
                "wall_time_s": round(self.wall_time_s, 3), **self.extra}


def scaled_embodiment(emb: Embodiment, width: int) -> Embodiment:
    """The same robot with every camera rendered at ``width`` pixels (aspect kept)."""
    cams = tuple(dataclasses.replace(c, intrinsics=c.intrinsics.scaled(
        width, max(1, round(c.intrinsics.height * width / c.intrinsics.width)))) for c in emb.cameras)
    return dataclasses.replace(emb, cameras=cams)


def object_distances(world: WorldSpec, pose_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n_objects,) distance from the drive centre to each object's surface (m) and the bearing of
    its nearest point relative to the heading (rad); circles first, then boxes (WorldSpec order)."""
    x, y, yaw = pose_world
    p = np.array([x, y])
    d, nearest = [], []
    for cx, cy, r in world.circles:
        v = p - (cx, cy)
        n = np.linalg.norm(v)
        d.append(n - r)
        nearest.append((cx, cy) + (v / n * r if n > 0 else 0.0))
    for cx, cy, hx, hy, byaw in world.boxes:
        c, s = math.cos(byaw), math.sin(byaw)
        lx, ly = c * (x - cx) + s * (y - cy), -s * (x - cx) + c * (y - cy)
        qx, qy = np.clip(lx, -hx, hx), np.clip(ly, -hy, hy)
        d.append(math.hypot(lx - qx, ly - qy) if (abs(lx) > hx or abs(ly) > hy) else -min(hx - abs(lx), hy - abs(ly)))
        nearest.append((cx + c * qx - s * qy, cy + s * qx + c * qy))
    nearest_arr = np.asarray(nearest).reshape(-1, 2)
    bearing = np.arctan2(nearest_arr[:, 1] - y, nearest_arr[:, 0] - x) - yaw
    return np.asarray(d), wrap_angle(bearing)


def object_outline(world: WorldSpec, k: int, spacing_m: float = 0.02) -> np.ndarray:
    """(n, 2) points along object ``k``'s outline (circles first, then boxes: WorldSpec order),
    about ``spacing_m`` apart."""
    nc = len(world.circles)
    if k < nc:
        cx, cy, r = world.circles[k]
        t = np.linspace(0.0, 2 * math.pi, max(8, int(math.ceil(2 * math.pi * r / spacing_m))), endpoint=False)
        return np.stack([cx + r * np.cos(t), cy + r * np.sin(t)], axis=1)
    corners = world.box_corners()[k - nc]
    return np.concatenate([np.linspace(a, b, max(2, int(math.ceil(np.hypot(*(b - a)) / spacing_m))), endpoint=False)
                           for a, b in zip(corners, np.roll(corners, -1, axis=0))])


def judge_stop(world: WorldSpec, target: str, pose_world: np.ndarray, cfg: EpisodeConfig) -> str:
    """``reached`` when some part of an object of the target class lies within ``reach_m`` of the
    drive centre and within ``facing_deg`` of the heading, or the robot stands inside its footprint
    (a short robot under a table: the object is all around); else ``wrong_object``.

    Any part, not only the nearest point: a robot 0.7 m from a long sofa and looking at it has it
    in reach, though the sofa's nearest point may lie 50 deg to the side. The nearest part within
    the sector lies on the outline, so the outline is what is tested."""
    d, _ = object_distances(world, pose_world)
    x, y, yaw = (float(v) for v in pose_world)
    for k in np.flatnonzero(np.asarray(world.labels) == target):
        if d[k] <= 0.0:
            return "reached"
        v = object_outline(world, int(k)) - (x, y)
        bearing = wrap_angle(np.arctan2(v[:, 1], v[:, 0]) - yaw)
        if np.any((np.hypot(v[:, 0], v[:, 1]) <= cfg.reach_m) & (np.abs(bearing) <= math.radians(cfg.facing_deg))):
            return "reached"
    return "wrong_object"


def run_vln_episode(instruction: str, scene, embodiment: Embodiment, nav: Navigator,
                    cfg: EpisodeConfig = EpisodeConfig(), recorder=None, scorer_label: str = "",
                    progress: Callable[[float, np.ndarray, object], None] | None = None) -> EpisodeResult:
    """Run one VLN episode with ``nav`` (from ``app.assembly``) in the seeded scene.

    ``scene``: a room seed (int) or a ``sim.scenes.SceneConfig`` (a room or an apartment).
    ``embodiment`` is used as given (scale it with ``scaled_embodiment`` first). The episode is
    reproducible from (instruction, scene, config, planner weights). ``progress(t_s, pose_world,
    tick_output)`` is called after every tick (the CLI's status line).
    """
    import numba

    from cerlp_vln.sim.mjcf import with_people
    from cerlp_vln.sim.scene3d import Scene3D
    from cerlp_vln.sim.scenes import SceneConfig

    scene_cfg = scene if isinstance(scene, SceneConfig) else SceneConfig(seed=scene)
    room_seed, t_wall = scene_cfg.seed, time.perf_counter()
    if hasattr(nav.depth_model, "reseed_noise"):   # same frames whatever ran before in this process
        nav.depth_model.reseed_noise([room_seed, 1])
    targets, room = _episode_scene(instruction, scene_cfg, embodiment, nav, recorder)
    world, crowd, res = _episode_world(room, embodiment, cfg, room_seed)
    pose, vel = res.pose[0].copy(), res.velocity[0].copy()
    poses, decisions, stage_ms = [pose.copy()], [], {}
    outcome, stop_pose, tick, hit = "timeout", None, 0, ""
    legs = Legs(targets, cfg.control_period_s)
    scan_shapes = _scan_shapes(embodiment, cfg, nav)
    # One robot in the 2D world: numba's thread pool costs more than the step (measured 7 ms a
    # step under load against 0.015 ms on one thread), and the renderer wants the cores.
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        with Scene3D(with_people(room.scene, crowd), max(c.intrinsics.width for c in embodiment.cameras),
                     max(c.intrinsics.height for c in embodiment.cameras)) as scene:
            for tick in range(int(round(cfg.max_time_s / cfg.control_period_s))):
                t = tick * cfg.control_period_s
                t0 = time.perf_counter()
                inp, people, log_imgs = _sense(scene, world, tick, t, pose, vel, embodiment, nav, recorder, scan_shapes)
                t1 = time.perf_counter()
                out = nav.tick(inp)
                t2 = time.perf_counter()
                if out.high_level is not None:
                    decisions.append((t, out.high_level.command.s_max))
                if recorder is not None:
                    recorder.log_tick(_tick_record(tick, inp, out, nav, log_imgs, people))
                _add_stages(stage_ms, {"render": (t1 - t0) * 1e3, **out.timings_ms,
                                       "logging": (time.perf_counter() - t2) * 1e3})
                if out.reached:
                    stop_pose, ended = pose.copy(), legs.judge(nav, room.world, pose, tick, poses, cfg, recorder)
                    if ended is not None:
                        outcome = ended
                        break
                t3 = time.perf_counter()
                res = world.step(np.array([out.cmd[0]]), np.array([out.cmd[1]]))
                pose, vel = res.pose[0].copy(), res.velocity[0].copy()
                poses.append(pose.copy())
                _add_stages(stage_ms, {"world_step": (time.perf_counter() - t3) * 1e3})
                if progress:
                    progress(t, pose, out)
                if res.collided[0]:
                    outcome = "collision"
                    hit = "person" if res.collided_person[0] else "scene"
                    break
    except BaseException as exc:
        outcome = "interrupted" if isinstance(exc, KeyboardInterrupt) else "error"
        raise
    finally:
        numba.set_num_threads(threads)
        # Written on every exit (Ctrl-C included), so the log says how the episode ended.
        poses_arr = np.asarray(poses)
        summary = EpisodeSummary(outcome, tick + 1, (tick + 1) * cfg.control_period_s, path_length_m(poses_arr),
                                 scorer_label, str(recorder.path) if recorder is not None else "",
                                 legs.finish(outcome, tick, poses))
        if recorder is not None:
            recorder.finish(summary)
    extra = {"recoveries": nav.safety.recovery.count} if nav.safety is not None else {}
    extra.update({} if crowd is None else {"pedestrians": len(crowd), "hit": hit})
    return EpisodeResult(summary, targets[0].class_name, room_seed, embodiment.name, poses_arr, stop_pose,
                         time.perf_counter() - t_wall, extra, np.asarray(decisions, dtype=float).reshape(-1, 2),
                         room=room, scene_kind=room.kind, stage_ms=stage_ms)


class Legs:
    """An errand's targets as the episode goes: each one's outcome, time and path (``EpisodeSummary.targets``)."""

    def __init__(self, targets, control_period_s: float):
        self.targets, self.dt = targets, control_period_s
        self.rows: list[dict] = []
        self._start_tick, self._start_pose = 0, 0

    def judge(self, nav: Navigator, world: WorldSpec, pose: np.ndarray, tick: int, poses: list, cfg: EpisodeConfig,
              recorder=None) -> str | None:
        """The stop rule fired at ``pose``: judge it for the target sought (``judge_stop``); the
        episode's outcome when it ends here, None when it goes on to the next target."""
        outcome = judge_stop(world, nav.high_level.target.class_name, pose, cfg)
        self.end(outcome, tick, poses, recorder)
        return None if outcome == "reached" and nav.next_target() is not None else outcome

    def end(self, outcome: str, tick: int, poses: list, recorder=None) -> None:
        """The target sought now ended with ``outcome`` at ``tick``; the next leg starts here."""
        self.rows.append(_target_row(self.targets[len(self.rows)], outcome, (tick + 1 - self._start_tick) * self.dt,
                                     path_length_m(np.asarray(poses[self._start_pose:]))))
        self._start_tick, self._start_pose = tick + 1, len(poses) - 1
        if recorder is not None:
            recorder.log_target(len(self.rows), len(self.targets), self.rows[-1])

    def finish(self, outcome: str, tick: int, poses: list) -> tuple[dict, ...]:
        """Every target's row: the one sought when the episode ended gets its outcome (a
        collision, a timeout), those after it ``skipped``."""
        if outcome not in ("reached", "wrong_object") and len(self.rows) < len(self.targets):
            self.end(outcome, tick, poses)
        return tuple(self.rows + [_target_row(t, "skipped", 0.0, 0.0) for t in self.targets[len(self.rows):]])


def _target_row(target, outcome: str, time_s: float, path_m: float) -> dict:
    """One row of ``EpisodeSummary.targets``."""
    return {"text": target.text, "class": target.class_name, "outcome": outcome, "time_s": round(time_s, 3),
            "path_m": round(path_m, 3)}


def _episode_scene(instruction: str, scene_cfg, embodiment: Embodiment, nav: Navigator, recorder):
    """The instruction's targets and the scene generated for the first (the scorer told its
    objects, the recorder its document); an instruction the scene cannot serve (a class it does
    not hold) or a door the robot cannot pass is one InputError."""
    from cerlp_vln.sim.scenes import generate, scene_document

    targets = nav.set_instruction(instruction)
    unknown = [t.text for t in targets if not t.known]
    if unknown:
        raise InputError(f"instruction {instruction!r}: the simulator's rooms hold no {unknown[0]!r} "
                         f"(known: {', '.join(nav.high_level.prompts.class_names)})")
    room = generate(scene_cfg, targets[0].class_name, body_width_m=embodiment.body.width)
    missing = [t.class_name for t in targets[1:] if t.class_name not in room.world.labels]
    if missing:
        held = sorted(set(room.world.labels) - {"wall", "clutter"})
        raise InputError(f"instruction {instruction!r}: scene {scene_cfg.kind} {scene_cfg.seed} holds no "
                         f"{missing[0]!r} (it holds: {', '.join(held)}); try another --scene")
    width = room.options.get("door_width_m")
    if width is not None and width < embodiment.body.width:
        raise InputError(f"scene door_width_m {width:g}: narrower than robot {embodiment.name} "
                         f"({embodiment.body.width:g} m wide), which could not leave its room")
    if recorder is not None:
        recorder.log_document("scene", scene_document(room, targets[0].class_name))
    if hasattr(nav.high_level.scorer, "set_scene"):
        nav.high_level.scorer.set_scene(dict(enumerate(room.world.labels)))
    return targets, room


def _episode_world(room, embodiment: Embodiment, cfg: EpisodeConfig, room_seed: int):
    """The 2D world the robot drives and collides in (the room as its body height sees it), its
    people, and the reset at the start pose."""
    from cerlp_vln.sim.pedestrians import scenario_crowd
    from cerlp_vln.sim.rooms import collision_world
    from cerlp_vln.sim.world2d.world import BatchedWorld

    world = BatchedWorld([collision_world(room, embodiment.body.height, embodiment.scan.h_min)], 1, Lidar(beams=4),
                         dt_s=cfg.control_period_s)
    crowd = None
    if cfg.pedestrians:
        crowd = scenario_crowd(room.world, room.start_pose, cfg.pedestrians, [room_seed, 29],
                               robot_speed_mps=embodiment.limits.v_max).with_behaviour(cfg.pedestrian_behaviour)
    res = world.reset([0], 0, np.array([room.start_pose]), np.array([room.start_pose[:2]]),
                      embodiment.body, embodiment.limits, crowd)
    return world, crowd, res


def _sense(scene, world, tick: int, t: float, pose: np.ndarray, vel: np.ndarray, embodiment: Embodiment,
           nav: Navigator, recorder, scan_shapes: dict[str, tuple[int, int]]):
    """One tick's sensor input: the cameras rendered with the people where the 2D world has them now,
    only what the navigator reads this tick, plus the recorder's image ticks (lean: decisions)."""
    log_imgs = recorder is not None and recorder.wants_frames(tick, nav.decision_due(t))
    inp = TickInput(t, pose.copy(), (float(vel[0]), float(vel[1])))
    people = world.people(0)
    if len(people):
        scene.set_people(people[:, :2])
    render_frames(scene, tuple(pose), embodiment.cameras, nav.frame_needs(t), inp, log_imgs, scan_shapes)
    return inp, people, log_imgs


def _tick_record(tick: int, inp: TickInput, out, nav: Navigator, log_imgs: bool, people: np.ndarray) -> TickRecord:
    """What the recorder logs of one tick (images only on its frame ticks, segmentation on decisions)."""
    hl = out.high_level
    return TickRecord(
        tick, inp.time_s, inp.pose_world.copy(), out.cmd, inp.velocity, out.sensor_scan, out.goal_world,
        None if hl is None else hl.scores.scores,
        None if hl is None else _decision_text(hl),
        None if hl is None else (hl.command.theta_cmd_rad, hl.command.d_cmd_m,
                                 REGIONS.index(hl.command.best_region), hl.reached),
        images=inp.rgb if log_imgs else {}, depths=out.depth_m if log_imgs else {},
        segmentation=inp.segmentation if hl is not None else {}, timings_ms=out.timings_ms,
        safety=out.safety, map_view=None if hl is None else nav.high_level.map_view(hl),
        people_world=people if len(people) else None)


def _scan_shapes(embodiment: Embodiment, cfg: EpisodeConfig, nav: Navigator) -> dict[str, tuple[int, int]]:
    """(H, W) of the depth rendered for the scan, per camera wider than ``cfg.scan_width`` (the
    others, and every camera of a depth model that reads the image, render it at their own size)."""
    if cfg.scan_width is None or nav.depth_reads_rgb:
        return {}
    auto = cfg.scan_width == SCAN_WIDTH_AUTO
    if not auto and (isinstance(cfg.scan_width, bool) or not isinstance(cfg.scan_width, int) or cfg.scan_width < 1):
        raise InputError(f"--scan-width must be an integer >= 1 or {SCAN_WIDTH_AUTO}, got {cfg.scan_width!r}")
    shapes = {}
    for c in embodiment.cameras:
        intr = c.intrinsics
        # auto: fx scaled to w / W must reach 1 / tan(bin): then atan(1 / fx) <= one bin.
        w = (max(math.ceil(intr.width / (intr.fx * math.tan(nav.v2s.grid.angle_increment))),
                 math.ceil(intr.width / 2)) if auto else cfg.scan_width)
        if w < intr.width:
            shapes[c.name] = (max(1, round(intr.height * w / intr.width)), w)
    return shapes


def render_frames(scene, pose: tuple, cameras, needs: dict[str, FrameNeeds], inp: TickInput,
                  all_rgb: bool = False, scan_shapes: dict[str, tuple[int, int]] | None = None) -> None:
    """Render into ``inp`` what ``needs`` asks of each camera (and RGB of all when ``all_rgb``):
    one lit pass where RGB is wanted, a flat pass for depth alone or object ids (scene3d.py); the
    depth of a camera in ``scan_shapes`` from a flat pass of its own, at that (H, W)."""
    scan_shapes = scan_shapes or {}
    for c in cameras:
        n = needs.get(c.name, FrameNeeds())
        want_rgb = n.rgb or all_rgb
        scan_shape = scan_shapes.get(c.name)
        own_depth = n.depth and scan_shape is None
        if want_rgb or own_depth or n.segmentation:
            rgb, depth, seg = scene.render(pose, c, segmentation=n.segmentation, rgb=want_rgb, depth=own_depth)
            if rgb is not None:
                inp.rgb[c.name] = rgb
            if depth is not None:
                inp.depth_m[c.name] = depth
            if seg is not None:
                inp.segmentation[c.name] = seg
        if n.depth and scan_shape is not None:
            inp.depth_m[c.name] = scene.render(pose, c, scan_shape, segmentation=False, rgb=False)[1]


def _add_stages(total: dict[str, float], ms: dict[str, float]) -> None:
    for k, v in ms.items():
        total[k] = total.get(k, 0.0) + v


def _decision_text(hl) -> str:
    c = hl.command
    s = hl.scores.scores
    return (f"scores L/C/R {s[0]:.2f}/{s[1]:.2f}/{s[2]:.2f} ({hl.scores.label}) -> {c.best_region}, "
            f"theta {math.degrees(c.theta_cmd_rad):+.0f} deg, d {c.d_cmd_m:.2f} m ({c.rule})"
            + (" -> STOP (reached)" if hl.reached else ""))
