"""Indoor rooms generated from a seed: walls, furniture of known classes, clutter, a free start.

Every object is one ``WorldSpec`` footprint (what the 2D simulator collides against) with a
class label, and one appearance built from MuJoCo primitives (``sim/mjcf.py``): a chair is a
seat, a back and four legs; a table a top on four legs (its footprint is the whole top: a
robot cannot pass under it, a conservative choice); a potted plant a pot with foliage (the
footprint is the foliage's radius); a traffic cone stacked cylinders on a base. Frames are
REP-103 world, metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import partial

import numpy as np

from cerlp_vln.errors import InputError
from cerlp_vln.sim.looks import FIXED, Look, look_for
from cerlp_vln.sim.mjcf import Footprint, Part, SceneSpec, extrude, quat_from_yaw, scene_from_world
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

def _local(fp: Footprint, x: float, y: float, z: float) -> tuple[float, float, float]:
    """A point of the object's own frame (x along half_size[0]) in the world."""
    c, s = np.cos(fp.yaw_rad), np.sin(fp.yaw_rad)
    return (fp.center[0] + c * x - s * y, fp.center[1] + s * x + c * y, z)


def chair(fp: Footprint, look: Look = FIXED) -> list[Part]:
    hx, hy, h = fp.half_size[0], fp.half_size[1], fp.height_m
    q, seat_z, leg = quat_from_yaw(fp.yaw_rad), 0.45, 0.02
    parts = [Part("box", (hx, hy, 0.03), _local(fp, 0, 0, seat_z), fp.object_id, q, material="wood"),
             Part("box", (0.025, hy, (h - seat_z) / 2), _local(fp, -hx + 0.025, 0, (h + seat_z) / 2), fp.object_id,
                  q, material="wood")]
    for sx in (-1, 1):
        for sy in (-1, 1):
            parts.append(Part("box", (leg, leg, seat_z / 2), _local(fp, sx * (hx - leg), sy * (hy - leg), seat_z / 2),
                              fp.object_id, q, rgba=look.leg_rgba))
    return parts


def sofa(fp: Footprint, look: Look = FIXED) -> list[Part]:
    hx, hy, h = fp.half_size[0], fp.half_size[1], fp.height_m
    q = quat_from_yaw(fp.yaw_rad)
    return [Part("box", (hx, hy, 0.21), _local(fp, 0, 0, 0.21), fp.object_id, q, material="fabric"),
            Part("box", (0.1, hy, h / 2), _local(fp, -hx + 0.1, 0, h / 2), fp.object_id, q, material="fabric"),
            Part("box", (hx, 0.1, 0.3), _local(fp, 0, hy - 0.1, 0.3), fp.object_id, q, material="fabric"),
            Part("box", (hx, 0.1, 0.3), _local(fp, 0, -hy + 0.1, 0.3), fp.object_id, q, material="fabric")]


TABLE_LEG_HALF_M, TABLE_LEG_INSET_M, TABLE_TOP_THICKNESS_M = 0.03, 0.06, 0.04


def table(fp: Footprint, look: Look = FIXED) -> list[Part]:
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


def potted_plant(fp: Footprint, look: Look = FIXED) -> list[Part]:
    r, h = fp.half_size[0], fp.height_m
    pot_r, pot_h = 0.55 * r, 0.35 * h
    return [Part("cylinder", (pot_r, pot_h / 2), _local(fp, 0, 0, pot_h / 2), fp.object_id, rgba=look.pot_rgba),
            Part("ellipsoid", (r, r, (h - pot_h) / 2), _local(fp, 0, 0, (h + pot_h) / 2), fp.object_id,
                 rgba=look.foliage_rgba)]


def traffic_cone(fp: Footprint, look: Look = FIXED) -> list[Part]:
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


def cardboard_box(fp: Footprint, look: Look = FIXED) -> list[Part]:
    return extrude(fp, material="cardboard")


def wall(fp: Footprint, look: Look = FIXED) -> list[Part]:
    return extrude(fp, material="wall")


def clutter(fp: Footprint, look: Look = FIXED) -> list[Part]:
    hue = (fp.object_id * 0.37) % 1.0  # varied colours, deterministic per object
    return extrude(fp, rgba=(0.3 + 0.6 * hue, 0.8 - 0.5 * hue, 0.4 + 0.3 * (1 - hue), 1.0))


APPEARANCE = {"chair": chair, "sofa": sofa, "table": table, "potted plant": potted_plant,
              "traffic cone": traffic_cone, "box": cardboard_box, "wall": wall, "clutter": clutter}

Outline = tuple[float, float, float, float]    # x0, y0, x1, y1 of a room's floor (m, world)
Segment = tuple[float, float, float, float]    # x0, y0, x1, y1 of a doorway's opening (m, world)
# One placed object: label, footprint kind, x, y, half x, half y, yaw, height (m, rad).
Placed = tuple[str, str, float, float, float, float, float, float]


@dataclass(frozen=True)
class Room:
    """A generated scene (one room, or an apartment of several): collision world, what to render,
    and a free start pose (x, y, yaw).

    ``outlines`` holds each room's floor rectangle and ``doorways`` each opening between two
    rooms (what a top-down picture draws); ``start_room`` / ``target_rooms`` index ``outlines``
    (``target_rooms``: every room holding an object of the target class, empty without one).
    ``options`` are the generator's keyword arguments beyond (kind, seed, target), so
    ``sim.scenes.generate_scene(kind, seed, target, **options)`` makes this scene again.
    """

    world: WorldSpec
    scene: SceneSpec
    start_pose: tuple[float, float, float]
    size_m: tuple[float, float]
    seed: int
    kind: str = "room"
    outlines: tuple[Outline, ...] = ()
    doorways: tuple[Segment, ...] = ()
    start_room: int = 0
    target_rooms: tuple[int, ...] = ()
    options: dict = field(default_factory=dict)

    def room_index(self, xy) -> int:
        """Index into ``outlines`` of the room holding point ``xy`` (-1: none, e.g. in a doorway)."""
        x, y = float(xy[0]), float(xy[1])
        for k, (x0, y0, x1, y1) in enumerate(self.outlines):
            if x0 <= x <= x1 and y0 <= y <= y1:
                return k
        return -1


def _radius(kind: str, hx: float, hy: float) -> float:
    return hx if kind == "circle" else float(np.hypot(hx, hy))


def place_objects(rng: np.random.Generator, classes: list[str], outline: Outline,
                  occupied: list[tuple[float, float, float]], required: str | None = None,
                  where: str = "") -> list[Placed]:
    """Rejection-sample each class's footprint inside ``outline`` (0.15 m from its walls), 0.25 m
    clear of every ``occupied`` circle (x, y, r), which grows with what is placed. A crowded room
    just gets fewer objects, except that ``required`` (the target) must find a place."""
    x0, y0, x1, y1 = outline
    placed: list[Placed] = []
    for label in classes:
        kind, hx_rng, hy_rng, h_rng = _SIZES[label]
        for _ in range(200):
            hx = float(rng.uniform(*hx_rng))
            hy = float(rng.uniform(*hy_rng)) if hy_rng else hx
            r = _radius(kind, hx, hy)
            x, y = rng.uniform(x0 + r + 0.15, x1 - r - 0.15), rng.uniform(y0 + r + 0.15, y1 - r - 0.15)
            if all(np.hypot(x - ox, y - oy) > r + orad + 0.25 for ox, oy, orad in occupied):
                placed.append((label, kind, x, y, hx, hy, float(rng.uniform(-np.pi, np.pi)), float(rng.uniform(*h_rng))))
                occupied.append((x, y, r))
                break
        else:
            if label == required:
                raise _NoPlace(f"{where}: no free place for the target {required!r}")
    return placed


def labelled_world(placed: list[Placed], walls: list[tuple[float, float, float, float, float]], name: str) -> WorldSpec:
    """The labelled world of placed objects and wall boxes: circles, then boxes, then the walls."""
    circles = [(p[2], p[3], p[4]) for p in placed if p[1] == "circle"]
    boxes = [(p[2], p[3], p[4], p[5], p[6]) for p in placed if p[1] == "box"] + list(walls)
    labels = tuple([p[0] for p in placed if p[1] == "circle"] + [p[0] for p in placed if p[1] == "box"]
                   + ["wall"] * len(walls))
    return WorldSpec(circles=np.array(circles).reshape(-1, 3), boxes=np.array(boxes).reshape(-1, 5),
                     circle_heights=np.array([p[7] for p in placed if p[1] == "circle"]),
                     box_heights=np.array([p[7] for p in placed if p[1] == "box"] + [WALL_HEIGHT_M] * len(walls)),
                     labels=labels, name=name)


def dress(world: WorldSpec, look: Look, size_m: tuple[float, float]) -> SceneSpec:
    """What MuJoCo draws of ``world`` in ``look``, with a ceiling over the ``size_m`` floor at the origin."""
    lx, ly = size_m
    t = WALL_HALF_THICKNESS_M
    builders = {label: partial(build, look=look) for label, build in APPEARANCE.items()}
    scene = scene_from_world(world, builders)
    # A ceiling (decoration, id -1): wide cameras would otherwise see past the walls' tops.
    ceiling = Part("box", (lx / 2 + 2 * t, ly / 2 + 2 * t, t), (lx / 2, ly / 2, WALL_HEIGHT_M + t), -1,
                   material="wall")
    return replace(scene, parts=scene.parts + (ceiling,), textures=look.textures, materials=look.materials,
                   lights=look.lights, headlight_ambient=look.headlight_ambient,
                   headlight_diffuse=look.headlight_diffuse)


def outer_walls(lx: float, ly: float) -> list[tuple[float, float, float, float, float]]:
    """Four wall boxes just outside the floor [0, lx] x [0, ly]."""
    t = WALL_HALF_THICKNESS_M
    return [(lx / 2, -t, lx / 2 + t, t, 0.0), (lx / 2, ly + t, lx / 2 + t, t, 0.0),
            (-t, ly / 2, t, ly / 2 + t, 0.0), (lx + t, ly / 2, t, ly / 2 + t, 0.0)]


def rooms_holding(world: WorldSpec, label: str | None, outlines: tuple[Outline, ...]) -> tuple[int, ...]:
    """Indices of the outlines whose floor holds the centre of an object labelled ``label``."""
    if label is None:
        return ()
    centres = np.concatenate([world.circles[:, :2], world.boxes[:, :2]])
    out = set()
    for (x, y), lab in zip(centres, world.labels):
        if lab == label:
            out |= {k for k, (x0, y0, x1, y1) in enumerate(outlines) if x0 <= x <= x1 and y0 <= y <= y1}
    return tuple(sorted(out))


LOOK_STREAM_ROOM = 1  # the look's random stream beside the layout's (np.random.default_rng([seed, 1]))


def generate_room(seed: int, target_class: str | None = None, n_furniture: tuple[int, int] = (4, 7),
                  n_clutter: tuple[int, int] = (2, 6), clearance_m: float = 0.6, appearance: str = "varied") -> Room:
    """A rectangular room of 5-9 m a side with furniture and clutter placed without overlap.

    ``target_class`` (one of ``FURNITURE``) appears at least once. The start pose keeps
    ``clearance_m`` from every object's bounding circle and faces the room's centre.
    ``appearance`` "varied" draws colours, textures and lights from the seed (``sim/looks.py``);
    "fixed" is the one look of every room before that (the layout is the same either way).
    """
    if target_class is not None and target_class not in FURNITURE:
        raise InputError(f"unknown target class {target_class!r} (known: {', '.join(FURNITURE)})")
    # A draw whose target finds no free place (a large sofa in a small room) is replaced by the next
    # draw of the same seed: every (seed, target) gives a room, and the draws that worked are unchanged.
    for attempt in range(_ROOM_DRAWS):
        rng = np.random.default_rng(seed if attempt == 0 else [seed, _REDRAW_STREAM, attempt])
        try:
            return _draw_room(rng, seed, target_class, n_furniture, n_clutter, clearance_m, appearance)
        except _NoPlace:
            continue
    raise InputError(f"room seed {seed}: no free place for the target {target_class!r} in {_ROOM_DRAWS} draws")


_ROOM_DRAWS = 20
_REDRAW_STREAM = 7  # the redraws' random stream (the look has stream 1)


class _NoPlace(InputError):
    """The target found no free place in this draw (``place_objects`` with ``required``)."""


def _draw_room(rng: np.random.Generator, seed: int, target_class: str | None, n_furniture: tuple[int, int],
               n_clutter: tuple[int, int], clearance_m: float, appearance: str) -> Room:
    lx, ly = (float(v) for v in rng.uniform(5.0, 9.0, 2))
    start_xy = np.array([rng.uniform(0.8, lx / 3), rng.uniform(0.8, ly - 0.8)])
    classes = [target_class] if target_class else []
    n_more = int(rng.integers(*n_furniture, endpoint=True)) - len(classes)
    classes += [str(c) for c in rng.choice(FURNITURE, max(n_more, 0))]
    classes += ["clutter"] * int(rng.integers(*n_clutter, endpoint=True))
    placed = place_objects(rng, classes, (0.0, 0.0, lx, ly), [(start_xy[0], start_xy[1], clearance_m)],
                           required=target_class, where=f"room seed {seed}")
    world = labelled_world(placed, outer_walls(lx, ly), f"room_{seed}")
    yaw = float(np.arctan2(ly / 2 - start_xy[1], lx / 2 - start_xy[0]))
    outlines = ((0.0, 0.0, lx, ly),)
    scene = dress(world, look_for(appearance, seed, LOOK_STREAM_ROOM, outlines), (lx, ly))
    return Room(world, scene, (float(start_xy[0]), float(start_xy[1]), yaw), (lx, ly), seed, "room", outlines,
                (), 0, rooms_holding(world, target_class, outlines), {"appearance": appearance})
