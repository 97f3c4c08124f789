"""Camera-derived scans in training: what the policy sees when its scan comes from cameras.

CeRLP's scan is a virtual laser scan from monocular depth (paper Sec. IV), not a lidar: it covers
only the cameras' horizontal field of view, and it carries depth artefacts. Rendering cameras in
training is too slow here (MuJoCo ~13 ms per camera, ``evaluation.camera_sensor``), so the 2D
simulator's exact ranges are degraded instead, per episode:

  * a field of view from a shipped robot's cameras (``configs/robots``): Jackal's 75 deg front
    camera with the lidar for the rest (``camera_lidar``), or DMR1-7's cameras and nothing else
    (``camera``), or the lidar alone (``lidar``, the shipped policy's only sensor);
  * a scale error of the calibration (one factor per episode) and a relative noise per beam (the
    error of metric depth from relative depth grows with the distance);
  * edge blur: a beam beside a depth jump takes a value between the near and the far surface
    (mixed pixels of a depth model at object boundaries);
  * missing returns (no return: range_max) at random and beyond the camera's useful range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from cerlp_vln.config import list_configs
from cerlp_vln.embodiment import load_embodiment

MODES = ("lidar", "camera_lidar", "camera")


@dataclass(frozen=True)
class SensorMix:
    """Weights of each sensor mode over episodes, and the depth artefacts of camera beams."""

    lidar: float = field(default=1.0, metadata={"min": 0.0})         # the 360 deg lidar only
    camera_lidar: float = field(default=0.0, metadata={"min": 0.0})  # front camera + lidar elsewhere
    camera: float = field(default=0.0, metadata={"min": 0.0})        # cameras only, nothing elsewhere
    noise_rel: float = field(default=0.03, metadata={"min": 0.0})    # std of the relative error per beam
    scale_error: float = field(default=0.05, metadata={"min": 0.0})  # per-episode factor in 1 +- this
    dropout: float = field(default=0.03, metadata={"min": 0.0, "max": 1.0})   # missing returns
    edge_blur: float = field(default=0.5, metadata={"min": 0.0, "max": 1.0})  # beams beside a jump
    edge_jump_m: float = field(default=0.3, metadata={"min": 0.0})   # what counts as a depth jump
    camera_range_max_m: float = field(default=6.0, metadata={"min": 0.1})    # no return beyond

    def weights(self) -> np.ndarray:
        w = np.array([self.lidar, self.camera_lidar, self.camera], float)
        if w.sum() <= 0:
            raise ValueError("sensor mix: at least one of lidar, camera_lidar, camera must be > 0")
        return w / w.sum()


@lru_cache(maxsize=8)
def camera_masks(n_beams: int) -> dict[str, np.ndarray]:
    """Per mode with cameras, (k, n_beams) bool: the beams (of a 360 deg lidar, beam i at
    -pi + (i + 1/2) 2 pi / n) each shipped robot's cameras see; ``camera_lidar`` from robots with a
    lidar, ``camera`` from those without."""
    a = -math.pi + (np.arange(n_beams) + 0.5) * 2 * math.pi / n_beams
    out: dict[str, list[np.ndarray]] = {"camera_lidar": [], "camera": []}
    for name in list_configs("robots"):
        emb = load_embodiment(name)
        if not emb.cameras:
            continue
        seen = np.zeros(n_beams, bool)
        for cam in emb.cameras:
            d = (a - cam.mount.yaw + math.pi) % (2 * math.pi) - math.pi
            seen |= np.abs(d) <= cam.intrinsics.hfov_rad / 2
        out["camera_lidar" if emb.lidar is not None else "camera"].append(seen)
    return {k: np.unique(np.array(v), axis=0) for k, v in out.items() if v}


def degrade(ranges: np.ndarray, mode: np.ndarray, seen: np.ndarray, scale: np.ndarray, mix: SensorMix,
            range_max_m: float, rng: np.random.Generator) -> np.ndarray:
    """(k, n) ranges (m) of a 360 deg lidar -> what each episode's sensor gives.

    mode (k,) index into ``MODES``; seen (k, n) the camera beams; scale (k,) the calibration factor.
    """
    r = np.asarray(ranges, np.float32)
    cam = seen & (mode[:, None] > 0)
    if not cam.any():
        return r
    left, right = np.roll(r, 1, axis=1), np.roll(r, -1, axis=1)
    lo, hi = np.minimum(np.minimum(left, right), r), np.maximum(np.maximum(left, right), r)
    blur = cam & (hi - lo > mix.edge_jump_m) & (rng.random(r.shape) < mix.edge_blur)
    d = np.where(blur, lo + rng.random(r.shape, np.float32) * (hi - lo), r)
    d = d * scale[:, None].astype(np.float32) * (1.0 + mix.noise_rel * rng.standard_normal(r.shape, np.float32))
    missing = (rng.random(r.shape) < mix.dropout) | (d > mix.camera_range_max_m) | (r >= range_max_m)
    d = np.where(missing, range_max_m, np.maximum(d, 0.0))
    out = np.where(cam, d, r)
    return np.where((mode[:, None] == 2) & ~seen, range_max_m, out).astype(np.float32)
