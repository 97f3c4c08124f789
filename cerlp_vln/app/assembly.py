"""The one assembly point: a robot's configuration and the names the CLI or the ROS parameters
give -> the parts of a ``Navigator`` (scorer, high-level planner and its camera, depth source
with its scale correction, local planner) and the ``Navigator`` itself.

Everything that builds a navigator calls this module: ``run``, ``eval vln``, the camera
sensor of ``eval barn``, the ROS node, the bag replay, ``replay --rescore`` and ``bench tick``.
It is also where perception meets the simulator: ``calibrate_in_sim`` renders ArUco boards
in MuJoCo (``sim/calibration_boards.py``) and fits them with Alg. 1
(``perception/calibration.py``), which know nothing of each other.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from cerlp_vln.app.navigator import DecisionTiming, Navigator
from cerlp_vln.embodiment import Camera, Embodiment
from cerlp_vln.errors import CerlpError, InputError
from cerlp_vln.perception.scale import ScaleCorrection
from cerlp_vln.sim.calibration_boards import BoardViews

SIM_SCORERS = ("auto", "clip", "oracle")      # in simulation the oracle can read the segmentation
ROBOT_SCORERS = ("auto", "clip", "none")      # on a robot there is no segmentation: no oracle
DEPTHS_NOTE = ("simulated | ground-truth | sim-trained | depth-anything-v2-small|base|large "
               "| a local checkpoint folder")
GROUND_TRUTH = "ground-truth"


# -- scorer and high level ------------------------------------------------------------------------
def load_clip_scorer(vln_cfg, clip_weights: str | None):
    """The CLIP scorer the VLN config names (ViT-B-32 when it names another family); raises
    ``CerlpError`` when its weights do not load."""
    from cerlp_vln.vln.clip_scorer import shipped_clip_model
    from cerlp_vln.vln.scorer import make_scorer

    is_clip = vln_cfg.scorer.startswith("clip:")
    kw = vln_cfg.scorer_kwargs() if is_clip else {}
    kw["pretrained"] = clip_weights or vln_cfg.pretrained
    # Shipped weights name their architecture (``sim``: the sim-trained cerlp-sim-clip).
    model = shipped_clip_model(kw["pretrained"])
    key = f"clip:{model}" if model else vln_cfg.scorer if is_clip else "clip:ViT-B-32"
    return make_scorer(key, **kw)


def sim_scorer(choice: str, vln_cfg, clip_weights: str | None) -> tuple[Any, str]:
    """``auto``: CLIP where its weights load, else the (privileged) oracle; returns it and a note
    saying why the oracle stands in (empty when nothing was substituted). Weights the user named
    (``clip_weights``) that do not load are an error whatever the choice: never silently ignored."""
    from cerlp_vln.vln.scorer import make_scorer

    if choice not in SIM_SCORERS:
        raise CerlpError(f"--scorer must be one of {', '.join(SIM_SCORERS)}, got {choice!r}")
    oracle = lambda: make_scorer("oracle", fraction_scale=vln_cfg.oracle.fraction_scale)  # noqa: E731
    if choice == "oracle":
        return oracle(), ""
    try:
        return load_clip_scorer(vln_cfg, clip_weights), ""
    except CerlpError as exc:
        if choice == "clip" or clip_weights:
            raise
        return oracle(), f"CLIP weights did not load ({str(exc).split(':')[0]}); using the oracle"


def robot_scorer(choice: str, vln_cfg, clip_weights: str | None) -> tuple[Any | None, str]:
    """On a robot: CLIP, or None (point-to-point only) when ``none`` or when ``auto`` cannot load it
    (weights the user named that do not load are an error, as in ``sim_scorer``)."""
    from cerlp_vln.errors import ConfigError

    if choice not in ROBOT_SCORERS:
        raise ConfigError("parameters", "scorer", f"must be {' | '.join(ROBOT_SCORERS)} (the oracle needs "
                                                  f"simulator segmentation), got {choice!r}")
    if choice == "none":
        return None, "VLN off (scorer: none); point-to-point only"
    try:
        scorer = load_clip_scorer(vln_cfg, clip_weights)
    except CerlpError as exc:
        if choice == "clip" or clip_weights:
            raise
        reason = str(exc).splitlines()[0]
        reason = reason if len(reason) <= 90 else reason[:87] + "..."
        return None, f"VLN unavailable (CLIP did not load: {reason}); point-to-point only"
    return scorer, f"VLN: {scorer.label}"


def high_level_camera(emb: Embodiment, vln_cfg) -> Camera:
    """The camera the VLN config names (``preflight.check_camera`` refuses one the robot lacks)."""
    from cerlp_vln.app.preflight import check_camera

    check_camera(emb, vln_cfg, "vln config")
    return emb.camera(vln_cfg.camera)


def build_high_level(emb: Embodiment, vln_cfg, scorer):
    from cerlp_vln.vln.high_level import HighLevelPlanner
    from cerlp_vln.vln.prompts import load_prompts

    return HighLevelPlanner(vln_cfg, high_level_camera(emb, vln_cfg), scorer, load_prompts(vln_cfg.prompts),
                            cameras=emb.cameras, body_width_m=emb.body.width, all_beams_seen=emb.lidar is not None,
                            floor_h_m=emb.scan.h_min)


# -- depth ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SimCalibrationConfig:
    """Alg. 1 in simulation: boards at a near and a far distance, the ridge fit, and (for the
    evaluation of ``calibrate --sim``) the unseen room frames it is judged on."""

    marker_size_m: float = 0.5
    near_m: float = 1.0
    far_m: float = 3.0
    views_per_distance: int = 2
    supersample: int = 3
    ridge: float = 1e-3
    test_rooms: int = 3             # rooms (seeds seed+1000+k) rendered for the evaluation
    poses_per_room: int = 2
    eval_min_m: float = 0.5
    eval_max_m: float = 6.0
    dictionary: str = "DICT_4X4_50"
    seed: int = 0

    @property
    def boards(self) -> BoardViews:
        return BoardViews(self.marker_size_m, self.views_per_distance, self.supersample, self.dictionary)


def calibration_samples(camera: Camera, depth_model, distances_m: list[float], cfg: SimCalibrationConfig):
    """[(name, bgr, relative depth)] of the rendered boards, as ``calibrate`` takes photographs."""
    from cerlp_vln.sim.calibration_boards import render_calibration_views

    return [(name, bgr, depth_model(np.ascontiguousarray(bgr[..., ::-1]), depth_m=depth, camera=camera.name))
            for name, bgr, depth in render_calibration_views(camera, distances_m, cfg.boards)]


def calibrate_in_sim(emb: Embodiment, depth_model, cfg: SimCalibrationConfig = SimCalibrationConfig()
                     ) -> dict[str, ScaleCorrection]:
    """Alg. 1 for every camera on simulated ArUco boards at a near and a far distance."""
    from cerlp_vln.perception.calibration import MarkerDetector, calibrate

    out = {}
    for cam in emb.cameras:
        samples = calibration_samples(cam, depth_model, [cfg.near_m, cfg.far_m], cfg)
        try:
            res = calibrate(samples, MarkerDetector(cam.intrinsics, cfg.marker_size_m, cfg.dictionary), cfg.ridge)
        except InputError as exc:
            # calibrate's own hints name its options (--min-spread, the marker size), which the
            # commands that calibrate here (run, eval vln, ros) do not have: say what they can do.
            reason = str(exc).split(" (")[0]
            raise InputError(f"robot {emb.name}, camera {cam.name}: the depth scale calibration in simulation "
                             f"failed ({reason}): the camera does not see ArUco boards {cfg.near_m:g} and "
                             f"{cfg.far_m:g} m straight ahead (pitched up or down?); use --depth ground-truth, "
                             "or mount the camera level") from None
        out[cam.name] = res.correction
    return out


@dataclass(frozen=True)
class DepthSource:
    """RGB -> metric depth for one robot: a depth model with a scale correction per camera, or
    ``model=None`` when metric depth arrives with the frame (the renderer's, an RGB-D camera's)."""

    model: Any
    corrections: dict[str, ScaleCorrection]
    label: str


# (cameras, depth, noise, seed) -> corrections: rendering and fitting the boards costs seconds,
# and the result depends on nothing else (the depth model's noise is reseeded per episode).
_CALIBRATIONS: dict[tuple, dict[str, ScaleCorrection]] = {}


def build_depth(emb: Embodiment, depth: str, noise_std: float = 0.01, seed: int = 0,
                corrections: dict[str, ScaleCorrection] | None = None) -> DepthSource:
    """The depth source ``depth`` names (``DEPTHS_NOTE``). Without ``corrections`` (a robot's
    ``calibrate`` files) the scale is calibrated in simulation, once per process and camera set."""
    if depth == GROUND_TRUTH:
        return DepthSource(None, {}, "ground-truth metric depth from the renderer (no depth model)")
    from cerlp_vln.perception.depth import make_depth_model

    model = make_depth_model(depth, **({"noise_std": noise_std, "seed": seed} if depth == "simulated" else {}))
    label = getattr(model, "label", depth)
    if corrections is not None:
        return DepthSource(model, dict(corrections), label)
    key = (repr(emb.cameras), depth, noise_std, seed)
    if key not in _CALIBRATIONS:
        _CALIBRATIONS[key] = calibrate_in_sim(emb, model)
    if hasattr(model, "reseed_noise"):   # the same noise after this call, whether it calibrated or not
        model.reseed_noise(seed)
    return DepthSource(model, _CALIBRATIONS[key],
                       label + "; scale calibrated in simulation (Alg. 1, near + far ArUco boards)")


# -- the navigator --------------------------------------------------------------------------------
def build_safety(emb: Embodiment, safety: str | None):
    """The safety layer of ``emb`` from the safety config ``safety`` names (None: off)."""
    if safety is None:
        return None
    from cerlp_vln.planning.safety import SafetyLayer, load_safety_config

    return SafetyLayer(load_safety_config(safety, emb.name, limits=emb.limits), emb.body, emb.limits)


def build_navigator(emb: Embodiment, planner_name: str, depth: DepthSource, high_level=None,
                    decision_rate_hz: float = 1.0, control_period_s: float = 0.1,
                    goal_tolerance_m: float = 0.3, safety: str | None = None,
                    planner_overrides: tuple[str, ...] = (), decisions: DecisionTiming = DecisionTiming(),
                    worker=None) -> Navigator:
    """A Navigator for ``emb`` with the named local planner (``planner_overrides``: its KEY=VALUE
    overrides, e.g. ``weights=PATH``), the depth source, the high level (or None) and the safety
    layer of the safety config ``safety`` names (None: the planner's command as is)."""
    from cerlp_vln.planning import make_planner

    return Navigator(emb, make_planner(planner_name, planner_overrides), depth.model, depth.corrections, high_level,
                     1.0 / decision_rate_hz, control_period_s, goal_tolerance_m, build_safety(emb, safety), decisions,
                     worker)


def sim_navigator(emb: Embodiment, planner_name: str, depth: str, scorer, vln_cfg, depth_noise: float = 0.01,
                  seed: int = 0, control_period_s: float = 0.1, safety: str | None = None,
                  planner_overrides: tuple[str, ...] = (),
                  decisions: DecisionTiming = DecisionTiming()) -> tuple[Navigator, str]:
    """The simulator's VLN navigator (``run``, ``eval vln``): returns it and the depth label."""
    src = build_depth(emb, depth, depth_noise, seed)
    return build_navigator(emb, planner_name, src, build_high_level(emb, vln_cfg, scorer), vln_cfg.decision_rate_hz,
                           control_period_s, safety=safety, planner_overrides=planner_overrides,
                           decisions=decisions), src.label
