"""Pure conversions between ROS messages and the pipeline's arrays (no rclpy import, no graph).

Every function reads or fills message fields by name only, so it works on rclpy messages, on
the dataclasses ``rosbags`` deserialises a bag into, and on anything with the same fields.
Frames: REP-103 (base x forward, y left, z up; optical z forward, x right, y down).
A message that cannot be used raises ``MessageError`` naming what is wrong; the node turns
that into a status line and a zero command, never a crash.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from cerlp_vln.embodiment import Intrinsics
from cerlp_vln.errors import CerlpError, InputError
from cerlp_vln.fileio import decode_image
from cerlp_vln.scan import Scan, ScanGrid, scan_from_points

# encoding -> (channels, dtype) of sensor_msgs/image_encodings.hpp
COLOUR_ENCODINGS = {"rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4, "mono8": 1}
DEPTH_ENCODINGS = {"32FC1": np.float32, "16UC1": np.uint16}   # 32FC1: metres; 16UC1: millimetres (REP-118)


class MessageError(CerlpError):
    """A message the pipeline cannot use (wrong encoding, size, non-finite pose...)."""


def stamp_s(header: Any) -> float:
    """``header.stamp`` in seconds."""
    return float(header.stamp.sec) + 1e-9 * float(header.stamp.nanosec)


def _pixels(msg: Any, channels: int, dtype: np.dtype, expected_hw: tuple[int, int] | None) -> np.ndarray:
    """(H, W, C) view of an Image's data, honouring ``step`` (row padding) and endianness."""
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    if expected_hw is not None and (h, w) != tuple(expected_hw):
        raise MessageError(f"image is {w}x{h}, the camera is {expected_hw[1]}x{expected_hw[0]} "
                           f"(send a matching camera_info, or fix the camera config)")
    dt = np.dtype(dtype).newbyteorder(">" if msg.is_bigendian else "<")
    row = w * channels * dt.itemsize
    if h <= 0 or w <= 0 or step < row:
        raise MessageError(f"image {w}x{h} with step {step} < {row} bytes per row ({msg.encoding})")
    data = np.frombuffer(bytes(msg.data) if not isinstance(msg.data, np.ndarray) else msg.data, np.uint8)
    if data.size < step * h:
        raise MessageError(f"image {w}x{h} ({msg.encoding}) holds {data.size} bytes, needs {step * h}")
    rows = data[: step * h].reshape(h, step)[:, :row]
    return np.ascontiguousarray(rows).view(dt).reshape(h, w, channels)


def image_to_rgb(msg: Any, expected_hw: tuple[int, int] | None = None) -> np.ndarray:
    """``sensor_msgs/Image`` (rgb8, bgr8, rgba8, bgra8, mono8) -> (H, W, 3) uint8 RGB."""
    enc = str(msg.encoding)
    if enc not in COLOUR_ENCODINGS:
        raise MessageError(f"colour image encoding {enc!r} is not supported (use one of {', '.join(COLOUR_ENCODINGS)})")
    px = _pixels(msg, COLOUR_ENCODINGS[enc], np.uint8, expected_hw)
    if enc == "mono8":
        return np.repeat(px, 3, axis=2)
    if enc.startswith("bgr"):
        px = px[..., 2::-1]
    return np.ascontiguousarray(px[..., :3])


def compressed_to_rgb(msg: Any, expected_hw: tuple[int, int] | None = None) -> np.ndarray:
    """``sensor_msgs/CompressedImage`` (jpeg / png) -> (H, W, 3) uint8 RGB."""
    fmt = str(msg.format).lower()
    if "compresseddepth" in fmt or not ("jpeg" in fmt or "jpg" in fmt or "png" in fmt):
        raise MessageError(f"compressed image format {msg.format!r} is not supported (jpeg or png colour)")
    data = bytes(msg.data) if not isinstance(msg.data, np.ndarray) else msg.data
    try:   # the header is checked before anything is decoded: a forged size allocates nothing
        bgr = decode_image(data, f"compressed image ({msg.format})")
    except InputError as exc:
        raise MessageError(str(exc)) from None
    if expected_hw is not None and bgr.shape[:2] != tuple(expected_hw):
        raise MessageError(f"image is {bgr.shape[1]}x{bgr.shape[0]}, the camera is {expected_hw[1]}x{expected_hw[0]}")
    return np.ascontiguousarray(bgr[..., ::-1])


def image_to_depth_m(msg: Any, expected_hw: tuple[int, int] | None = None) -> np.ndarray:
    """Depth ``sensor_msgs/Image`` (32FC1 metres, 16UC1 millimetres) -> (H, W) float32 metres.

    Invalid pixels (0, NaN, inf) stay invalid: the visual-to-scan drops z <= 0 and non-finite.
    """
    enc = str(msg.encoding)
    if enc not in DEPTH_ENCODINGS:
        raise MessageError(f"depth image encoding {enc!r} is not supported (use 32FC1 metres or 16UC1 millimetres)")
    px = _pixels(msg, 1, DEPTH_ENCODINGS[enc], expected_hw)[..., 0]
    return px.astype(np.float32) * (np.float32(1e-3) if enc == "16UC1" else np.float32(1.0))


def camera_info_to_intrinsics(msg: Any) -> Intrinsics:
    """``sensor_msgs/CameraInfo`` -> ``Intrinsics`` (k row-major; d as given)."""
    k = np.asarray(msg.k, dtype=float).reshape(-1)
    w, h = int(msg.width), int(msg.height)
    if k.size != 9 or not np.all(np.isfinite(k)) or k[0] <= 0 or k[4] <= 0 or w <= 0 or h <= 0:
        raise MessageError(f"camera_info is unusable: {w}x{h}, k = {k.tolist()}")
    d = tuple(float(v) for v in np.asarray(msg.d, dtype=float).reshape(-1))
    model = str(msg.distortion_model or "plumb_bob")
    return Intrinsics(w, h, float(k[0]), float(k[4]), float(k[2]), float(k[5]), model, d if any(d) else ())


def fill_camera_info(msg: Any, intr: Intrinsics) -> Any:
    """Fill a ``CameraInfo`` from ``Intrinsics`` (P = [K | 0], R = I)."""
    msg.width, msg.height = intr.width, intr.height
    msg.distortion_model = intr.distortion_model
    msg.d = [float(v) for v in intr.distortion] or [0.0] * 5
    msg.k = [float(v) for v in intr.K.ravel()]
    msg.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    msg.p = [intr.fx, 0.0, intr.cx, 0.0, 0.0, intr.fy, intr.cy, 0.0, 0.0, 0.0, 1.0, 0.0]
    return msg


def yaw_from_quaternion(q: Any) -> float:
    """Heading (rad) of a quaternion about z (REP-103 yaw)."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def odometry_to_state(msg: Any) -> tuple[np.ndarray, tuple[float, float]]:
    """``nav_msgs/Odometry`` -> (pose (3,) x, y, yaw in its frame; (v m/s, w rad/s) in the child frame)."""
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    pose = np.array([p.x, p.y, yaw_from_quaternion(q)], dtype=float)
    vel = (float(msg.twist.twist.linear.x), float(msg.twist.twist.angular.z))
    if not (np.all(np.isfinite(pose)) and all(math.isfinite(v) for v in vel)):
        raise MessageError(f"odometry is not finite: pose {pose.tolist()}, twist {vel}")
    return pose, vel


def fill_odometry(msg: Any, pose_world: np.ndarray, velocity: tuple[float, float]) -> Any:
    """Fill an ``Odometry`` (planar pose, yaw as a z quaternion, body-frame twist)."""
    x, y, yaw = (float(v) for v in pose_world)
    msg.pose.pose.position.x, msg.pose.pose.position.y, msg.pose.pose.position.z = x, y, 0.0
    o = msg.pose.pose.orientation
    o.x, o.y, o.z, o.w = 0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)
    msg.twist.twist.linear.x, msg.twist.twist.angular.z = float(velocity[0]), float(velocity[1])
    return msg


def pose_to_goal_xy(msg: Any) -> np.ndarray:
    """``geometry_msgs/PoseStamped`` -> (2,) goal x, y (in the odometry frame: no tf here)."""
    p = msg.pose.position
    xy = np.array([p.x, p.y], dtype=float)
    if not np.all(np.isfinite(xy)):
        raise MessageError(f"goal is not finite: {xy.tolist()}")
    return xy


def laserscan_to_scan(msg: Any, grid: ScanGrid) -> Scan:
    """``sensor_msgs/LaserScan`` (any angle_min / increment) -> a ``Scan`` on ``grid`` (lidar frame).

    Beams are placed at ``angle_min + k * angle_increment``; NaN, inf and returns outside
    [range_min, range_max] of the message are no return (REP-117), then binned by minimum.
    """
    r = np.asarray(msg.ranges, dtype=np.float64)
    inc = float(msg.angle_increment)
    if not (math.isfinite(inc) and math.isfinite(float(msg.angle_min))) or (r.size > 1 and inc == 0.0):
        raise MessageError(f"laser scan angles are unusable: angle_min {msg.angle_min}, increment {inc}")
    a = float(msg.angle_min) + inc * np.arange(r.size)
    ok = np.isfinite(r) & (r >= float(msg.range_min)) & (r <= float(msg.range_max))
    pts = np.stack([r[ok] * np.cos(a[ok]), r[ok] * np.sin(a[ok])], axis=1)
    return scan_from_points(pts, grid)


def fill_laserscan(msg: Any, scan: Scan, scan_time_s: float = 0.0) -> Any:
    """Fill a ``LaserScan`` with a ``Scan`` (the bin rule of ``cerlp_vln.scan``; no return = range_max)."""
    msg.angle_min, msg.angle_max = float(scan.angle_min), float(scan.angle_max)
    msg.angle_increment = float(scan.angle_increment)
    msg.time_increment, msg.scan_time = 0.0, float(scan_time_s)
    msg.range_min, msg.range_max = float(scan.range_min), float(scan.range_max)
    msg.ranges = np.asarray(scan.ranges, dtype=np.float32).tolist()
    msg.intensities = []
    return msg


def fill_twist(msg: Any, v_mps: float, w_radps: float) -> Any:
    """Fill a ``Twist`` (or the ``twist`` of a ``TwistStamped``): linear.x and angular.z, the rest 0."""
    t = msg.twist if hasattr(msg, "header") else msg
    t.linear.x, t.linear.y, t.linear.z = float(v_mps), 0.0, 0.0
    t.angular.x, t.angular.y, t.angular.z = 0.0, 0.0, float(w_radps)
    return msg


def twist_to_command(msg: Any) -> tuple[float, float]:
    """``Twist`` or ``TwistStamped`` -> (v m/s, w rad/s); non-finite -> MessageError."""
    t = msg.twist if hasattr(msg, "header") else msg
    v, w = float(t.linear.x), float(t.angular.z)
    if not (math.isfinite(v) and math.isfinite(w)):
        raise MessageError(f"cmd_vel is not finite: ({v}, {w})")
    return v, w


def fill_image(msg: Any, array: np.ndarray, encoding: str) -> Any:
    """Fill an ``Image`` from (H, W, 3) uint8 RGB (``rgb8``) or (H, W) float32 metres (``32FC1``)."""
    a = np.ascontiguousarray(array)
    channels = 1 if a.ndim == 2 else a.shape[2]
    msg.height, msg.width = int(a.shape[0]), int(a.shape[1])
    msg.encoding, msg.is_bigendian = encoding, 0
    msg.step = int(a.shape[1] * channels * a.dtype.itemsize)
    msg.data = a.astype(a.dtype.newbyteorder("<"), copy=False).tobytes()
    return msg
