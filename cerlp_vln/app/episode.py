"""One VLN episode in the embedded simulator: a seeded MuJoCo room, a 2D world for motion and
collisions, the Navigator in the loop at 10 Hz of simulated time, everything recorded.

Outcomes: ``reached`` (the stop rule fired within ``reach_m`` of an object of the named
class, facing it), ``wrong_object`` (it fired anywhere else), ``collision``, ``timeout``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from cerlp_vln.app.navigator import Navigator, TickInput
from cerlp_vln.app.records import REGIONS, EpisodeSummary, TickRecord, path_length_m
from cerlp_vln.embodiment import Embodiment, Lidar
from cerlp_vln.errors import InputError
from cerlp_vln.geometry import wrap_angle
from cerlp_vln.sim.world_spec import WorldSpec


@dataclass(frozen=True)
class EpisodeConfig:
    """How an episode is run and judged (defaults are ours; the paper's real-world rule is 2 m)."""

    max_time_s: float = 90.0
    control_period_s: float = 0.1
    reach_m: float = 1.0            # stop within this of the target object's surface
    facing_deg: float = 45.0        # ... with the object within this of the heading
    render_width: int = 320         # cameras render at this width (intrinsics scaled), for speed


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

    def to_dict(self) -> dict:
        return {**self.summary.to_dict(), "target": self.target, "room_seed": self.room_seed, "robot": self.robot,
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


def judge_stop(world: WorldSpec, target: str, pose_world: np.ndarray, cfg: EpisodeConfig) -> str:
    d, bearing = object_distances(world, pose_world)
    labels = np.asarray(world.labels)
    ok = (labels == target) & (d <= cfg.reach_m) & (np.abs(bearing) <= math.radians(cfg.facing_deg))
    return "reached" if ok.any() else "wrong_object"


def run_vln_episode(instruction: str, room_seed: int, embodiment: Embodiment, nav: Navigator,
                    cfg: EpisodeConfig = EpisodeConfig(), recorder=None, scorer_label: str = "",
                    progress: Callable[[float, np.ndarray, object], None] | None = None) -> EpisodeResult:
    """Run one VLN episode with ``nav`` (from ``app.assembly``) in the seeded room.

    ``embodiment`` is used as given (scale it with ``scaled_embodiment`` first). The episode is
    reproducible from (instruction, room seed, config, planner weights). ``progress(t_s, pose_world,
    tick_output)`` is called after every tick (the CLI's status line).
    """
    from cerlp_vln.sim.rooms import collision_world, generate_room
    from cerlp_vln.sim.scene3d import Scene3D
    from cerlp_vln.sim.world2d.world import BatchedWorld

    t_wall = time.perf_counter()
    if hasattr(nav.depth_model, "reseed_noise"):   # same frames whatever ran before in this process
        nav.depth_model.reseed_noise([room_seed, 1])
    target = nav.set_instruction(instruction)
    if not target.known:
        raise InputError(f"instruction {instruction!r}: the simulator's rooms hold no {target.text!r} "
                         f"(known: {', '.join(nav.high_level.prompts.class_names)})")
    room = generate_room(room_seed, target_class=target.class_name)
    classes = dict(enumerate(room.world.labels))
    if recorder is not None:
        recorder.log_document("scene", {"room_seed": room_seed, "target": target.class_name,
                                        "segment_classes": classes, "start_pose": room.start_pose})
    if hasattr(nav.high_level.scorer, "set_scene"):
        nav.high_level.scorer.set_scene(classes)
    w_max = max(c.intrinsics.width for c in embodiment.cameras)
    h_max = max(c.intrinsics.height for c in embodiment.cameras)
    world = BatchedWorld([collision_world(room, embodiment.body.height, embodiment.scan.h_min)], 1, Lidar(beams=4),
                         dt_s=cfg.control_period_s)
    res = world.reset([0], 0, np.array([room.start_pose]), np.array([room.start_pose[:2]]),
                      embodiment.body, embodiment.limits)
    pose, vel = res.pose[0].copy(), res.velocity[0].copy()
    poses = [pose.copy()]
    decisions: list[tuple[float, float]] = []
    outcome, stop_pose, tick = "timeout", None, 0
    try:
        with Scene3D(room.scene, w_max, h_max) as scene:
            n_ticks = int(round(cfg.max_time_s / cfg.control_period_s))
            for tick in range(n_ticks):
                t = tick * cfg.control_period_s
                # Segmentation (for the oracle) only of the scored camera, only when a decision is due.
                seg_cam = nav.high_level.camera.name if nav.decision_due(t) else None
                frames = {c.name: scene.render(tuple(pose), c, segmentation=c.name == seg_cam)
                          for c in embodiment.cameras}
                inp = TickInput(t, pose.copy(), (float(vel[0]), float(vel[1])),
                                rgb={k: f[0] for k, f in frames.items()}, depth_m={k: f[1] for k, f in frames.items()},
                                segmentation={k: f[2] for k, f in frames.items() if f[2] is not None})
                out = nav.tick(inp)
                if out.high_level is not None:
                    decisions.append((t, out.high_level.command.s_max))
                if recorder is not None:
                    hl = out.high_level
                    log_imgs = recorder.wants_frames(tick, hl is not None)   # lean or full: the recorder's choice
                    recorder.log_tick(TickRecord(
                        tick, t, pose.copy(), out.cmd, (float(vel[0]), float(vel[1])), out.scan, out.goal_world,
                        None if hl is None else hl.scores.scores,
                        None if hl is None else _decision_text(hl),
                        None if hl is None else (hl.command.theta_cmd_rad, hl.command.d_cmd_m,
                                                 REGIONS.index(hl.command.best_region), hl.reached),
                        images=inp.rgb if log_imgs else {},
                        depths=out.depth_m if log_imgs else {},
                    segmentation=inp.segmentation if hl is not None else {}, timings_ms=out.timings_ms,
                        safety=out.safety))
                if out.reached:
                    stop_pose = pose.copy()
                    outcome = judge_stop(room.world, target.class_name, pose, cfg)
                    break
                res = world.step(np.array([out.cmd[0]]), np.array([out.cmd[1]]))
                pose, vel = res.pose[0].copy(), res.velocity[0].copy()
                poses.append(pose.copy())
                if progress:
                    progress(t, pose, out)
                if res.collided[0]:
                    outcome = "collision"
                    break
    except KeyboardInterrupt:
        outcome = "interrupted"
        raise
    except Exception:
        outcome = "error"
        raise
    finally:
        # Written on every exit (Ctrl-C included), so the log says how the episode ended.
        poses_arr = np.asarray(poses)
        summary = EpisodeSummary(outcome, tick + 1, (tick + 1) * cfg.control_period_s, path_length_m(poses_arr),
                                 scorer_label, str(recorder.path) if recorder is not None else "")
        if recorder is not None:
            recorder.finish(summary)
    extra = {"recoveries": nav.safety.recovery.count} if nav.safety is not None else {}
    return EpisodeResult(summary, target.class_name, room_seed, embodiment.name, poses_arr, stop_pose,
                         time.perf_counter() - t_wall, extra, np.asarray(decisions, dtype=float).reshape(-1, 2))


def _decision_text(hl) -> str:
    c = hl.command
    s = hl.scores.scores
    return (f"scores L/C/R {s[0]:.2f}/{s[1]:.2f}/{s[2]:.2f} ({hl.scores.label}) -> {c.best_region}, "
            f"theta {math.degrees(c.theta_cmd_rad):+.0f} deg, d {c.d_cmd_m:.2f} m"
            + (" -> STOP (reached)" if hl.reached else ""))
