"""The scale calibration in simulation, judged (``calibrate --sim``; the paper's Table I).

For every camera of a robot: boards at a near and a far distance are rendered in front of
it (``Scene3D``), the depth model (here ``SimulatedRelativeDepth``) gives its relative
output, and ``MarkerDetector`` + ``calibrate`` fit (s1, s2) exactly as ``cerlp-vln
calibrate`` does on photographs. The fit is then judged on rendered room frames that were
not used for calibration: metric-depth MAE / RMSE against the renderer's depth over
``eval_min_m``-``eval_max_m`` (the paper's Table I), with the ablation the paper argues for
(one distance vs near + far; ridge vs plain least squares).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from cerlp_vln.app.assembly import SimCalibrationConfig, calibration_samples
from cerlp_vln.embodiment import Embodiment
from cerlp_vln.errors import CerlpError
from cerlp_vln.perception.calibration import MarkerDetector, calibrate
from cerlp_vln.perception.scale import ScaleCorrection

GENERIC_MAP = (0.45, 0.045)  # centre of SimulatedRelativeDepth's hidden-map range: "one map for every camera"
MAIN_FIT = "calibrated: near+far, ridge"   # the calibration `calibrate --sim` reports (the others: its ablation)


def depth_errors(pred_m: np.ndarray, gt_m: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, int]:
    """Absolute errors (m) where the truth is in [lo, hi] and the prediction valid; and the count invalid."""
    mask = np.isfinite(gt_m) & (gt_m >= lo) & (gt_m <= hi)
    valid = mask & np.isfinite(pred_m) & (pred_m > 0)
    return np.abs(pred_m[valid] - gt_m[valid]).astype(np.float64), int(mask.sum() - valid.sum())


def _stats(errs: list[np.ndarray], invalid: int) -> dict:
    e = np.concatenate(errs) if errs else np.zeros(0)
    n = e.size + invalid
    return {"mae_m": float(e.mean()) if e.size else float("nan"),
            "rmse_m": float(np.sqrt(np.mean(e ** 2))) if e.size else float("nan"),
            "valid_fraction": float(e.size / n) if n else float("nan"), "pixels": int(n)}


@dataclass
class CameraReport:
    camera: str
    hidden_map: tuple[float, float]
    fits: dict[str, dict] = field(default_factory=dict)   # ablation key -> calibration summary (or error)
    table: dict[str, dict] = field(default_factory=dict)  # method -> stats


def _require_main_fit(camera: str, fit: dict, cfg: SimCalibrationConfig) -> None:
    """The reported calibration of ``camera`` is a finite (s1, s2): else an error naming it, before
    the evaluation, rather than a table of NaN (a fit is never printed or written without one)."""
    if "error" in fit:
        raise CerlpError(f"camera {camera}: no calibration from boards at --near {cfg.near_m:g} / --far "
                         f"{cfg.far_m:g} m ({fit['error']})")
    if not (np.isfinite(fit["s1"]) and np.isfinite(fit["s2"])):
        raise CerlpError(f"camera {camera}: the fit at --near {cfg.near_m:g} / --far {cfg.far_m:g} m is not finite "
                         f"(s1 = {fit['s1']}, s2 = {fit['s2']})")


def run_sim_calibration(embodiment: Embodiment, depth_model, cfg: SimCalibrationConfig,
                        progress: Callable[[str], None] | None = None) -> dict:
    """Calibrate every camera of ``embodiment`` in simulation and evaluate on unseen room frames.

    ``depth_model`` takes ``(rgb, depth_m=, camera=)``; a ``hidden_map(camera)`` method, if
    present, adds the oracle row (the noise floor).
    """
    from cerlp_vln.sim.rooms import generate_room
    from cerlp_vln.sim.scene3d import Scene3D

    if not embodiment.cameras:
        raise CerlpError(f"robot {embodiment.name!r} has no cameras to calibrate")
    if not 0 < cfg.near_m < cfg.far_m:
        raise CerlpError(f"--near ({cfg.near_m}) must be positive and below --far ({cfg.far_m})")
    ablation = {"near+far": [cfg.near_m, cfg.far_m], "near only": [cfg.near_m], "far only": [cfg.far_m]}
    ridges = {"ridge": cfg.ridge, "plain LS": 0.0}
    reports: dict[str, CameraReport] = {}
    corrections: dict[str, dict[str, ScaleCorrection]] = {}
    for cam in embodiment.cameras:
        if progress:
            progress(f"calibrating {cam.name}")
        views = {d: calibration_samples(cam, depth_model, [d], cfg) for d in (cfg.near_m, cfg.far_m)}
        detector = MarkerDetector(cam.intrinsics, cfg.marker_size_m, cfg.dictionary)
        hidden = depth_model.hidden_map(cam.name) if hasattr(depth_model, "hidden_map") else (float("nan"),) * 2
        rep = CameraReport(cam.name, tuple(hidden))
        corr: dict[str, ScaleCorrection] = {"none (Z = 1/rel)": ScaleCorrection(1.0, 0.0),
                                            "generic map (not this camera's)": ScaleCorrection(*GENERIC_MAP)}
        for dkey, dists in ablation.items():
            samples = [s for d in dists for s in views[d]]
            for rkey, lam in ridges.items():
                key = f"calibrated: {dkey}, {rkey}"
                try:
                    res = calibrate(samples, detector, ridge=lam, min_depth_spread_m=0.0)
                except CerlpError as exc:
                    rep.fits[key] = {"error": str(exc)}
                    continue
                s = res.summary()
                s.pop("per_image")
                rep.fits[key] = s
                corr[key] = res.correction
        _require_main_fit(cam.name, rep.fits[MAIN_FIT], cfg)
        if np.all(np.isfinite(hidden)):
            corr["hidden map (oracle: noise floor)"] = ScaleCorrection(*hidden)
        reports[cam.name], corrections[cam.name] = rep, corr
    # Evaluation frames: rooms never seen by the calibration.
    errs: dict[str, dict[str, list]] = {c: {} for c in reports}
    invalid: dict[str, dict[str, int]] = {c: {} for c in reports}
    rng = np.random.default_rng(cfg.seed)
    w_max = max(c.intrinsics.width for c in embodiment.cameras)
    h_max = max(c.intrinsics.height for c in embodiment.cameras)
    for k in range(cfg.test_rooms):
        room = generate_room(cfg.seed + 1000 + k)
        if progress:
            progress(f"evaluating in {room.world.name}")
        with Scene3D(room.scene, w_max, h_max) as scene:
            for p in range(cfg.poses_per_room):
                x, y, yaw = room.start_pose
                pose = (x, y, yaw + (0.0 if p == 0 else rng.uniform(-np.pi, np.pi)))
                for cam in embodiment.cameras:
                    rgb, depth, _ = scene.render(pose, cam, segmentation=False)
                    rel = depth_model(rgb, depth_m=depth, camera=cam.name)
                    for method, c in corrections[cam.name].items():
                        e, bad = depth_errors(c.metric_depth(rel), depth, cfg.eval_min_m, cfg.eval_max_m)
                        errs[cam.name].setdefault(method, []).append(e)
                        invalid[cam.name][method] = invalid[cam.name].get(method, 0) + bad
    pooled: dict[str, dict] = {}
    methods = list(dict.fromkeys(m for c in corrections.values() for m in c))
    for method in methods:
        all_e = [e for c in reports if method in errs[c] for e in errs[c][method]]
        all_bad = sum(invalid[c].get(method, 0) for c in reports)
        pooled[method] = _stats(all_e, all_bad)
        for c, rep in reports.items():
            if method in errs[c]:
                rep.table[method] = _stats(errs[c][method], invalid[c][method])
    return {"robot": embodiment.name, "depth_source": getattr(depth_model, "label", str(depth_model)),
            "config": {k: getattr(cfg, k) for k in cfg.__dataclass_fields__},
            "eval_range_m": [cfg.eval_min_m, cfg.eval_max_m],
            "cameras": {c: {"hidden_map": r.hidden_map, "fits": r.fits, "table": r.table} for c, r in reports.items()},
            "pooled": pooled}
