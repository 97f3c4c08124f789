"""Scale calibration in simulation: ArUco boards rendered by MuJoCo, then Alg. 1 as on real images.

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

import cv2
import numpy as np

from cerlp_vln.embodiment import Camera, Embodiment
from cerlp_vln.errors import CerlpError
from cerlp_vln.perception.calibration import MarkerDetector, aruco_dictionary, calibrate
from cerlp_vln.perception.scale import ScaleCorrection
from cerlp_vln.perception.synthetic_scenes import ArucoBoard, board_facing_camera

BOARD_SCALE = 1.6          # board side / marker side (white quiet zone), as synthetic_scenes
GENERIC_MAP = (0.45, 0.045)  # centre of SimulatedRelativeDepth's hidden-map range: "one map for every camera"


@dataclass(frozen=True)
class SimCalibrationConfig:
    marker_size_m: float = 0.5      # black square side; large, so the far boards span ~30 px
    near_m: float = 1.0
    far_m: float = 3.0
    views_per_distance: int = 2     # each with differently tilted boards
    supersample: int = 3            # board images rendered at 3x and area-averaged, as a sensor integrates
    ridge: float = 1e-3
    test_rooms: int = 3             # rooms (seeds seed+1000+k) rendered for the evaluation
    poses_per_room: int = 2
    eval_min_m: float = 0.5
    eval_max_m: float = 6.0
    dictionary: str = "DICT_4X4_50"
    seed: int = 0


def board_parts(boards: list[ArucoBoard], world_from_optical: np.ndarray, dictionary: str):
    """Thin textured boxes for ``boards`` (poses in the optical frame), their textures and PNG assets."""
    from cerlp_vln.sim.mjcf import Material, Part, Texture, quat_from_matrix

    dic = aruco_dictionary(dictionary)
    parts, textures, materials, assets = [], [], [], {}
    for k, b in enumerate(boards):
        tex_px = 400
        marker_px = int(round(tex_px / b.board_scale))
        img = np.full((tex_px, tex_px), 255, np.uint8)
        off = (tex_px - marker_px) // 2
        img[off:off + marker_px, off:off + marker_px] = cv2.aruco.generateImageMarker(dic, b.marker_id, marker_px)
        ok, png = cv2.imencode(".png", cv2.cvtColor(img, cv2.COLOR_GRAY2BGR))
        name = f"aruco{k}"
        assets[f"{name}.png"] = png.tobytes()
        textures.append(Texture(name, None, file=f"{name}.png"))
        materials.append(Material(name, name, specular=0.0))
        rot = world_from_optical[:3, :3] @ b.rotation       # world_from_board
        centre = world_from_optical[:3, :3] @ b.translation_m + world_from_optical[:3, 3]
        half = b.marker_size_m * b.board_scale / 2.0
        # The box's +z face is the printed side, in the board plane; the box lies behind it.
        parts.append(Part("box", (half, half, 0.005), tuple(centre - 0.005 * rot[:, 2]), -1, quat_from_matrix(rot),
                          material=name))
    return parts, textures, materials, assets


def boards_at(camera: Camera, distance_m: float, cfg: SimCalibrationConfig, view: int) -> list[ArucoBoard]:
    """As many boards as fit side by side at ``distance_m`` (1-3), tilted by +-0.35 rad, ids distinct."""
    intr = camera.intrinsics
    side = cfg.marker_size_m * BOARD_SCALE
    half_w = 0.8 * distance_m * min(intr.cx + 0.5, intr.width - intr.cx - 0.5) / intr.fx - side / 2
    xs = [0.0] if half_w < 0.6 * side else ([-half_w, half_w] if half_w < 1.1 * side else [-half_w, 0.0, half_w])
    sign = 1.0 if view % 2 == 0 else -1.0
    return [board_facing_camera(3 * view + i, cfg.marker_size_m, x, 0.05 * (i - 1) * distance_m * (view % 2),
                                distance_m * (1.0 + 0.05 * i), yaw_rad=sign * 0.35 * (1 - 2 * (i % 2)),
                                pitch_rad=0.1 * sign)
            for i, x in enumerate(xs)]


def render_calibration_views(camera: Camera, distances_m: list[float], cfg: SimCalibrationConfig):
    """[(name, bgr image, ground-truth depth_m)] of boards at every distance, robot at the origin."""
    from cerlp_vln.sim.mjcf import FLOOR_MATERIALS, FLOOR_TEXTURES, SceneSpec
    from cerlp_vln.sim.scene3d import Scene3D, world_from_base_se3

    world_from_optical = world_from_base_se3((0.0, 0.0, 0.0)) @ camera.base_from_optical
    out = []
    for d in distances_m:
        for view in range(cfg.views_per_distance):
            parts, tex, mats, assets = board_parts(boards_at(camera, d, cfg, view), world_from_optical, cfg.dictionary)
            spec = SceneSpec(tuple(parts), FLOOR_TEXTURES + tuple(tex), FLOOR_MATERIALS + tuple(mats), assets,
                             name=f"aruco_{camera.name}_{d:g}m")
            intr, ss = camera.intrinsics, max(1, cfg.supersample)
            with Scene3D(spec, intr.width * ss, intr.height * ss) as scene:
                # Without anti-aliasing, ArUco corners come out biased by a fraction of a pixel
                # (a ~0.5 % depth bias through PnP at 1 m); an area-averaged image is a sensor's.
                big, _, _ = scene.render((0.0, 0.0, 0.0), camera, (intr.height * ss, intr.width * ss), False)
                _, depth, _ = scene.render((0.0, 0.0, 0.0), camera, segmentation=False)
            rgb = cv2.resize(big, (intr.width, intr.height), interpolation=cv2.INTER_AREA) if ss > 1 else big
            out.append((f"{camera.name}_{d:g}m_view{view}", np.ascontiguousarray(rgb[..., ::-1]), depth))
    return out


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
        views = {d: [] for d in (cfg.near_m, cfg.far_m)}
        for name, bgr, depth in render_calibration_views(cam, [cfg.near_m, cfg.far_m], cfg):
            rgb = bgr[..., ::-1]
            rel = depth_model(np.ascontiguousarray(rgb), depth_m=depth, camera=cam.name)
            views[cfg.near_m if f"_{cfg.near_m:g}m_" in name else cfg.far_m].append((name, bgr, rel))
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
