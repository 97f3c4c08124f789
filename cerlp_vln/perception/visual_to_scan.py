"""Visual-to-scan abstraction (paper Sec. IV-C, Alg. 2): metric depth -> virtual laser scan.

Back-project every valid pixel with the intrinsics, move it into the base frame with the
camera mount, keep ``h_min < z < h_max`` (the floor and whatever passes over the robot
vanish), and keep the minimum range per angular bin. What depends only on the camera, the
base-frame ray of every pixel, is computed once per camera and image size (``CameraRays``);
a frame is then a few multiply-adds, a mask and a minimum per bin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from cerlp_vln.embodiment import Camera, Embodiment, Intrinsics
from cerlp_vln.scan import Scan, ScanGrid, fuse_min, rebin
from cerlp_vln.perception import kernels


@dataclass(frozen=True)
class CameraRays:
    """Per-pixel rays of one camera in the base frame: point = origin + Z * ray (Z = optical depth)."""

    origin_base: np.ndarray  # (3,) optical centre in the base frame (m)
    rays_base: np.ndarray    # (H*W, 3) float32, optical z component 1
    shape: tuple[int, int]   # (H, W) of the depth image

    @classmethod
    def build(cls, camera: Camera, shape: tuple[int, int] | None = None) -> "CameraRays":
        intr = camera.intrinsics
        if shape is not None and shape != (intr.height, intr.width):
            intr = intr.scaled(shape[1], shape[0])
        rays_opt = normalized_rays(intr)
        base_from_opt = camera.base_from_optical
        rays_base = (rays_opt @ base_from_opt[:3, :3].T).astype(np.float32)
        return cls(base_from_opt[:3, 3].copy(), rays_base, (intr.height, intr.width))


def normalized_rays(intr: Intrinsics) -> np.ndarray:
    """(H*W, 3) undistorted optical-frame rays (x/z, y/z, 1) of every pixel centre."""
    u, v = np.meshgrid(np.arange(intr.width, dtype=np.float64), np.arange(intr.height, dtype=np.float64))
    pix = np.stack([u.ravel(), v.ravel()], axis=1).reshape(-1, 1, 2)
    dist = np.asarray(intr.distortion, dtype=np.float64)
    if intr.distortion_model == "equidistant" and dist.size:
        xy = cv2.fisheye.undistortPoints(pix, intr.K, dist).reshape(-1, 2)
    elif dist.size and np.any(dist != 0):
        xy = cv2.undistortPoints(pix, intr.K, dist).reshape(-1, 2)
    else:  # pinhole: K^-1 [u, v, 1], exactly
        xy = np.stack([(pix[:, 0, 0] - intr.cx) / intr.fx, (pix[:, 0, 1] - intr.cy) / intr.fy], axis=1)
    return np.concatenate([xy, np.ones((xy.shape[0], 1))], axis=1)


class VisualToScan:
    """Turn one metric depth image per camera (and an optional lidar scan) into one scan.

    Args:
        embodiment: cameras, body height (h_max by default) and scan layout.
        grid: the output scan layout; default from ``embodiment.scan``.
    """

    def __init__(self, embodiment: Embodiment, grid: ScanGrid | None = None,
                 h_min: float | None = None, h_max: float | None = None):
        sc = embodiment.scan
        self.embodiment = embodiment
        self.grid = grid or ScanGrid(sc.bins, math.radians(sc.fov_deg), sc.range_min, sc.range_max)
        self.h_min = sc.h_min if h_min is None else h_min
        self.h_max = embodiment.h_max if h_max is None else h_max
        self._rays: dict[tuple[Camera, tuple[int, int]], CameraRays] = {}

    def rays(self, camera: Camera, shape: tuple[int, int]) -> CameraRays:
        key = (camera, shape)  # the whole camera: a changed intrinsic or mount must not hit a stale entry
        if key not in self._rays:
            self._rays[key] = CameraRays.build(camera, shape)
        return self._rays[key]

    def camera_scan(self, camera: Camera, depth_m: np.ndarray) -> Scan:
        """Scan of one camera's (H, W) metric depth (NaN, inf or <= 0 are invalid pixels)."""
        depth_m = np.ascontiguousarray(depth_m, dtype=np.float32)
        if depth_m.ndim != 2:
            raise ValueError(f"depth for camera {camera.name!r} must be (H, W), got shape {depth_m.shape}")
        rays = self.rays(camera, depth_m.shape)
        g = self.grid
        ranges = np.full(g.bins, g.range_max, dtype=np.float32)
        kernels.project_min(depth_m.ravel(), rays.rays_base, rays.origin_base.astype(np.float32),
                            np.float32(self.h_min), np.float32(self.h_max),
                            np.float32(g.range_min), np.float32(g.range_max),
                            np.float32(-g.fov_rad / 2.0), np.float32(g.angle_increment),
                            g.full_circle, ranges)
        return Scan(g, ranges)

    def __call__(self, depths_m: dict[str, np.ndarray], lidar: Scan | None = None) -> Scan:
        """Fuse every camera's scan (and the lidar's, re-binned from its mount) by minimum per bin."""
        scans = [self.camera_scan(self.embodiment.camera(name), d) for name, d in depths_m.items()]
        if lidar is not None:
            m = self.embodiment.lidar.mount if self.embodiment.lidar else None
            scans.append(rebin(lidar, self.grid, m.x, m.y, m.yaw) if m else rebin(lidar, self.grid))
        if not scans:
            return self.grid.empty()
        return fuse_min(scans)


def visual_to_scan_reference(camera: Camera, depth_m: np.ndarray, grid: ScanGrid,
                             h_min: float, h_max: float) -> Scan:
    """Alg. 2 literally, one pixel at a time: the oracle for tests and the benchmark's reference."""
    intr = camera.intrinsics
    h, w = depth_m.shape
    if (h, w) != (intr.height, intr.width):
        intr = intr.scaled(w, h)
    t = camera.base_from_optical
    r_ext, t_ext = t[:3, :3], t[:3, 3]
    ranges = [grid.range_max] * grid.bins
    for vp in range(h):
        for up in range(w):
            z = float(depth_m[vp, up])
            if not (math.isfinite(z) and z > 0):
                continue
            if intr.distortion and any(intr.distortion):
                xn, yn = cv2.undistortPoints(np.array([[[up, vp]]], float), intr.K,
                                             np.asarray(intr.distortion)).ravel()
                p_cam = np.array([xn * z, yn * z, z])
            else:
                p_cam = np.array([(up - intr.cx) * z / intr.fx, (vp - intr.cy) * z / intr.fy, z])
            p_rob = r_ext @ p_cam + t_ext
            if not (h_min < p_rob[2] < h_max):
                continue
            r = math.hypot(p_rob[0], p_rob[1])
            if not (grid.range_min <= r < grid.range_max):
                continue
            k = int(grid.bin_index(np.array([math.atan2(p_rob[1], p_rob[0])]))[0])
            if k >= 0:
                ranges[k] = min(ranges[k], r)
    return Scan(grid, np.asarray(ranges, dtype=np.float32))
