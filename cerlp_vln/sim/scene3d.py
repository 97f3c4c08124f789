"""MuJoCo 3D scenes rendered offscreen from the robot's cameras: RGB, metric depth, object ids.

The scene is the one the 2D simulator collides against (``WorldSpec`` -> ``SceneSpec`` in
``sim/mjcf.py``). Each ``render`` poses one MuJoCo camera slot at
``world_from_base(pose) @ base_from_optical`` and gives it the robot camera's intrinsics,
so any number of cameras, sizes and mounts share one compiled model.

Frames: the optical frame is REP-103's (z forward, x right, y down); a MuJoCo camera looks
along its -z with y up, so ``world_from_mjcam = world_from_optical @ diag(1, -1, -1)``.
Intrinsics: MuJoCo's ``sensorsize`` camera model takes fx, fy and the principal point
exactly (asymmetric frustum, non-square pixels), so a ``camera_info`` K is rendered as is;
distortion is not rendered (the images are those of the rectified camera).

mujoco is imported only in here, after choosing ``MUJOCO_GL`` (EGL, else OSMesa).
"""

from __future__ import annotations

import os
import subprocess
import sys
from typing import TYPE_CHECKING

import numba
import numpy as np

from cerlp_vln.embodiment import Camera, Intrinsics
from cerlp_vln.errors import CerlpError
from cerlp_vln.sim.mjcf import SceneSpec, to_mjcf

if TYPE_CHECKING:
    import mujoco

OPTICAL_TO_MJCAM = np.diag([1.0, -1.0, -1.0])  # columns: MuJoCo camera axes in the optical frame
_GL_PROBE = "import mujoco; c = mujoco.GLContext(8, 8); c.make_current(); c.free()"
_gl_context = None  # one offscreen GL context per process, shared by every scene
_gl_size = (0, 0)


def _import_mujoco():
    """Import mujoco with a working offscreen backend: ``MUJOCO_GL`` if set, else EGL, else OSMesa."""
    if "mujoco" not in sys.modules and "MUJOCO_GL" not in os.environ:
        # The backend is fixed at import time, so probe it in a child process (once per process).
        for backend in ("egl", "osmesa"):
            env = dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend)
            if subprocess.run([sys.executable, "-c", _GL_PROBE], env=env, capture_output=True).returncode == 0:
                os.environ["MUJOCO_GL"] = backend
                os.environ.setdefault("PYOPENGL_PLATFORM", backend)
                break
        else:
            raise CerlpError("no offscreen OpenGL for MuJoCo: neither EGL nor OSMesa works here. On Debian/Ubuntu: "
                             "apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri (EGL) or libosmesa6 (OSMesa), "
                             "or set MUJOCO_GL to a backend that works")
    elif "mujoco" in sys.modules and "MUJOCO_GL" not in os.environ:
        raise CerlpError("mujoco was imported before MUJOCO_GL was set, so it has no offscreen backend: "
                         "set MUJOCO_GL=egl (or osmesa) in the environment, or import cerlp_vln.sim.scene3d first")
    try:
        import mujoco
    except ImportError as exc:
        raise CerlpError(f"3D scenes need mujoco: pip install 'cerlp-vln[sim]' ({exc})") from None
    return mujoco


def _preload_triton() -> None:
    """Load triton's native library before Mesa's, if triton is installed.

    Measured here (Mesa llvmpipe EGL, torch 2.14 with triton): importing triton after an EGL
    context exists segfaults the process (both bundle LLVM; the first loaded wins); loaded
    first, both work. torch imports triton lazily (transformers' Depth Anything does), so a
    process that renders and then runs a depth model would crash without this.
    """
    import importlib.util

    if importlib.util.find_spec("triton") is not None:
        try:
            importlib.import_module("triton._C.libtriton")
        except Exception:  # noqa: BLE001 (a broken triton must not stop rendering)
            pass


def _shared_context(mujoco, width: int, height: int):
    global _gl_context, _gl_size
    if _gl_context is None:
        _preload_triton()
        # Mesa's llvmpipe rasterises in the calling thread with 0 helper threads: small frames pay
        # more in thread hand-offs than they gain (its effect is in bench_eval_scale's ratios), the
        # pixels are the same, and one evaluation worker then uses one core. A GPU driver ignores
        # it; a value set by the user wins.
        os.environ.setdefault("LP_NUM_THREADS", "0")
        try:
            _gl_context = mujoco.GLContext(max(width, 1), max(height, 1))
        except Exception as exc:  # noqa: BLE001 (the backends raise assorted types)
            raise CerlpError(f"MuJoCo cannot open an offscreen OpenGL context (MUJOCO_GL="
                             f"{os.environ.get('MUJOCO_GL')!r}): {exc}") from None
        _gl_size = (width, height)
    _gl_context.make_current()
    return _gl_context


class Scene3D:
    """A compiled scene and its offscreen buffers.

    Args:
        spec: what to draw. max_width/max_height: the largest image any camera will render.
        shadows: off by default (they cost several times the render time).
    """

    def __init__(self, spec: SceneSpec, max_width: int = 640, max_height: int = 480, shadows: bool = False):
        mujoco = _import_mujoco()
        self._mj = mujoco
        self.spec = spec
        xml, geom_ids = to_mjcf(spec, max_width, max_height, shadows)
        try:
            self.model = mujoco.MjModel.from_xml_string(xml, dict(spec.assets))
        except ValueError as exc:
            raise CerlpError(f"scene {spec.name!r}: MuJoCo rejects the generated model: {exc}") from None
        self.data = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, self.data)
        self.max_size = (max_width, max_height)
        # Object id per MuJoCo geom, and one slot past the end for "no geom".
        self._geom_object = np.append(np.asarray(geom_ids, np.int32), np.int32(-1))
        _shared_context(mujoco, max_width, max_height)
        self._con = mujoco.MjrContext(self.model, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._con)
        self._con.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR  # reversed z: far precision
        self._scene = mujoco.MjvScene(self.model, maxgeom=len(geom_ids) + 16)
        self._opt = mujoco.MjvOption()
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._cam.fixedcamid = 0
        self.shadows = shadows
        self._buffers: dict[tuple[int, int], _FrameBuffers] = {}
        near = float(self.model.vis.map.znear * self.model.stat.extent)
        far = float(self.model.vis.map.zfar * self.model.stat.extent)
        # Reversed-z depth buffer -> eye-space z, as mujoco's own Renderer does (float32 glFrustum
        # coefficients, float64 arithmetic): z = d / (buffer + c).
        zn, zf = np.float32(near), np.float32(far)
        c = -(zf + zn) / (zf - zn)
        d = -(np.float32(2) * zf * zn) / (zf - zn)
        self._c, self._d = float(np.float32(-0.5) * c - np.float32(0.5)), float(np.float32(-0.5) * d)
        self.near_m, self.far_m = near, far

    def close(self) -> None:
        if self._con is not None:
            _gl_context.make_current()
            self._con.free()
            self._con = None

    def __enter__(self) -> "Scene3D":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def set_people(self, xy: np.ndarray) -> None:
        """Stand the scene's people (``SceneSpec.people``, in order) at (P, 2) world positions (m):
        the 2D world's ``people(e)`` at the same tick, so the cameras see what the collision world holds."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        if len(xy) != len(self.spec.people):
            raise CerlpError(f"set_people: {len(xy)} positions for the scene's {len(self.spec.people)} people")
        if len(xy):
            self.data.mocap_pos[:, :2] = xy
            self.data.mocap_pos[:, 2] = 0.0
            self._mj.mj_kinematics(self.model, self.data)

    def _pose_camera(self, pose_world, camera: Camera, intr: Intrinsics) -> None:
        m, d = self.model, self.data
        w, h = intr.width, intr.height
        # 1 pixel = 1 mm of sensor; principal offset from the sensor centre, MuJoCo's sign
        # (measured: +offset moves the image point towards smaller u, v).
        m.cam_resolution[0] = (w, h)
        m.cam_sensorsize[0] = (w * 1e-3, h * 1e-3)
        m.cam_intrinsic[0] = (intr.fx * 1e-3, intr.fy * 1e-3, (w / 2.0 - 0.5 - intr.cx) * 1e-3,
                              (h / 2.0 - 0.5 - intr.cy) * 1e-3)
        world_from_optical = world_from_base_se3(pose_world) @ camera.base_from_optical
        d.cam_xpos[0] = world_from_optical[:3, 3]
        d.cam_xmat[0] = (world_from_optical[:3, :3] @ OPTICAL_TO_MJCAM).ravel()

    def render(self, pose_world, camera: Camera, shape: tuple[int, int] | None = None,
               segmentation: bool = True, *, rgb: bool = True, depth: bool = True
               ) -> tuple[np.ndarray | None, np.ndarray | None, np.ndarray | None]:
        """What ``camera`` on a robot at ``pose_world = (x, y, yaw)`` sees: the channels asked for.

        RGB needs the lit, textured pass; depth and object ids come from one flat pass (no lights,
        textures, skybox or reflections: about half the time on llvmpipe), whose depth buffer is
        the lit pass's bit for bit (the same triangles, the same depth test). So a depth-only frame
        costs one flat pass, RGB + depth one lit pass, and ids one flat pass more.

        Args:
            shape: (H, W) to render at instead of the intrinsics' size (K scaled to match).
            segmentation, rgb, depth: which channels to make (at least one).
        Returns:
            rgb (H, W, 3) uint8 (RGB order), depth_m (H, W) float32 optical z (inf: nothing hit),
            seg (H, W) int32 object id of the ``WorldSpec`` (-1: floor / background); None for
            a channel not asked for.
        """
        mj = self._mj
        intr = camera.intrinsics
        if shape is not None and shape != (intr.height, intr.width):
            intr = intr.scaled(shape[1], shape[0])
        w, h = intr.width, intr.height
        if w > self.max_size[0] or h > self.max_size[1]:
            raise CerlpError(f"camera {camera.name!r} is {w}x{h}, larger than this scene's buffer "
                             f"{self.max_size[0]}x{self.max_size[1]} (Scene3D max_width / max_height)")
        if self._con is None:
            raise CerlpError("render called after close")
        if not (rgb or depth or segmentation):
            raise CerlpError("render: ask for at least one of rgb, depth, segmentation")
        buf = self._buffers.get((w, h)) or self._buffers.setdefault((w, h), _FrameBuffers(h, w))
        _gl_context.make_current()
        self._pose_camera(pose_world, camera, intr)
        mj.mjv_updateScene(self.model, self.data, self._opt, None, self._cam, mj.mjtCatBit.mjCAT_ALL, self._scene)
        flags = self._scene.flags
        rect = mj.MjrRect(0, 0, w, h)
        depth_read = False
        if rgb:
            flags[mj.mjtRndFlag.mjRND_SHADOW] = self.shadows
            mj.mjr_render(rect, self._scene, self._con)
            mj.mjr_readPixels(buf.rgb, buf.raw if depth else None, rect, self._con)
            depth_read = depth
        if segmentation or (depth and not depth_read):
            flags[mj.mjtRndFlag.mjRND_SEGMENT] = True
            flags[mj.mjtRndFlag.mjRND_IDCOLOR] = True
            flags[mj.mjtRndFlag.mjRND_SHADOW] = False
            mj.mjr_render(rect, self._scene, self._con)
            mj.mjr_readPixels(buf.seg_rgb if segmentation else None, buf.raw if depth and not depth_read else None,
                              rect, self._con)
            flags[mj.mjtRndFlag.mjRND_SEGMENT] = False
            flags[mj.mjtRndFlag.mjRND_IDCOLOR] = False
        seg = self._decode_segmentation(buf.seg_rgb[::-1]) if segmentation else None
        return (buf.rgb[::-1].copy() if rgb else None), (self._metric_depth(buf) if depth else None), seg

    def _metric_depth(self, buf: "_FrameBuffers") -> np.ndarray:
        """Reversed-z buffer (bottom row first) -> optical z, top row first; the arithmetic of
        mujoco's Renderer (float64, then float32), in one pass."""
        depth = np.empty(buf.raw.shape, np.float32)
        _depth_from_buffer(buf.raw, self._c, self._d, depth)
        return depth

    def _decode_segmentation(self, seg_rgb: np.ndarray) -> np.ndarray:
        # IDCOLOR writes scene-geom index + 1 as a 24-bit colour; 0 is background.
        code = seg_rgb[..., 0].astype(np.int32) | (seg_rgb[..., 1].astype(np.int32) << 8) | (
            seg_rgb[..., 2].astype(np.int32) << 16)
        n = self._scene.ngeom
        lut = np.full(n + 1, -1, np.int32)
        for i in range(n):
            g = self._scene.geoms[i]
            if g.segid >= 0 and g.objtype == self._mj.mjtObj.mjOBJ_GEOM:
                lut[g.segid + 1] = self._geom_object[g.objid]
        return lut[np.clip(code, 0, n)]

    def render_cameras(self, pose_world, cameras, shape=None, segmentation: bool = True) -> dict:
        """``{camera name: (rgb, depth_m, seg)}`` for every camera of a robot at ``pose_world``."""
        return {c.name: self.render(pose_world, c, shape, segmentation) for c in cameras}


class _FrameBuffers:
    """Read-back buffers of one image size, reused frame after frame (MuJoCo writes bottom row first)."""

    def __init__(self, h: int, w: int):
        self.rgb = np.empty((h, w, 3), np.uint8)
        self.seg_rgb = np.empty((h, w, 3), np.uint8)
        self.raw = np.empty((h, w), np.float32)


@numba.njit(cache=True, nogil=True, fastmath=False, error_model="numpy")
def _depth_from_buffer(raw: np.ndarray, c: float, d: float, out: np.ndarray) -> None:
    """out[i] = float32(d / (raw[h-1-i] + c)) in float64, as mujoco's Renderer; inf where raw <= 0
    (reversed z: 0 is the far plane, i.e. nothing was hit)."""
    h, w = raw.shape
    for i in range(h):
        for j in range(w):
            r = raw[h - 1 - i, j]
            out[i, j] = np.float32(np.inf) if r <= 0.0 else np.float32(d / (np.float64(r) + c))


def world_from_base_se3(pose_world) -> np.ndarray:
    """4x4 world_from_base of a planar pose (x, y, yaw): the base frame sits on the floor (z = 0)."""
    x, y, yaw = (float(v) for v in pose_world)
    c, s = np.cos(yaw), np.sin(yaw)
    t = np.eye(4)
    t[:2, :2] = [[c, -s], [s, c]]
    t[:2, 3] = (x, y)
    return t
