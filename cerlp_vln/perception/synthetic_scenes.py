"""Analytic scenes rendered exactly: a floor, axis-aligned boxes, ArUco boards.

These are the ground truth for perception tests, the shipped example and the benchmarks:
every depth is a closed-form ray intersection, so a test compares against geometry worked
out by hand. (Full 3D scenes with furniture are rendered by MuJoCo in ``sim/``.)
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from cerlp_vln.aruco_boards import ArucoBoard, aruco_dictionary, board_texture
from cerlp_vln.embodiment import Camera, Intrinsics
from cerlp_vln.perception.visual_to_scan import CameraRays, normalized_rays


@dataclass(frozen=True)
class Box:
    """Axis-aligned box in the base frame (m)."""

    x_min: float
    x_max: float
    y_min: float
    y_max: float
    z_min: float
    z_max: float


def render_depth(camera: Camera, boxes: list[Box], floor: bool = True, shape: tuple[int, int] | None = None,
                 max_depth_m: float = np.inf) -> np.ndarray:
    """(H, W) optical-z depth (m) of the scene seen by ``camera``; inf where the ray hits nothing."""
    rays = CameraRays.build(camera, shape)
    o, d = rays.origin_base.astype(np.float64), rays.rays_base.astype(np.float64)
    # Rays have optical z = 1, so the ray parameter t *is* the optical depth Z.
    best = np.full(d.shape[0], np.inf)
    if floor:
        with np.errstate(divide="ignore", invalid="ignore"):
            t = -o[2] / d[:, 2]
        best = np.where((d[:, 2] < 0) & (t > 0), t, best)
    for b in boxes:
        lo, hi = np.array([b.x_min, b.y_min, b.z_min]), np.array([b.x_max, b.y_max, b.z_max])
        with np.errstate(divide="ignore", invalid="ignore"):
            t1, t2 = (lo - o) / d, (hi - o) / d
        t_near = np.nanmax(np.minimum(t1, t2), axis=1)
        t_far = np.nanmin(np.maximum(t1, t2), axis=1)
        hit = (t_near <= t_far) & (t_far > 0)
        t_hit = np.where(t_near > 0, t_near, 0.0)  # a camera inside a box sees it at 0
        best = np.where(hit & (t_hit < best), t_hit, best)
    best[best > max_depth_m] = np.inf
    return best.reshape(rays.shape).astype(np.float32)


def render_aruco_view(intr: Intrinsics, boards: list[ArucoBoard], dictionary: str = "DICT_4X4_50",
                      background_depth_m: float = 12.0, background_gray: int = 90,
                      supersample: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Render boards into a (H, W, 3) uint8 image (anti-aliased by supersampling) and its depth (m)."""
    dic = aruco_dictionary(dictionary)
    s = supersample
    K_ss = intr.scaled(intr.width * s, intr.height * s).K
    img = np.full((intr.height * s, intr.width * s), background_gray, np.uint8)
    rays = normalized_rays(intr)  # (H*W, 3), optical
    depth = np.full(rays.shape[0], background_depth_m)
    # Far boards first, so nearer ones paint over them.
    for b in sorted(boards, key=lambda b: -b.translation_m[2]):
        tex, marker_px = board_texture(b, dic)
        tex_px = tex.shape[0]
        ppm = marker_px / b.marker_size_m  # texture pixels per metre
        c = (tex_px - 1) / 2.0
        # texture pixel (a, b) -> board plane (x, y): x = (a - c)/ppm, y = -(b - c)/ppm
        board_from_tex = np.array([[1 / ppm, 0, -c / ppm], [0, -1 / ppm, c / ppm], [0, 0, 1]])
        rt = np.column_stack([b.rotation[:, 0], b.rotation[:, 1], b.translation_m])
        H = K_ss @ rt @ board_from_tex
        warped = cv2.warpPerspective(tex, H, (img.shape[1], img.shape[0]), flags=cv2.INTER_LINEAR,
                                     borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        mask = cv2.warpPerspective(np.ones_like(tex), H, (img.shape[1], img.shape[0]), flags=cv2.INTER_NEAREST)
        img[mask > 0] = warped[mask > 0]
        # Depth: ray-plane intersection, inside the board square.
        n = b.rotation[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (n @ b.translation_m) / (rays @ n)
        p_board = (rays * t[:, None] - b.translation_m) @ b.rotation  # board-frame coordinates
        half = b.marker_size_m * b.board_scale / 2.0
        inside = (t > 0) & (np.abs(p_board[:, 0]) <= half) & (np.abs(p_board[:, 1]) <= half)
        depth = np.where(inside & (t < depth), t, depth)
    small = cv2.resize(img, (intr.width, intr.height), interpolation=cv2.INTER_AREA)
    return cv2.cvtColor(small, cv2.COLOR_GRAY2BGR), depth.reshape(intr.height, intr.width).astype(np.float32)


def relative_from_metric(depth_m: np.ndarray, s1: float, s2: float, noise_std: float = 0.0,
                         rng: np.random.Generator | None = None) -> np.ndarray:
    """What a depth model would output if 1/Z = s1 * rel + s2 held exactly, plus Gaussian noise on rel."""
    rel = (1.0 / depth_m.astype(np.float64) - s2) / s1
    if noise_std:
        rel = rel + (rng or np.random.default_rng(0)).normal(0.0, noise_std, rel.shape)
    return rel.astype(np.float32)


# The shipped example: a corridor with a wall ahead, a box on the left, a low step on the
# right (below h_min? no: 0.12 m, an obstacle) and a shelf overhanging at 0.9 m.
EXAMPLE_BOXES = [
    Box(3.0, 3.3, -4.0, 4.0, 0.0, 2.5),    # wall 3 m ahead
    Box(1.2, 1.7, 0.5, 1.1, 0.0, 0.6),     # box on the left
    Box(1.8, 2.4, -1.0, -0.6, 0.0, 0.12),  # low step on the right
    Box(0.8, 1.4, -0.4, 0.2, 0.9, 1.0),    # shelf overhead (a short robot passes under it)
    Box(-4.0, 3.0, 1.8, 2.0, 0.0, 2.5),    # left corridor wall
    Box(-4.0, 3.0, -2.0, -1.8, 0.0, 2.5),  # right corridor wall
]
EXAMPLE_S1, EXAMPLE_S2 = 0.42, 0.03   # the hidden affine map of the example's "depth model"
