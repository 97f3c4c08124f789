"""Indoor rooms generated from a seed: walls, furniture of known classes, clutter, a free start.

Every object is one ``WorldSpec`` footprint (what the 2D simulator collides against) with a
class label, and one appearance built from MuJoCo primitives (``sim/mjcf.py``): a chair is a
seat, a back and four legs; a table a top on four legs (its footprint is the whole top: a
robot cannot pass under it, a conservative choice); a potted plant a pot with foliage (the
footprint is the foliage's radius); a traffic cone stacked cylinders on a base. Frames are
REP-103 world, metres.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from cerlp_vln.errors import InputError
from cerlp_vln.sim.mjcf import Footprint, Material, Part, SceneSpec, Texture, extrude, quat_from_yaw, scene_from_world
from cerlp_vln.sim.world_spec import WorldSpec

FURNITURE = ("chair", "sofa", "table", "potted plant", "traffic cone", "box")
WALL_HEIGHT_M = 2.5
WALL_HALF_THICKNESS_M = 0.05

# class -> (footprint kind, (half x range), (half y range), (height range)) in metres.
_SIZES = {
    "chair": ("box", (0.22, 0.26), (0.22, 0.26), (0.85, 0.95)),
    "sofa": ("box", (0.40, 0.48), (0.80, 1.10), (0.75, 0.85)),
    "table": ("box", (0.35, 0.50), (0.50, 0.80), (0.72, 0.78)),
    "potted plant": ("circle", (0.20, 0.30), None, (0.80, 1.20)),
    "traffic cone": ("circle", (0.16, 0.20), None, (0.55, 0.75)),
    "box": ("box", (0.15, 0.35), (0.15, 0.35), (0.25, 0.60)),
    "clutter": ("circle", (0.06, 0.12), None, (0.08, 0.25)),
}

TEXTURES = (Texture("wall", "gradient", (0.85, 0.84, 0.8), (0.65, 0.64, 0.6), 256),
            Texture("wood", "checker", (0.55, 0.36, 0.2), (0.5, 0.32, 0.18), 64),
            Texture("fabric", "checker", (0.25, 0.3, 0.55), (0.22, 0.27, 0.5), 32),
            Texture("cardboard", "gradient", (0.72, 0.55, 0.33), (0.6, 0.45, 0.27), 64))
MATERIALS = (Material("wall", "wall", texrepeat=(4.0, 1.0)), Material("wood", "wood", texrepeat=(3.0, 3.0)),
             Material("fabric", "fabric", texrepeat=(4.0, 4.0)), Material("cardboard", "cardboard"))


def _local(fp: Footprint, x: float, y: float, z: float) -> tuple[float, float, float]:
    """A point of the object's own frame (x along half_size[0]) in the world."""
    c, s = np.cos(fp.yaw_rad), np.sin(fp.yaw_rad)
    return (fp.center[0] + c * x - s * y, fp.center[1] + s * x + c * y, z)


def chair(fp: Footprint) -> list[Part]:
    hx, hy, h = fp.half_size[0], fp.half_size[1], fp.height_m
    q, seat_z, leg = quat_from_yaw(fp.yaw_rad), 0.45, 0.02
    parts = [Part("box", (hx, hy, 0.03), _local(fp, 0, 0, seat_z), fp.object_id, q, material="wood"),
             Part("box", (0.025, hy, (h - seat_z) / 2), _local(fp, -hx + 0.025, 0, (h + seat_z) / 2), fp.object_id,
                  q, material="wood")]
    for sx in (-1, 1):
        for sy in (-1, 1):
            parts.append(Part("box", (leg, leg, seat_z / 2), _local(fp, sx * (hx - leg), sy * (hy - leg), seat_z / 2),
                              fp.object_id, q, rgba=(0.2, 0.15, 0.1, 1.0)))
    return parts


def sofa(fp: Footprint) -> list[Part]:
    hx, hy, h = fp.half_size[0], fp.half_size[1], fp.height_m
    q = quat_from_yaw(fp.yaw_rad)
    return [Part("box", (hx, hy, 0.21), _local(fp, 0, 0, 0.21), fp.object_id, q, material="fabric"),
            Part("box", (0.1, hy, h / 2), _local(fp, -hx + 0.1, 0, h / 2), fp.object_id, q, material="fabric"),
            Part("box", (hx, 0.1, 0.3), _local(fp, 0, hy - 0.1, 0.3), fp.object_id, q, material="fabric"),
            Part("box", (hx, 0.1, 0.3), _local(fp, 0, -hy + 0.1, 0.3), fp.object_id, q, material="fabric")]


TABLE_LEG_HALF_M, TABLE_LEG_INSET_M, TABLE_TOP_THICKNESS_M = 0.03, 0.06, 0.04


def table(fp: Footprint) -> list[Part]:
    hx, hy, h = fp.half_size[0], fp.half_size[1], fp.height_m
    q, leg = quat_from_yaw(fp.yaw_rad), TABLE_LEG_HALF_M
    parts = [Part("box", (hx, hy, TABLE_TOP_THICKNESS_M / 2), _local(fp, 0, 0, h - TABLE_TOP_THICKNESS_M / 2),
                  fp.object_id, q, material="wood")]
    for sx in (-1, 1):
        for sy in (-1, 1):
            parts.append(Part("box", (leg, leg, (h - TABLE_TOP_THICKNESS_M) / 2),
                              _local(fp, sx * (hx - TABLE_LEG_INSET_M), sy * (hy - TABLE_LEG_INSET_M),
                                     (h - TABLE_TOP_THICKNESS_M) / 2), fp.object_id, q, material="wood"))
    return parts


def collision_world(room: "Room", body_height_m: float, h_min_m: float = 0.0) -> WorldSpec:
    """What a robot of this height can hit: every rendered part between ``h_min_m`` and its top,
    as 2D footprints (a part entirely below ``h_min_m``, a cone's 3 cm base plate, is driven over:
    the height filter treats it as floor, by design).

    The labelled ``room.world`` keeps each object's whole footprint (for judging "reached");
    the 2D simulator collides against this one, built from the same primitives MuJoCo draws,
    so it matches what the height filter lets the robot see (paper Sec. IV-C): a short robot
    drives under a table top between its legs, and under the widest part of a plant's foliage.
    Boxes keep their yaw; cylinders, spheres and ellipsoids become circles of their widest
    cross-section inside the band ``h_min_m < z <= body_height_m``.
    """
    circles, boxes = [], []
    for p in room.scene.parts:
        if p.object_id < 0:          # floor decoration, the ceiling
            continue
        zc, half_z = p.pos[2], _half_height(p)
        lo, hi = zc - half_z, zc + half_z
        if lo > body_height_m or hi <= h_min_m:
            continue
        if p.shape == "box":
            w, _, _, z = p.quat
            boxes.append((p.pos[0], p.pos[1], p.size[0], p.size[1], 2.0 * np.arctan2(z, w)))
        elif p.shape in ("ellipsoid", "sphere"):
            r_xy = p.size[0] if p.shape == "sphere" else max(p.size[0], p.size[1])
            z_widest = np.clip(zc, lo, min(hi, body_height_m))   # the band's point nearest the equator
            frac = 1.0 - ((z_widest - zc) / half_z) ** 2
            circles.append((p.pos[0], p.pos[1], r_xy * np.sqrt(max(frac, 1e-6))))
        else:                        # cylinder, capsule: the radius
            circles.append((p.pos[0], p.pos[1], p.size[0]))
    return WorldSpec(circles=np.asarray(circles).reshape(-1, 3), boxes=np.asarray(boxes).reshape(-1, 5),
                     name=f"{room.world.name} (collision below {body_height_m:.2f} m)")


def _half_height(p: Part) -> float:
    if p.shape in ("box", "ellipsoid"):
        return p.size[2]
    if p.shape == "sphere":
        return p.size[0]
    if p.shape == "capsule":
        return p.size[1] + p.size[0]
    return p.size[1]                 # cylinder: (radius, half length)


def potted_plant(fp: Footprint) -> list[Part]:
    r, h = fp.half_size[0], fp.height_m
    pot_r, pot_h = 0.55 * r, 0.35 * h
    return [Part("cylinder", (pot_r, pot_h / 2), _local(fp, 0, 0, pot_h / 2), fp.object_id, rgba=(0.6, 0.3, 0.2, 1)),
            Part("ellipsoid", (r, r, (h - pot_h) / 2), _local(fp, 0, 0, (h + pot_h) / 2), fp.object_id,
                 rgba=(0.2, 0.5, 0.2, 1))]


def traffic_cone(fp: Footprint) -> list[Part]:
    r, h = fp.half_size[0], fp.height_m
    parts = [Part("box", (r, r, 0.015), _local(fp, 0, 0, 0.015), fp.object_id, quat_from_yaw(fp.yaw_rad),
                  rgba=(0.9, 0.35, 0.05, 1))]
    n = 5  # stacked frusta: radius falls linearly from 0.8 r to 0.15 r; the middle band is white
    for k in range(n):
        z0 = 0.03 + (h - 0.03) * k / n
        rk = r * (0.8 - 0.65 * (k + 0.5) / n)
        colour = (0.95, 0.95, 0.95, 1) if k == 2 else (0.95, 0.4, 0.05, 1)
        parts.append(Part("cylinder", (rk, (h - 0.03) / n / 2), _local(fp, 0, 0, z0 + (h - 0.03) / n / 2),
                          fp.object_id, rgba=colour))
    return parts


def cardboard_box(fp: Footprint) -> list[Part]:
    return extrude(fp, material="cardboard")


def wall(fp: Footprint) -> list[Part]:
    return extrude(fp, material="wall")


def clutter(fp: Footprint) -> list[Part]:
    hue = (fp.object_id * 0.37) % 1.0  # varied colours, deterministic per object
    return extrude(fp, rgba=(0.3 + 0.6 * hue, 0.8 - 0.5 * hue, 0.4 + 0.3 * (1 - hue), 1.0))


APPEARANCE = {"chair": chair, "sofa": sofa, "table": table, "potted plant": potted_plant,
              "traffic cone": traffic_cone, "box": cardboard_box, "wall": wall, "clutter": clutter}


@dataclass(frozen=True)
class Room:
    """A generated room: collision world, what to render, and a free start pose (x, y, yaw)."""

    world: WorldSpec
    scene: SceneSpec
    start_pose: tuple[float, float, float]
    size_m: tuple[float, float]
    seed: int


def _radius(kind: str, hx: float, hy: float) -> float:
    return hx if kind == "circle" else float(np.hypot(hx, hy))


def generate_room(seed: int, target_class: str | None = None, n_furniture: tuple[int, int] = (4, 7),
                  n_clutter: tuple[int, int] = (2, 6), clearance_m: float = 0.6) -> Room:
    """A rectangular room of 5-9 m a side with furniture and clutter placed without overlap.

    ``target_class`` (one of ``FURNITURE``) appears at least once. The start pose keeps
    ``clearance_m`` from every object's bounding circle and faces the room's centre.
    """
    if target_class is not None and target_class not in FURNITURE:
        raise InputError(f"unknown target class {target_class!r} (known: {', '.join(FURNITURE)})")
    rng = np.random.default_rng(seed)
    lx, ly = (float(v) for v in rng.uniform(5.0, 9.0, 2))
    start_xy = np.array([rng.uniform(0.8, lx / 3), rng.uniform(0.8, ly - 0.8)])
    classes = [target_class] if target_class else []
    n_more = int(rng.integers(*n_furniture, endpoint=True)) - len(classes)
    classes += [str(c) for c in rng.choice(FURNITURE, max(n_more, 0))]
    classes += ["clutter"] * int(rng.integers(*n_clutter, endpoint=True))
    placed: list[tuple[str, str, float, float, float, float, float, float]] = []  # label kind x y hx hy yaw h
    occupied = [(start_xy[0], start_xy[1], clearance_m)]
    for label in classes:
        kind, hx_rng, hy_rng, h_rng = _SIZES[label]
        for _ in range(200):  # rejection sampling; a crowded room just gets fewer objects
            hx = float(rng.uniform(*hx_rng))
            hy = float(rng.uniform(*hy_rng)) if hy_rng else hx
            r = _radius(kind, hx, hy)
            x, y = rng.uniform(r + 0.15, lx - r - 0.15), rng.uniform(r + 0.15, ly - r - 0.15)
            if all(np.hypot(x - ox, y - oy) > r + orad + 0.25 for ox, oy, orad in occupied):
                placed.append((label, kind, x, y, hx, hy, float(rng.uniform(-np.pi, np.pi)), float(rng.uniform(*h_rng))))
                occupied.append((x, y, r))
                break
        else:
            if label == target_class:
                raise InputError(f"room seed {seed}: no free place for the target {target_class!r}")
    t = WALL_HALF_THICKNESS_M
    walls = [(lx / 2, -t, lx / 2 + t, t, 0.0), (lx / 2, ly + t, lx / 2 + t, t, 0.0),
             (-t, ly / 2, t, ly / 2 + t, 0.0), (lx + t, ly / 2, t, ly / 2 + t, 0.0)]
    circles = [(p[2], p[3], p[4]) for p in placed if p[1] == "circle"]
    boxes = [(p[2], p[3], p[4], p[5], p[6]) for p in placed if p[1] == "box"] + walls
    labels = tuple([p[0] for p in placed if p[1] == "circle"] + [p[0] for p in placed if p[1] == "box"]
                   + ["wall"] * 4)
    world = WorldSpec(circles=np.array(circles).reshape(-1, 3), boxes=np.array(boxes).reshape(-1, 5),
                      circle_heights=np.array([p[7] for p in placed if p[1] == "circle"]),
                      box_heights=np.array([p[7] for p in placed if p[1] == "box"] + [WALL_HEIGHT_M] * 4),
                      labels=labels, name=f"room_{seed}")
    yaw = float(np.arctan2(ly / 2 - start_xy[1], lx / 2 - start_xy[0]))
    scene = scene_from_world(world, APPEARANCE, textures=TEXTURES, materials=MATERIALS)
    # A ceiling (decoration, id -1): wide cameras would otherwise see past the walls' tops.
    ceiling = Part("box", (lx / 2 + 2 * t, ly / 2 + 2 * t, t), (lx / 2, ly / 2, WALL_HEIGHT_M + t), -1,
                   material="wall")
    scene = replace(scene, parts=scene.parts + (ceiling,))
    return Room(world, scene, (float(start_xy[0]), float(start_xy[1]), yaw), (lx, ly), seed)
