"""What a planner sees when its scan comes from cameras (CeRLP's point): the BARN world rendered
by MuJoCo from the robot's cameras, a depth model, the scale correction calibrated in
simulation (Alg. 1), visual-to-scan (Alg. 2), and, for ``camera+lidar``, the lidar filling the
bins outside the cameras' field of view (the paper's 75 deg camera + 285 deg lidar).
"""

from __future__ import annotations


import numpy as np

from cerlp_vln.embodiment import Embodiment
from cerlp_vln.errors import InputError
from cerlp_vln.geometry import wrap_angle
from cerlp_vln.scan import Scan, ScanGrid, fuse_min, rebin

SENSORS = ("lidar", "camera+lidar", "camera")


def camera_bins(emb: Embodiment, grid: ScanGrid) -> np.ndarray:
    """(bins,) bool: the bins some camera sees (its horizontal field of view about its yaw)."""
    seen = np.zeros(grid.bins, bool)
    a = grid.angles()
    for cam in emb.cameras:
        half = cam.intrinsics.hfov_rad / 2.0
        d = wrap_angle(a - cam.mount.yaw)
        seen |= np.abs(d) <= half
    return seen


class CameraScanner:
    """Per tick: pose -> the planner's scan from cameras (+ lidar outside their view)."""

    def __init__(self, emb: Embodiment, world_spec, sensor: str, depth: str = "simulated", seed: int = 0,
                 noise_seed=None, crowd=None):
        from cerlp_vln.app.assembly import build_depth
        from cerlp_vln.perception.visual_to_scan import VisualToScan
        from cerlp_vln.sim.mjcf import barn_scene
        from cerlp_vln.sim.scene3d import Scene3D

        if sensor not in SENSORS[1:]:
            raise InputError(f"--sensor must be one of {', '.join(SENSORS)}, got {sensor!r}")
        if not emb.cameras:
            raise InputError(f"robot {emb.name!r} has no cameras: --sensor {sensor} needs one")
        self.emb, self.sensor = emb, sensor
        src = build_depth(emb, depth, seed=seed)
        self.model, self.corrections = src.model, src.corrections
        if hasattr(self.model, "reseed_noise"):   # the trial's frames must not depend on the trial order
            self.model.reseed_noise(noise_seed if noise_seed is not None else seed)
        self.v2s = VisualToScan(emb)
        self.grid = self.v2s.grid
        self.lidar_mask = ~camera_bins(emb, self.grid)   # bins left to the lidar
        w = max(c.intrinsics.width for c in emb.cameras)
        h = max(c.intrinsics.height for c in emb.cameras)
        self.scene = Scene3D(barn_scene(world_spec, crowd), w, h)

    def set_people(self, xy: np.ndarray) -> None:
        """Where the crowd's people stand this tick (the 2D world's ``people``)."""
        self.scene.set_people(xy)

    def close(self) -> None:
        self.scene.close()

    def scan(self, pose_world: np.ndarray, lidar_scan: Scan | None) -> Scan:
        depths = {}
        # RGB only for a depth model that reads it: the simulated one reads the depth alone (one flat pass).
        reads_rgb = self.model is not None and getattr(self.model, "needs_rgb", True)
        for cam in self.emb.cameras:
            rgb, depth_m, _ = self.scene.render(tuple(pose_world), cam, segmentation=False, rgb=reads_rgb)
            if self.model is None:
                depths[cam.name] = depth_m
            else:
                rel = self.model(rgb, depth_m=depth_m, camera=cam.name)
                depths[cam.name] = self.corrections[cam.name].metric_depth(rel)
        scan = self.v2s(depths)
        if self.sensor == "camera+lidar" and lidar_scan is not None:
            m = self.emb.lidar.mount
            lid = rebin(lidar_scan, self.grid, m.x, m.y, m.yaw)
            lid = Scan(self.grid, np.where(self.lidar_mask, lid.ranges, self.grid.range_max).astype(np.float32))
            scan = fuse_min([scan, lid])
        return scan
