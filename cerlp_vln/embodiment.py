"""What the planner is told about a robot: body, limits, cameras, lidar, scan layout.

Robot configs live in ``configs/robots/*.yaml``; camera intrinsics in the ROS
``camera_info`` YAML that ``camera_calibration`` writes (``configs/cameras/*.yaml``), so a
user's calibrated camera drops in unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from cerlp_vln.config import (CONFIG_ROOT, apply_overrides, from_dict, load_yaml, non_negative,
                              positive, resolve_config)
from cerlp_vln.errors import ConfigError
from cerlp_vln.geometry import BODY_FROM_OPTICAL, rotation_from_rpy, se3


@dataclass(frozen=True)
class Body:
    """Rectangular footprint about the drive centre, and the height that bounds obstacles (m)."""

    l_front: float = field(metadata=positive())  # drive centre -> front edge
    l_rear: float = field(metadata=positive())   # drive centre -> rear edge
    width: float = field(metadata=positive())    # full width, symmetric about the x axis
    height: float = field(metadata=positive())   # top of the robot: h_max of the height filter

    def corners_base(self) -> np.ndarray:
        """(4, 2) footprint corners in the base frame, counter-clockwise from front-left."""
        hw = self.width / 2.0
        return np.array([[self.l_front, hw], [-self.l_rear, hw], [-self.l_rear, -hw], [self.l_front, -hw]])


@dataclass(frozen=True)
class Limits:
    """Velocity and acceleration limits (SI: m/s, rad/s, m/s^2, rad/s^2)."""

    v_max: float = field(metadata=positive())
    w_max: float = field(metadata=positive())
    a_v_max: float = field(metadata=positive())
    a_w_max: float = field(metadata=positive())


@dataclass(frozen=True)
class Mount:
    """Pose of a sensor body (REP-103 axes) in the base frame: metres and radians."""

    x: float = 0.0
    y: float = 0.0
    z: float = field(default=0.0, metadata=non_negative())   # the base frame's z = 0 is the floor
    roll: float = 0.0
    pitch: float = 0.0  # positive looks down
    yaw: float = 0.0    # positive looks left

    def base_from_sensor(self) -> np.ndarray:
        """4x4 transform of the sensor body frame into the base frame."""
        return se3(rotation_from_rpy(self.roll, self.pitch, self.yaw), np.array([self.x, self.y, self.z]))


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics and distortion, as in ``sensor_msgs/CameraInfo``."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion_model: str = "plumb_bob"
    distortion: tuple[float, ...] = ()

    @property
    def K(self) -> np.ndarray:  # noqa: N802 (the usual name)
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def hfov_rad(self) -> float:
        """Horizontal field of view of the pinhole model."""
        return math.atan2(self.cx + 0.5, self.fx) + math.atan2(self.width - self.cx - 0.5, self.fx)

    def scaled(self, width: int, height: int) -> "Intrinsics":
        """The same camera at another image size (a depth model's output, say)."""
        sx, sy = width / self.width, height / self.height
        # Pixel centres: u' + 0.5 = s (u + 0.5).
        return Intrinsics(width, height, self.fx * sx, self.fy * sy, (self.cx + 0.5) * sx - 0.5,
                          (self.cy + 0.5) * sy - 0.5, self.distortion_model, self.distortion)


_CAMERA_INFO_KEYS = {"image_width", "image_height", "camera_name", "camera_matrix", "distortion_model",
                     "distortion_coefficients", "rectification_matrix", "projection_matrix"}
_DISTORTION_LENGTHS = {"plumb_bob": (5,), "rational_polynomial": (8,), "equidistant": (4,)}


def _matrix(data: dict[str, Any], key: str, shape: tuple[int, int] | None, source: str) -> np.ndarray:
    m = data.get(key)
    if not isinstance(m, dict) or not {"rows", "cols", "data"} <= set(m):
        raise ConfigError(source, key, "must be a mapping with rows, cols and data")
    rows, cols, values = m["rows"], m["cols"], m["data"]
    if not (_is_int(rows) and _is_int(cols) and isinstance(values, list)) or rows < 0 or cols < 0:
        raise ConfigError(source, key, "rows and cols must be integers >= 0 and data a list")
    for i, v in enumerate(values):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ConfigError(source, f"{key}.data[{i}]", f"must be a number, got {v!r}")
    if len(values) != rows * cols:
        raise ConfigError(source, key, f"data has {len(values)} entries, rows*cols = {rows * cols}")
    if shape is not None and (rows, cols) != shape:
        raise ConfigError(source, key, f"must be {shape[0]}x{shape[1]}, got {rows}x{cols}")
    try:
        arr = np.asarray(values, dtype=float).reshape(rows, cols) if values else np.zeros((rows, cols))
    except OverflowError:
        raise ConfigError(source, key, "has non-finite entries") from None
    if not np.all(np.isfinite(arr)):
        raise ConfigError(source, key, "has non-finite entries")
    return arr


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


# px: a 16 x 16 image is already useless to a depth model or CLIP (below it MuJoCo's framebuffer
# fails: image_width 1 crashed it); 4096 is past a 4K camera and a frame MuJoCo allocates quickly.
MIN_IMAGE_SIDE = 16
MAX_IMAGE_SIDE = 4096


def intrinsics_from_camera_info(data: dict[str, Any], source: str) -> Intrinsics:
    """Parse a ``camera_info`` mapping (the YAML of ``camera_calibration``)."""
    unknown = sorted(set(data) - _CAMERA_INFO_KEYS)
    if unknown:
        raise ConfigError(source, unknown[0], f"unknown key (expected one of: {', '.join(sorted(_CAMERA_INFO_KEYS))})")
    for key in ("image_width", "image_height", "camera_matrix"):
        if key not in data:
            raise ConfigError(source, key, "missing required key")
    w, h = data["image_width"], data["image_height"]
    for key, val in (("image_width", w), ("image_height", h)):
        if not _is_int(val) or not MIN_IMAGE_SIDE <= val <= MAX_IMAGE_SIDE:
            raise ConfigError(source, key, f"must be a positive integer from {MIN_IMAGE_SIDE} to {MAX_IMAGE_SIDE} "
                                           f"(pixels), got {val!r}")
    k = _matrix(data, "camera_matrix", (3, 3), source)
    if k[0, 0] <= 0 or k[1, 1] <= 0 or k[0, 1] != 0 or np.any(k[1:, 0] != 0) or k[2, 1] != 0 or k[2, 2] != 1:
        raise ConfigError(source, "camera_matrix",
                          "must be [fx, 0, cx, 0, fy, cy, 0, 0, 1] with fx, fy > 0")
    model = data.get("distortion_model", "plumb_bob")
    if not isinstance(model, str) or model not in _DISTORTION_LENGTHS:
        raise ConfigError(source, "distortion_model", f"unsupported {model!r} (known: {', '.join(_DISTORTION_LENGTHS)})")
    dist: tuple[float, ...] = ()
    if "distortion_coefficients" in data:
        d = _matrix(data, "distortion_coefficients", None, source).ravel()
        if d.size and d.size not in _DISTORTION_LENGTHS[model]:
            raise ConfigError(source, "distortion_coefficients",
                              f"{model} takes {_DISTORTION_LENGTHS[model][0]} coefficients, got {d.size}")
        dist = tuple(float(v) for v in d)
    return Intrinsics(w, h, float(k[0, 0]), float(k[1, 1]), float(k[0, 2]), float(k[1, 2]), model, dist)


def load_camera_info(path: str | Path) -> Intrinsics:
    """Intrinsics from a ``camera_info`` YAML file."""
    return intrinsics_from_camera_info(load_yaml(path), str(path))


@dataclass(frozen=True)
class Camera:
    """A camera: intrinsics and where it sits on the robot."""

    name: str
    intrinsics: Intrinsics
    mount: Mount

    @cached_property
    def base_from_optical(self) -> np.ndarray:
        """4x4 transform of the optical frame (z forward, x right, y down) into the base frame."""
        t = self.mount.base_from_sensor()
        t[:3, :3] = t[:3, :3] @ BODY_FROM_OPTICAL
        return t


MAX_SCAN_BINS = 36000   # 0.01 deg: finer than any lidar's


@dataclass(frozen=True)
class Lidar:
    """A planar lidar: ``beams`` equal sectors over ``fov_deg`` centred on the mount's x axis."""

    beams: int = field(default=360, metadata={"min": 1, "max": MAX_SCAN_BINS})
    fov_deg: float = field(default=360.0, metadata={"min": 1.0, "max": 360.0})
    range_min: float = field(default=0.1, metadata=non_negative())
    range_max: float = field(default=30.0, metadata=positive())
    mount: Mount = Mount()


@dataclass(frozen=True)
class ScanConfig:
    """Layout of the virtual scan the planner sees (the ``sensor_msgs/LaserScan`` it would publish)."""

    bins: int = field(default=360, metadata={"min": 1, "max": MAX_SCAN_BINS})
    fov_deg: float = field(default=360.0, metadata={"min": 1.0, "max": 360.0})
    range_min: float = field(default=0.05, metadata=non_negative())
    range_max: float = field(default=10.0, metadata=positive())
    h_min: float = field(default=0.05, metadata=non_negative())   # points at or below are floor (m, base frame)
    h_max: float | None = None      # points at or above pass over the robot; default: body height


@dataclass(frozen=True)
class _CameraSpec:
    name: str
    camera_info: str   # a shipped name in configs/cameras, or a path relative to the robot file
    mount: Mount = Mount()

    def __post_init__(self) -> None:
        if not self.name.strip():   # --set camera=NAME, logs and ROS topics pick a camera by its name
            raise ValueError("name must not be empty")


# Each camera is rendered and run through the depth model every tick: 16 is more than any robot
# carries (the shipped ones have 1-3) and still a bounded amount of work a tick.
MAX_CAMERAS = 16


@dataclass(frozen=True)
class _RobotSpec:
    name: str
    body: Body
    limits: Limits
    description: str = ""
    cameras: tuple[_CameraSpec, ...] = ()
    lidar: Lidar | None = None
    scan: ScanConfig = ScanConfig()


@dataclass(frozen=True)
class Embodiment:
    """Everything the pipeline knows of one robot (the paper's e = (body, K, T_ext, L_dyn))."""

    name: str
    body: Body
    limits: Limits
    cameras: tuple[Camera, ...] = ()
    lidar: Lidar | None = None
    scan: ScanConfig = ScanConfig()
    description: str = ""

    @property
    def h_max(self) -> float:
        return self.scan.h_max if self.scan.h_max is not None else self.body.height

    def camera(self, name: str) -> Camera:
        for cam in self.cameras:
            if cam.name == name:
                return cam
        raise ConfigError(self.name, "cameras", f"no camera named {name!r} (have: {', '.join(c.name for c in self.cameras)})")


def load_embodiment(name_or_path: str | Path, overrides: list[str] | None = None) -> Embodiment:
    """Load a robot config by shipped name (``dmr1``) or path, with optional ``key=value`` overrides."""
    path = resolve_config("robots", name_or_path)
    data = load_yaml(path)
    if overrides:
        data = apply_overrides(data, overrides)
    spec = from_dict(_RobotSpec, data, str(path))
    _check_robot_spec(spec, str(path))
    cameras = tuple(
        Camera(c.name, load_camera_info(_camera_info_path(c.camera_info, path, i)), c.mount)
        for i, c in enumerate(spec.cameras))
    return Embodiment(spec.name, spec.body, spec.limits, cameras, spec.lidar, spec.scan, spec.description)


def _check_robot_spec(spec: _RobotSpec, source: str) -> None:
    """The checks across fields of a robot config (each names the key it blames)."""
    if spec.scan.h_max is not None and spec.scan.h_max <= spec.scan.h_min:
        raise ConfigError(source, "scan.h_max", f"must be above scan.h_min ({spec.scan.h_min})")
    if spec.body.height <= spec.scan.h_min:
        raise ConfigError(source, "body.height", f"must be above scan.h_min ({spec.scan.h_min})")
    if spec.scan.range_max <= spec.scan.range_min:
        raise ConfigError(source, "scan.range_max", "must be above scan.range_min")
    if spec.lidar is not None and spec.lidar.range_max <= spec.lidar.range_min:
        raise ConfigError(source, "lidar.range_max", "must be above lidar.range_min")
    if len(spec.cameras) > MAX_CAMERAS:   # before any camera_info file is read
        raise ConfigError(source, "cameras", f"at most {MAX_CAMERAS} cameras, got {len(spec.cameras)}")
    names = [c.name for c in spec.cameras]
    if len(set(names)) != len(names):
        raise ConfigError(source, "cameras", f"camera names must be unique, got {names}")


def _camera_info_path(ref: str, robot_file: Path, index: int) -> Path:
    local = robot_file.parent / ref
    if local.is_file():
        return local
    shipped = CONFIG_ROOT / "cameras" / (ref if ref.endswith(".yaml") else f"{ref}.yaml")
    if shipped.is_file():
        return shipped
    raise ConfigError(str(robot_file), f"cameras[{index}].camera_info",
                      f"{ref!r} is neither a file beside the robot config nor a shipped camera")
