"""Training renders for the perception models: RGB, metric depth, segmentation, region labels.

Frames come from rooms and apartments of training seeds only (``TRAIN_SEED_MIN`` and up; ``eval vln``
draws its scenes from 0-9999, ``check_training_seeds`` refuses an overlap), seen through every
shipped robot's cameras at their mounts, in the varied look (colours, textures and lights from the
seed). Most frames look at a piece of furniture from 0.4-4 m, turned up to ~35 deg off it, so that
objects appear whole, near an edge, cut by it, and from close by; the rest are random free poses.

Per frame: ``rgb`` (H, W, 3) uint8, ``depth_m`` (H, W) float16 optical z (inf: nothing hit),
``segmentation`` (H, W) int16 object id (-1: floor, ceiling), and ``fractions`` (3, C) float16: for
the left, center and right regions (the scorer's columns, ``vln.rules.region_columns``) the
fraction of its pixels of each class of ``LABELS``. Frames are rendered at ``height_px`` rows,
each camera's aspect kept, and stored in shards of one shape (``frames_<H>x<W>_<k>.npz``) beside
a ``manifest.json``; ``load_render_data`` reads them back with ``allow_pickle=False`` and checks
every array against the manifest. Deterministic: frame i depends only on (seed, i).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from cerlp_vln.config import list_configs
from cerlp_vln.embodiment import Camera, load_embodiment
from cerlp_vln.errors import InputError
from cerlp_vln.fileio import atomic_write_json, load_npz, read_json_file
from cerlp_vln.sim.rooms import FURNITURE, Room
from cerlp_vln.vln.rules import region_columns

TRAIN_SEED_MIN = 100_000          # training scenes start here
EVAL_SEEDS = range(0, 10_000)     # where eval vln (rooms and apartments) draws its scenes
LABELS = (*FURNITURE, "clutter", "wall")
FORMAT = "cerlp-vln render data v1"
MAX_FRAMES = 200_000              # a manifest asking for more is no file of ours
MAX_SIDE_PX = 1024


@dataclass(frozen=True)
class RenderDataConfig:
    """What ``cerlp-vln train data`` renders."""

    frames: int = field(default=12_000, metadata={"min": 1, "max": MAX_FRAMES})
    seed: int = field(default=TRAIN_SEED_MIN, metadata={"min": TRAIN_SEED_MIN})   # the first scene's seed
    frames_per_scene: int = field(default=24, metadata={"min": 1})
    apartment_share: float = field(default=0.3, metadata={"min": 0.0, "max": 1.0})
    # Scenes of ArUco boards on the empty floor, as Alg. 1 calibrates in simulation: a depth model
    # that has seen only rooms would meet them first at calibration.
    board_share: float = field(default=0.0, metadata={"min": 0.0, "max": 1.0})
    object_share: float = field(default=0.75, metadata={"min": 0.0, "max": 1.0})   # frames aimed at furniture
    height_px: int = field(default=180, metadata={"min": 28, "max": MAX_SIDE_PX})
    shard_frames: int = field(default=1000, metadata={"min": 1})
    near_m: float = 0.4              # distance from the object's edge, for frames aimed at one
    far_m: float = 4.0
    off_axis_rad: float = 0.6        # up to this far off the object (a 75 deg camera: near its edge)
    clearance_m: float = 0.3         # a pose keeps this from every obstacle (a robot stands there)

    def __post_init__(self) -> None:
        check_training_seeds(self.scenes)

    @property
    def scenes(self) -> range:
        return range(self.seed, self.seed + math.ceil(self.frames / self.frames_per_scene))


def check_training_seeds(seeds: range) -> None:
    """Refuse training scenes that ``eval vln`` could draw (rooms and apartments share seeds)."""
    if seeds.start < TRAIN_SEED_MIN or (seeds.start < EVAL_SEEDS.stop and seeds.stop > EVAL_SEEDS.start):
        raise InputError(f"training scene seeds {seeds.start}-{seeds.stop - 1} overlap the evaluation's "
                         f"{EVAL_SEEDS.start}-{EVAL_SEEDS.stop - 1}, or lie below {TRAIN_SEED_MIN}: "
                         f"use --seed {TRAIN_SEED_MIN} or above")


def shipped_cameras() -> list[tuple[str, Camera]]:
    """(robot, camera) of every shipped robot that has cameras, in a fixed order."""
    out = []
    for name in list_configs("robots"):
        emb = load_embodiment(name)
        out += [(name, cam) for cam in emb.cameras]
    return out


def region_fractions(seg: np.ndarray, labels_of_ids: np.ndarray) -> np.ndarray:
    """(3, len(LABELS)) fraction of each region's pixels per class; ``labels_of_ids[k]`` is the
    ``LABELS`` index of object id k (-1: none)."""
    cls = np.where(seg >= 0, labels_of_ids[np.clip(seg, 0, len(labels_of_ids) - 1)], -1)
    out = np.zeros((3, len(LABELS)))
    for r, (u0, u1) in enumerate(region_columns(seg.shape[1])):
        c = cls[:, u0:u1].ravel()
        counts = np.bincount(c[c >= 0], minlength=len(LABELS))
        out[r] = counts / c.size
    return out


def _clear(room: Room, xy: np.ndarray, margin_m: float) -> bool:
    """Whether a point lies inside some room's floor and ``margin_m`` clear of every obstacle."""
    x, y = float(xy[0]), float(xy[1])
    if not any(x0 + margin_m <= x <= x1 - margin_m and y0 + margin_m <= y <= y1 - margin_m
               for x0, y0, x1, y1 in room.outlines):
        return False
    w = room.world
    if len(w.circles) and np.any(np.hypot(w.circles[:, 0] - x, w.circles[:, 1] - y) < w.circles[:, 2] + margin_m):
        return False
    if len(w.boxes):
        cx, cy, hx, hy, yaw = w.boxes.T
        dx, dy = x - cx, y - cy
        u, v = np.cos(yaw) * dx + np.sin(yaw) * dy, -np.sin(yaw) * dx + np.cos(yaw) * dy
        if np.any((np.abs(u) < hx + margin_m) & (np.abs(v) < hy + margin_m)):
            return False
    return True


def _object_xy_r(room: Room) -> list[tuple[float, float, float]]:
    """(x, y, radius) of every piece of furniture (circles, then boxes, as the labels)."""
    w = room.world
    rows = [(c[0], c[1], c[2]) for c in w.circles] + [(b[0], b[1], float(np.hypot(b[2], b[3]))) for b in w.boxes]
    return [(float(x), float(y), float(r)) for (x, y, r), lab in zip(rows, w.labels) if lab in FURNITURE]


def sample_pose(room: Room, rng: np.random.Generator, cfg: RenderDataConfig) -> tuple[float, float, float]:
    """A free pose: aimed at a piece of furniture (``object_share``), else anywhere, any heading."""
    objects = _object_xy_r(room)
    for _ in range(100):
        if objects and rng.random() < cfg.object_share:
            ox, oy, r = objects[int(rng.integers(len(objects)))]
            a = rng.uniform(-math.pi, math.pi)
            d = r + rng.uniform(cfg.near_m, cfg.far_m)
            xy = np.array([ox + d * math.cos(a), oy + d * math.sin(a)])
            yaw = math.atan2(oy - xy[1], ox - xy[0]) + rng.uniform(-cfg.off_axis_rad, cfg.off_axis_rad)
        else:
            x0, y0, x1, y1 = room.outlines[int(rng.integers(len(room.outlines)))]
            xy = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1)])
            yaw = rng.uniform(-math.pi, math.pi)
        if _clear(room, xy, cfg.clearance_m):
            return float(xy[0]), float(xy[1]), float(yaw)
    return room.start_pose


def _shape(cam: Camera, height_px: int) -> tuple[int, int]:
    """(H, W) of a camera's frames: ``height_px`` rows, its aspect kept (an even width)."""
    w = cam.intrinsics.width * height_px / cam.intrinsics.height
    return height_px, max(2, int(round(w / 2)) * 2)


def render_frames(cfg: RenderDataConfig, progress: Callable[[int], None] | None = None) -> Iterator[dict]:
    """Every frame of ``cfg`` in order, as a dict of its arrays and where it was taken."""
    from cerlp_vln.sim.scene3d import Scene3D
    from cerlp_vln.sim.scenes import generate_scene

    check_training_seeds(cfg.scenes)
    cams = shipped_cameras()
    label_index = {lab: k for k, lab in enumerate(LABELS)}
    n = 0
    for scene_seed in cfg.scenes:
        rng = np.random.default_rng([cfg.seed, scene_seed])
        count = min(cfg.frames_per_scene, cfg.frames - n)
        if cfg.board_share > 0 and rng.random() < cfg.board_share:
            for frame in _board_frames(cams, cfg, rng, count, scene_seed):
                n += 1
                yield frame
                if progress:
                    progress(1)
            continue
        kind = "apartment" if rng.random() < cfg.apartment_share else "room"
        room = generate_scene(kind, scene_seed, appearance="varied")
        ids = np.array([label_index.get(lab, -1) for lab in room.world.labels] or [-1], dtype=np.int64)
        shapes = [_shape(c, cfg.height_px) for _, c in cams]
        with Scene3D(room.scene, max(s[1] for s in shapes), max(s[0] for s in shapes)) as scene:
            for _ in range(count):
                k = int(rng.integers(len(cams)))
                robot, cam = cams[k]
                pose = sample_pose(room, rng, cfg)
                rgb, depth, seg = scene.render(pose, cam, shapes[k])
                yield {"rgb": rgb, "depth_m": depth.astype(np.float16), "segmentation": seg.astype(np.int16),
                       "fractions": region_fractions(seg, ids).astype(np.float16), "scene_seed": scene_seed,
                       "kind": kind, "robot": robot, "camera": cam.name, "pose": pose}
                n += 1
                if progress:
                    progress(1)


def _board_frames(cams: list[tuple[str, Camera]], cfg: RenderDataConfig, rng: np.random.Generator, count: int,
                  scene_seed: int) -> Iterator[dict]:
    """Frames of calibration boards at random distances (``sim/calibration_boards.py``)."""
    from cerlp_vln.sim.calibration_boards import BoardViews, board_scene
    from cerlp_vln.sim.scene3d import Scene3D

    views = BoardViews()
    for _ in range(count):
        robot, cam = cams[int(rng.integers(len(cams)))]
        shape = _shape(cam, cfg.height_px)
        spec = board_scene(cam, float(rng.uniform(0.8, 4.0)), views, int(rng.integers(4)))
        with Scene3D(spec, shape[1], shape[0]) as scene:
            rgb, depth, seg = scene.render((0.0, 0.0, 0.0), cam, shape)
        yield {"rgb": rgb, "depth_m": depth.astype(np.float16), "segmentation": seg.astype(np.int16),
               "fractions": np.zeros((3, len(LABELS)), np.float16), "scene_seed": scene_seed, "kind": "boards",
               "robot": robot, "camera": cam.name, "pose": (0.0, 0.0, 0.0)}


_ARRAYS = ("rgb", "depth_m", "segmentation", "fractions")


def write_render_data(cfg: RenderDataConfig, out: Path, progress: Callable[[int], None] | None = None) -> dict:
    """Render ``cfg`` into ``out`` (shards by shape, then the manifest last: a folder without one
    is unfinished). Returns the manifest."""
    out.mkdir(parents=True, exist_ok=True)
    pending: dict[tuple[int, int], list[dict]] = {}
    shards: list[dict] = []

    def flush(shape: tuple[int, int]) -> None:
        frames = pending.pop(shape, [])
        if not frames:
            return
        name = f"frames_{shape[0]}x{shape[1]}_{sum(s['shape'] == list(shape) for s in shards):03d}.npz"
        meta = {"scene_seed": np.array([f["scene_seed"] for f in frames], dtype=np.int64),
                "pose": np.array([f["pose"] for f in frames], dtype=np.float64)}
        np.savez(out / name, **{k: np.stack([f[k] for f in frames]) for k in _ARRAYS}, **meta,
                 camera=np.array([f"{f['robot']}/{f['camera']}" for f in frames]),
                 kind=np.array([f["kind"] for f in frames]))
        shards.append({"file": name, "frames": len(frames), "shape": list(shape)})

    for frame in render_frames(cfg, progress):
        shape = frame["rgb"].shape[:2]
        pending.setdefault(shape, []).append(frame)
        if len(pending[shape]) >= cfg.shard_frames:
            flush(shape)
    for shape in list(pending):
        flush(shape)
    manifest = {"format": FORMAT, "config": asdict(cfg), "labels": list(LABELS),
                "scene_seeds": [cfg.scenes.start, cfg.scenes.stop - 1], "frames": sum(s["frames"] for s in shards),
                "shards": shards}
    atomic_write_json(out / "manifest.json", manifest)
    return manifest


@dataclass(frozen=True)
class RenderShard:
    """One shard's arrays (``FRAMES`` frames of one shape) and where they came from."""

    rgb: np.ndarray            # (n, H, W, 3) uint8
    depth_m: np.ndarray        # (n, H, W) float16
    segmentation: np.ndarray   # (n, H, W) int16
    fractions: np.ndarray      # (n, 3, len(LABELS)) float16
    scene_seed: np.ndarray     # (n,) int
    camera: np.ndarray         # (n,) "robot/camera"


def read_manifest(folder: Path) -> dict:
    """The checked manifest of a render-data folder (an InputError naming the file and key)."""
    path = folder / "manifest.json"
    if not path.is_file():
        raise InputError(f"{folder}: no manifest.json (not a folder `cerlp-vln train data` wrote, or unfinished)")
    m = read_json_file(path, 10 * 1024 ** 2, "manifest")
    if not isinstance(m, dict) or m.get("format") != FORMAT:
        raise InputError(f"{path}: key 'format' is not {FORMAT!r}")
    if m.get("labels") != list(LABELS):
        raise InputError(f"{path}: key 'labels' is not this version's {list(LABELS)}")
    shards = m.get("shards")
    if not isinstance(shards, list) or not shards:
        raise InputError(f"{path}: key 'shards' is not a list of shards")
    total = 0
    for k, s in enumerate(shards):
        ok = (isinstance(s, dict) and isinstance(s.get("file"), str) and Path(s["file"]).name == s["file"]
              and s["file"].endswith(".npz") and isinstance(s.get("frames"), int) and 0 < s["frames"] <= MAX_FRAMES
              and isinstance(s.get("shape"), list) and len(s["shape"]) == 2
              and all(isinstance(v, int) and 0 < v <= MAX_SIDE_PX for v in s["shape"]))
        if not ok:
            raise InputError(f"{path}: key 'shards[{k}]' is not a shard (file name, frames, shape [H, W])")
        total += s["frames"]
    if total > MAX_FRAMES:
        raise InputError(f"{path}: {total} frames in all, more than {MAX_FRAMES}")
    return m


def load_shard(folder: Path, shard: dict) -> RenderShard:
    """One shard's arrays, checked against its manifest entry (``read_manifest``) from their headers,
    before any data is read (``fileio.load_npz``)."""
    n, (h, w) = shard["frames"], shard["shape"]
    expect = {"rgb": ((n, h, w, 3), "u1"), "depth_m": ((n, h, w), "f2"), "segmentation": ((n, h, w), "i2"),
              "fractions": ((n, 3, len(LABELS)), "f2"), "scene_seed": ((n,), "i8"), "camera": ((n,), "U")}

    def check(headers: dict, where: str) -> None:
        for key, (shape, code) in expect.items():
            if key not in headers:
                raise InputError(f"{where}: no array {key!r}")
            dtype, got = headers[key]
            if got != shape or (dtype.kind != "U" if code == "U" else dtype != np.dtype(code)):
                raise InputError(f"{where}: array {key!r} is {dtype} {got}, not {code} {shape} as the manifest says")

    z = load_npz(folder / shard["file"], "render data shard", check)
    return RenderShard(**{k: z[k] for k in expect})


def load_render_data(folder: Path) -> tuple[dict, list[RenderShard]]:
    """The manifest and every shard of a render-data folder."""
    m = read_manifest(folder)
    return m, [load_shard(folder, s) for s in m["shards"]]
