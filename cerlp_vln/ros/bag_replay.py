"""``cerlp-vln replay BAG_DIR``: the pipeline on a recorded rosbag2 (MCAP or sqlite3), into a rerun log.

Read with ``rosbags`` (pure Python, no ROS install needed). The bag's messages go, in bag-time
order, through the node's own conversions (``ros/convert.py``) and watchdog
(``pipeline.LatestInputs``, ages in bag time); every ``1 / rate_hz`` of bag time one
``Navigator.tick`` runs on the latest inputs, as the node's timer would, and its scan,
command and decisions are logged. Nothing is commanded: this is what the node *would* have
published. Topic names are the ``NodeConfig``'s (a leading ``/`` is ignored).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from cerlp_vln.app.navigator import safe_command
from cerlp_vln.app.records import REGIONS, EpisodeSummary, TickRecord, path_length_m
from cerlp_vln.errors import InputError
from cerlp_vln.ros import convert
from cerlp_vln.ros.params import NodeConfig
from cerlp_vln.ros.pipeline import LatestInputs, build_pipeline, required_inputs, tick_input
from cerlp_vln.scan import ScanGrid


@dataclass
class BagReplayResult:
    summary: EpisodeSummary
    ticks: int
    stopped: Counter = field(default_factory=Counter)   # reason -> ticks with a zero command
    commands: list[tuple[float, float]] = field(default_factory=list)
    scans: list[np.ndarray] = field(default_factory=list)
    topics: dict[str, int] = field(default_factory=dict)  # bag topic -> messages used
    notes: list[str] = field(default_factory=list)


def _reason(problem: str) -> str:
    """``image/front: stale (0.61 s > 0.5 s)`` -> ``image/front: stale`` (a key to count by)."""
    name, _, rest = problem.partition(": ")
    return f"{name}: {rest.split(' (')[0]}"


def _norm(topic: str) -> str:
    return topic.lstrip("/")


def replay_bag(bag_dir: str | Path, cfg: NodeConfig, instruction: str | None = None, goal_xy: Any = None,
               recorder: Any = None,
               progress: Callable[[float], None] | None = None, log_images_every: int = 5) -> BagReplayResult:
    """Run the pipeline over every tick period of the bag; ``recorder`` an ``EpisodeRecorder`` (or None)."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    bag_dir = Path(bag_dir)
    if not (bag_dir / "metadata.yaml").is_file():
        raise InputError(f"{bag_dir}: not a rosbag2 folder (no metadata.yaml)")
    nav, notes = build_pipeline(cfg)
    inputs = LatestInputs(required_inputs(nav, cfg), cfg.stale_timeout_s)
    hw = lambda n: (nav.embodiment.camera(n).intrinsics.height, nav.embodiment.camera(n).intrinsics.width)  # noqa: E731
    handlers: dict[str, tuple[str, Callable[[Any], Any]]] = {_norm(cfg.odom_topic): ("odom", convert.odometry_to_state)}
    for cam in nav.embodiment.cameras:
        n = cam.name
        if cfg.compressed:
            handlers[_norm(cfg.camera_topic(cfg.image_topic, n)) + "/compressed"] = (
                f"image/{n}", lambda m, n=n: convert.compressed_to_rgb(m, hw(n)))
        else:
            handlers[_norm(cfg.camera_topic(cfg.image_topic, n))] = (
                f"image/{n}", lambda m, n=n: convert.image_to_rgb(m, hw(n)))
        if cfg.depth in ("ground-truth", "simulated"):
            handlers[_norm(cfg.camera_topic(cfg.depth_topic, n))] = (
                f"depth/{n}", lambda m, n=n: convert.image_to_depth_m(m, hw(n)))
        if cfg.use_camera_info:
            handlers[_norm(cfg.camera_topic(cfg.camera_info_topic, n))] = (f"camera_info/{n}", None)
    lidar = nav.embodiment.lidar
    if cfg.use_lidar and lidar is not None:
        grid = ScanGrid(lidar.beams, math.radians(lidar.fov_deg), lidar.range_min, lidar.range_max)
        handlers[_norm(cfg.lidar_topic)] = ("lidar", lambda m: convert.laserscan_to_scan(m, grid))
    handlers[_norm(cfg.instruction_topic)] = ("instruction", None)
    handlers[_norm(cfg.goal_topic)] = ("goal", None)
    if instruction:
        nav.set_instruction(instruction)
    elif goal_xy is not None:
        nav.set_goal_world(np.asarray(goal_xy, dtype=float))

    typestore = get_typestore(Stores.ROS2_JAZZY)
    res = BagReplayResult(EpisodeSummary("empty", 0, 0.0, 0.0, "", ""), 0, notes=notes)
    poses: list[np.ndarray] = []
    period_s = 1.0 / cfg.rate_hz
    lim = nav.embodiment.limits
    hl_label = nav.high_level.scorer.label if nav.high_level is not None else "none (point-to-point)"
    with Reader(bag_dir) as reader:
        conns = [c for c in reader.connections if _norm(c.topic) in handlers]
        if not any(handlers[_norm(c.topic)][0] == "odom" for c in conns):
            have = sorted({c.topic for c in reader.connections})
            raise InputError(f"{bag_dir}: no odometry topic {cfg.odom_topic!r} (the bag has: {', '.join(have)}); "
                             "set the topic names with --params-file")
        t_start = reader.start_time * 1e-9
        t_end = reader.end_time * 1e-9
        k_tick = 1   # tick k runs at t_start + k * period_s on what arrived before it (as the node's timer)

        def tick(t: float) -> None:
            problems = inputs.problems(t)
            odom = inputs.get("odom")
            pose = odom[0] if odom is not None else np.zeros(3)
            vel = odom[1] if odom is not None else (0.0, 0.0)
            out, images, depths = None, {}, {}
            if problems:
                cmd = (0.0, 0.0)
                res.stopped["; ".join(_reason(p) for p in problems)] += 1
            else:
                inp = tick_input(inputs, nav, t)
                try:
                    out = nav.tick(inp)
                    cmd = safe_command(out.cmd, lim.v_max, lim.w_max)
                except Exception as exc:  # as the node: a failing tick is a zero command, named
                    cmd = (0.0, 0.0)
                    res.stopped[f"pipeline raised {type(exc).__name__}"] += 1
                if out is not None and (res.ticks % log_images_every == 0 or out.high_level is not None):
                    images, depths = inp.rgb, out.depth_m
            res.commands.append(cmd)
            if out is not None:
                res.scans.append(out.scan.ranges.copy())
            poses.append(np.asarray(pose, dtype=float))
            if recorder is not None:
                hl = out.high_level if out is not None else None
                recorder.log_tick(TickRecord(
                    res.ticks, t - t_start, np.asarray(pose, dtype=float), cmd, vel,
                    out.scan if out is not None else None, out.goal_world if out is not None else None,
                    None if hl is None else hl.scores.scores,
                    None if hl is None else f"{hl.command.best_region} -> goal {np.round(hl.goal_world, 2).tolist()}"
                                            + (" -> STOP (reached)" if hl.reached else ""),
                    None if hl is None else (hl.command.theta_cmd_rad, hl.command.d_cmd_m,
                                             REGIONS.index(hl.command.best_region), hl.reached),
                    images=images, depths=depths, timings_ms=out.timings_ms if out is not None else {}))
            res.ticks += 1
            if progress:
                progress(t - t_start)

        for conn, stamp_ns, raw in reader.messages(connections=conns):
            t = stamp_ns * 1e-9
            while t >= t_start + k_tick * period_s:
                tick(t_start + k_tick * period_s)
                k_tick += 1
            name, conv = handlers[_norm(conn.topic)]
            res.topics[conn.topic] = res.topics.get(conn.topic, 0) + 1
            msg = typestore.deserialize_cdr(raw, conn.msgtype)
            if name.startswith("camera_info/"):
                if cfg.use_camera_info:
                    try:
                        intr = convert.camera_info_to_intrinsics(msg)
                        cam = name.split("/", 1)[1]
                        if intr != nav.embodiment.camera(cam).intrinsics:
                            nav.set_camera_intrinsics(cam, intr)
                    except convert.MessageError:
                        pass
            elif name == "instruction":
                if instruction is None and nav.high_level is not None:
                    nav.set_instruction(msg.data)
            elif name == "goal":
                if instruction is None and goal_xy is None:
                    nav.set_goal_world(convert.pose_to_goal_xy(msg))
            else:
                inputs.put(name, conv, msg, t)
        while t_start + k_tick * period_s <= t_end + 1e-9:
            tick(t_start + k_tick * period_s)
            k_tick += 1
    outcome = "reached" if nav.reached else "replayed"
    res.summary = EpisodeSummary(outcome, res.ticks, res.ticks * period_s, path_length_m(np.asarray(poses)),
                                 hl_label, str(recorder.path) if recorder is not None else "")
    if recorder is not None:
        recorder.finish(res.summary)
    return res
