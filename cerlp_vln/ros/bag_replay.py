"""``cerlp-vln replay BAG_DIR``: the pipeline on a recorded rosbag2 (MCAP or sqlite3), into a rerun log.

Read with ``rosbags`` (pure Python, no ROS install needed). The bag's messages go, in bag-time
order, through the node's own conversions (``ros/convert.py``) and watchdog
(``pipeline.LatestInputs``, ages in bag time); every ``1 / rate_hz`` of bag time one
``Navigator.tick`` runs on the latest inputs, as the node's timer would, and its scan,
command and decisions are logged. Nothing is commanded: this is what the node *would* have
published. The topics are the node's own (``ros/topics.py``: the ``NodeConfig``'s names, a
leading ``/`` ignored).
"""

from __future__ import annotations

import dataclasses

from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from cerlp_vln.planning.command import safe_command
from cerlp_vln.app.records import REGIONS, EpisodeSummary, TickRecord, path_length_m
from cerlp_vln.config import load_yaml
from cerlp_vln.errors import ConfigError, InputError
from cerlp_vln.ros import convert
from cerlp_vln.ros.params import NodeConfig
from cerlp_vln.ros.pipeline import LatestInputs, build_pipeline, required_inputs, tick_input
from cerlp_vln.ros.topics import TopicInput, input_topics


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
               progress: Callable[[float], None] | None = None, log_images_every: int = 5,
               open_recorder: Callable[[], Any] | None = None) -> BagReplayResult:
    """Run the pipeline over every tick period of the bag; ``recorder`` an ``EpisodeRecorder`` (or None),
    or ``open_recorder`` one made only once the bag is read and its topics checked (a refused bag
    leaves no log).

    An ``instruction`` given here overrides the bag's instruction and goal topics, a ``goal_xy`` its goal."""
    from rosbags.typesys import Stores, get_typestore

    bag_dir = Path(bag_dir)
    reader = open_bag(bag_dir)
    try:
        # Bag time, not wall time: every decision in the tick that asks for it, so a replay is reproducible.
        nav, notes = build_pipeline(dataclasses.replace(cfg, decisions="lockstep"))
        handlers = bag_handlers(cfg, nav)
        conns = _connections(reader, handlers, cfg, bag_dir)
        if open_recorder is not None:
            recorder = open_recorder()
        if instruction:
            nav.set_instruction(instruction)
        elif goal_xy is not None:
            nav.set_goal_world(np.asarray(goal_xy, dtype=float))
        typestore = get_typestore(Stores.ROS2_JAZZY)
        res = BagReplayResult(EpisodeSummary("empty", 0, 0.0, 0.0, "", ""), 0, notes=notes)
        ticker = _Ticker(nav, LatestInputs(required_inputs(nav, cfg), cfg.stale_timeout_s), res,
                         reader.start_time * 1e-9, 1.0 / cfg.rate_hz, recorder, progress, log_images_every)
        for conn, stamp_ns, raw in reader.messages(connections=conns):
            t = stamp_ns * 1e-9
            ticker.run_before(t)
            res.topics[conn.topic] = res.topics.get(conn.topic, 0) + 1
            _dispatch(handlers[_norm(conn.topic)], typestore.deserialize_cdr(raw, conn.msgtype), t, nav,
                      ticker.inputs, bag_instruction=instruction is None,
                      bag_goal=instruction is None and goal_xy is None)
        ticker.run_through(reader.end_time * 1e-9)
    finally:
        reader.close()
    res.summary = _summary(nav, res, ticker, recorder)
    if recorder is not None:
        recorder.finish(res.summary)
    return res


MAX_METADATA_BYTES = 16 * 1024 ** 2   # a bag's metadata.yaml lists its topics and files: kilobytes


def open_bag(bag_dir: Path) -> Any:
    """An open ``rosbags`` reader of ``bag_dir``; a folder without metadata, or with metadata that
    ``rosbags`` cannot read (damaged YAML, fields of the wrong type, an unknown version), is an
    InputError naming the bag, before anything is built or written."""
    from rosbags.rosbag2 import Reader

    meta = bag_dir / "metadata.yaml"
    if not meta.is_file():
        raise InputError(f"{bag_dir}: not a rosbag2 folder (no metadata.yaml)")
    if meta.stat().st_size > MAX_METADATA_BYTES:
        raise InputError(f"{meta}: {meta.stat().st_size:,} bytes, not the metadata of a bag (at most "
                         f"{MAX_METADATA_BYTES:,})")
    try:   # ours first: rosbags' own YAML loader would expand anchors and aliases (a billion laughs)
        load_yaml(meta)
    except ConfigError as exc:
        raise InputError(f"{bag_dir}: its rosbag2 metadata cannot be read ({exc})") from None
    try:
        reader = Reader(bag_dir)
        reader.open()
    except Exception as exc:  # noqa: BLE001 (rosbags lets YAML, type and key errors of its metadata through)
        reason = " ".join(str(exc).split())[:300] or type(exc).__name__
        raise InputError(f"{bag_dir}: its rosbag2 metadata cannot be read ({reason})") from None
    return reader


def bag_handlers(cfg: NodeConfig, nav: Any) -> dict[str, TopicInput]:
    """The node's inputs (``topics.input_topics``) by bag topic: the topic without its leading '/'."""
    return {_norm(t.topic): t for t in input_topics(cfg, nav)}


def _connections(reader: Any, handlers: dict[str, TopicInput], cfg: NodeConfig, bag_dir: Path) -> list[Any]:
    """The bag's connections of the node's topics; an InputError naming the bag's topics without odometry."""
    conns = [c for c in reader.connections if _norm(c.topic) in handlers]
    if not any(handlers[_norm(c.topic)].name == "odom" for c in conns):
        have = sorted({c.topic for c in reader.connections})
        raise InputError(f"{bag_dir}: no odometry topic {cfg.odom_topic!r} (the bag has: {', '.join(have)}); "
                         "set the topic names with --params-file")
    return conns


def _dispatch(spec: TopicInput, msg: Any, t: float, nav: Any, inputs: LatestInputs,
              bag_instruction: bool, bag_goal: bool) -> None:
    """One bag message at bag time ``t``: a stream into ``inputs``; camera_info, instruction and
    goal to the Navigator (the last two only where the caller gave no task of its own)."""
    if spec.convert is not None:
        inputs.put(spec.name, spec.convert, msg, t)
    elif spec.name.startswith("camera_info/"):
        try:
            intr = convert.camera_info_to_intrinsics(msg)
            if intr != nav.embodiment.camera(spec.camera).intrinsics:
                nav.set_camera_intrinsics(spec.camera, intr)
        except convert.MessageError:
            pass
    elif spec.name == "instruction":
        if bag_instruction and nav.high_level is not None:
            nav.set_instruction(msg.data)
    elif spec.name == "goal":
        if bag_goal:
            nav.set_goal_world(convert.pose_to_goal_xy(msg))


class _Ticker:
    """The node's timer in bag time: tick k runs at ``t_start + k * period_s`` on what arrived before it."""

    def __init__(self, nav: Any, inputs: LatestInputs, res: BagReplayResult, t_start: float, period_s: float,
                 recorder: Any, progress: Callable[[float], None] | None, log_images_every: int):
        self.nav, self.inputs, self.res = nav, inputs, res
        self.t_start, self.period_s, self.k = t_start, period_s, 1
        self.recorder, self.progress, self.log_images_every = recorder, progress, log_images_every
        self.limits = nav.embodiment.limits
        self.poses: list[np.ndarray] = []

    def _due(self) -> float:
        return self.t_start + self.k * self.period_s

    def run_before(self, t: float) -> None:
        """The ticks due at or before a message at ``t`` (they do not see it)."""
        while t >= self._due():
            self.tick(self._due())
            self.k += 1

    def run_through(self, t_end: float) -> None:
        """The ticks due up to the end of the bag."""
        while self._due() <= t_end + 1e-9:
            self.tick(self._due())
            self.k += 1

    def _step(self, t: float):
        """(command, Navigator output or None, images and depths to log) of one tick, as the node's timer."""
        problems = self.inputs.problems(t)
        if problems:
            self.res.stopped["; ".join(_reason(p) for p in problems)] += 1
            return (0.0, 0.0), None, {}, {}
        inp = tick_input(self.inputs, self.nav, t)
        out = None
        try:
            out = self.nav.tick(inp)
            cmd = safe_command(out.cmd, self.limits.v_max, self.limits.w_max)
            if out.reached:
                self.nav.next_target()     # an errand goes on after each stop, as the node does
        except Exception as exc:  # as the node: a failing tick is a zero command, named
            cmd = (0.0, 0.0)
            self.res.stopped[f"pipeline raised {type(exc).__name__}"] += 1
        if out is not None and (self.res.ticks % self.log_images_every == 0 or out.high_level is not None):
            return cmd, out, inp.rgb, out.depth_m
        return cmd, out, {}, {}

    def tick(self, t: float) -> None:
        res = self.res
        odom = self.inputs.get("odom")
        pose = np.asarray(odom[0] if odom is not None else np.zeros(3), dtype=float)
        vel = odom[1] if odom is not None else (0.0, 0.0)
        cmd, out, images, depths = self._step(t)
        res.commands.append(cmd)
        if out is not None:
            res.scans.append(out.scan.ranges.copy())
        self.poses.append(pose)
        if self.recorder is not None:
            self.recorder.log_tick(_tick_record(res.ticks, t - self.t_start, pose, cmd, vel, out, images, depths))
        res.ticks += 1
        if self.progress:
            self.progress(t - self.t_start)


def _tick_record(index: int, t_s: float, pose: np.ndarray, cmd: tuple[float, float], vel: tuple[float, float],
                 out: Any, images: dict, depths: dict) -> TickRecord:
    """The log's record of one tick (``out`` None: a stopped tick, no scan, no decision)."""
    hl = out.high_level if out is not None else None
    return TickRecord(
        index, t_s, pose, cmd, vel,
        out.sensor_scan if out is not None else None, out.goal_world if out is not None else None,
        None if hl is None else hl.scores.scores,
        None if hl is None else f"{hl.command.best_region} -> goal {np.round(hl.goal_world, 2).tolist()}"
                                + (" -> STOP (reached)" if hl.reached else ""),
        None if hl is None else (hl.command.theta_cmd_rad, hl.command.d_cmd_m,
                                 REGIONS.index(hl.command.best_region), hl.reached),
        images=images, depths=depths, timings_ms=out.timings_ms if out is not None else {})


def _summary(nav: Any, res: BagReplayResult, ticker: _Ticker, recorder: Any) -> EpisodeSummary:
    hl_label = nav.high_level.scorer.label if nav.high_level is not None else "none (point-to-point)"
    outcome = "reached" if nav.reached else "replayed"
    return EpisodeSummary(outcome, res.ticks, res.ticks * ticker.period_s, path_length_m(np.asarray(ticker.poses)),
                          hl_label, str(recorder.path) if recorder is not None else "")
