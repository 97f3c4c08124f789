"""What the node and the bag replay share, without rclpy: the Navigator a ``NodeConfig`` names,
and the latest inputs with their ages (the watchdog).

A robot has no segmentation, so the only scorer here is CLIP; without its weights the node
runs point-to-point only and says so. Depth: ``ground-truth`` uses a metric depth topic (an
RGB-D camera, or sim-ros's simulator depth), ``simulated`` the simulator's relative-depth
stand-in (calibrated in simulation, needs the depth topic), anything else a depth model with
one ``calibrate`` YAML per camera.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from cerlp_vln.app.navigator import DecisionTiming, Navigator, TickInput
from cerlp_vln.errors import ConfigError
from cerlp_vln.perception.scale import ScaleCorrection
from cerlp_vln.ros.convert import MessageError
from cerlp_vln.ros.params import NodeConfig, parameter_blamed


def build_pipeline(cfg: NodeConfig) -> tuple[Navigator, list[str]]:
    """The Navigator of ``cfg`` (through ``app.assembly``) and notes on what it runs (depth label,
    VLN availability)."""
    from cerlp_vln.app import assembly
    from cerlp_vln.app.preflight import check_navigation
    from cerlp_vln.config import resolve_config
    from cerlp_vln.embodiment import load_embodiment
    from cerlp_vln.vln.config import load_vln_config

    with parameter_blamed("robot", cfg.robot):
        emb = load_embodiment(cfg.robot)
    if not emb.cameras:
        raise ConfigError(cfg.robot, "cameras", "the node needs at least one camera")
    safety = None if cfg.safety == "off" else cfg.safety
    with parameter_blamed("vln_config", cfg.vln_config):
        vln_cfg = load_vln_config(cfg.vln_config)
    # Checked before CLIP, a depth model or torch loads (seconds): files, names, the camera.
    check_navigation(emb, vln_cfg, str(resolve_config("vln", cfg.vln_config)), cfg.planner, (), cfg.depth, safety,
                     options="parameter ")
    scorer, scorer_note = assembly.robot_scorer(cfg.scorer, vln_cfg, cfg.clip_weights)
    high_level = assembly.build_high_level(emb, vln_cfg, scorer) if scorer is not None else None
    if cfg.depth == assembly.GROUND_TRUTH:
        depth = assembly.build_depth(emb, cfg.depth)
        depth_note = "depth: metric depth topic used as is (RGB-D camera, or sim-ros: simulator ground truth)"
    elif cfg.depth == "simulated":
        depth = assembly.build_depth(emb, cfg.depth)
        depth_note = f"depth: {depth.label} (needs the depth topic)"
    else:
        depth = assembly.build_depth(emb, cfg.depth, corrections=calibration_files(cfg, emb))
        depth_note = f"depth: {depth.label}"
    worker = None
    if high_level is not None and cfg.decisions == "async":
        from cerlp_vln.app.decision_worker import DecisionWorker

        worker = DecisionWorker(high_level)
    nav = assembly.build_navigator(emb, cfg.planner, depth, high_level, vln_cfg.decision_rate_hz,
                                   1.0 / cfg.rate_hz, cfg.goal_tolerance_m, safety,
                                   decisions=DecisionTiming(cfg.decisions, max_age_s=cfg.decision_max_age_s),
                                   worker=worker)
    return nav, [scorer_note, depth_note, f"safety: {cfg.safety}", f"decisions: {cfg.decisions}"]


def calibration_files(cfg: NodeConfig, emb) -> dict[str, ScaleCorrection]:
    """The ``calibration`` parameter (``NAME=file.yaml`` per camera, from ``cerlp-vln calibrate``)."""
    from cerlp_vln.perception.scale import load_calibration

    corrections = {}
    for entry in cfg.calibration:
        name, sep, path = entry.partition("=")
        if not sep:
            raise ConfigError("parameters", "calibration", f"entries are NAME=file.yaml, got {entry!r}")
        corrections[name] = load_calibration(path).correction
    missing = [c.name for c in emb.cameras if c.name not in corrections]
    if missing:
        raise ConfigError("parameters", "calibration", f"no scale correction for camera(s) {missing}: "
                                                       "run `cerlp-vln calibrate` and pass NAME=file.yaml")
    return corrections


@dataclass
class _Latest:
    value: Any = None
    received_s: float = -math.inf
    error: str = ""


@dataclass
class LatestInputs:
    """The latest converted message of each input and when it arrived (on the consumer's clock).

    ``required`` names what a tick cannot run without; ``problems`` says what is missing, stale
    or bad, so the caller stops the robot and names it.
    """

    required: list[str]
    stale_timeout_s: float
    slots: dict[str, _Latest] = field(default_factory=dict)

    def put(self, name: str, convert: Callable[[Any], Any], msg: Any, now_s: float) -> bool:
        """Convert and keep ``msg``; a bad message is kept as this input's error (it replaces the value)."""
        slot = self.slots.setdefault(name, _Latest())
        try:
            slot.value, slot.error = convert(msg), ""
        except Exception as exc:  # whatever a malformed message makes a converter raise, it is a bad input
            slot.value = None
            slot.error = str(exc) if isinstance(exc, MessageError) else f"{type(exc).__name__}: {exc}"
        slot.received_s = now_s
        return not slot.error

    def get(self, name: str) -> Any:
        slot = self.slots.get(name)
        return None if slot is None else slot.value

    def problems(self, now_s: float) -> list[str]:
        out = []
        for name in self.required:
            slot = self.slots.get(name)
            if slot is None:
                out.append(f"{name}: nothing received")
            elif slot.error:
                out.append(f"{name}: bad message ({slot.error})")
            elif now_s - slot.received_s > self.stale_timeout_s:
                out.append(f"{name}: stale ({now_s - slot.received_s:.2f} s > {self.stale_timeout_s} s)")
        return out


def required_inputs(nav: Navigator, cfg: NodeConfig) -> list[str]:
    """Input names a tick needs: the streams of ``topics.input_topics`` (odometry, each camera's
    image and depth topic, the lidar if fused), in its order."""
    from cerlp_vln.ros.topics import input_topics

    return [t.name for t in input_topics(cfg, nav) if t.convert is not None]


def tick_input(inputs: LatestInputs, nav: Navigator, time_s: float) -> TickInput:
    """A ``TickInput`` from the latest inputs (call only when ``problems`` is empty)."""
    pose, vel = inputs.get("odom")
    rgb = {c.name: inputs.get(f"image/{c.name}") for c in nav.embodiment.cameras}
    depth = {c.name: inputs.get(f"depth/{c.name}") for c in nav.embodiment.cameras
             if inputs.get(f"depth/{c.name}") is not None}
    return TickInput(time_s, np.asarray(pose, dtype=float), vel, rgb={k: v for k, v in rgb.items() if v is not None},
                     depth_m=depth, lidar=inputs.get("lidar"))
