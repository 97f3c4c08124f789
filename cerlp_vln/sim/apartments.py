"""Apartments generated from a seed: 2-4 rooms joined by doorways, the target often in another
room than the start, distractors of the other classes, clutter.

Layout: the floor rectangle is split recursively (across its longer side) into rooms of at least
``MIN_ROOM_SIDE_M`` a side; each split wall gets one doorway, so the rooms form a tree and every
room is reachable (each split's doorway joins its two halves, each connected by induction). A
doorway keeps ``DOOR_JAMB_M`` of wall to either side, away from corners and from the walls that
meet it, and a disc in front of it free of furniture.

Door width: ``default_door_width_m(body_width_m)`` is the widest shipped robot's width
(``configs/robots/*.yaml``; DMR4, 1.0 m, today) or the given body's, whichever is wider, plus
``DOOR_MARGIN_M`` a side. Sized from the widest shipped robot so that a seed makes one apartment
for every shipped robot (cross-embodiment rows compare the same scenes); a wider custom body
widens the doors for itself. The width used is kept in ``Room.options`` (and so in the episode's
scene document), so a replay rebuilds the same apartment whatever robots are shipped then.

Every object and every room is checked reachable from the start for a body of the width the
doors were sized for (``grid_search.cost_to_go`` on a 0.1 m grid, clearance half that width); a
draw that fails is replaced by the next one of the same seed (deterministic).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from cerlp_vln.errors import InputError
from cerlp_vln.grid_search import cost_to_go
from cerlp_vln.sim.looks import look_for
from cerlp_vln.sim.rooms import (FURNITURE, WALL_HALF_THICKNESS_M, Outline, Room, dress, labelled_world,
                                 outer_walls, place_objects, rooms_holding)
from cerlp_vln.sim.shortest_path import clearance_m
from cerlp_vln.sim.world_spec import WorldSpec

ROOM_COUNTS = (2, 3, 4)
MIN_ROOM_SIDE_M = 3.0
ROOM_AREA_M2 = (14.0, 24.0)       # floor area drawn per room
DOOR_MARGIN_M = 0.25              # a side: 5x the 0.05 m footprint margin the safety layer keeps
DOOR_JAMB_M = 0.4                 # wall kept beside a doorway (a corner, a wall meeting it)
DOOR_APPROACH_M = 0.6             # furniture stays this far beyond a doorway's half width
TARGET_ELSEWHERE_P = 0.75         # share of seeds whose target is in another room than the start
# An object counts as reachable when the body's centre gets within its half width plus this of the
# object's surface: 0.8 m for the 1.0 m wide DMR4, inside the episode's 1.0 m reach_m.
REACH_SLACK_M = 0.3
GRID_M = 0.1                      # the reachability check's grid (SPL's shortest path uses the same)
MAX_DRAWS = 200                   # ~4 draws on average (1 in 4 passes the reachability check); 27 the most in 300 seeds
LOOK_STREAM = 2                   # np.random.default_rng([seed, 2]): the look
LAYOUT_STREAM = 3                 # np.random.default_rng([seed, 3, draw]): layout draw number `draw`
PLAN_STREAM = 4                   # np.random.default_rng([seed, 4]): room count, target elsewhere or not

# A wall on the line ``axis = pos`` ("x": x = pos, running along y) from ``lo`` to ``hi``.
Wall = tuple[str, float, float, float]


@lru_cache(maxsize=1)
def widest_shipped_body_m() -> float:
    """The largest ``body.width`` of the robot configs in ``configs/robots``."""
    from cerlp_vln.config import list_configs
    from cerlp_vln.embodiment import load_embodiment

    return max(load_embodiment(name).body.width for name in list_configs("robots"))


def default_door_width_m(body_width_m: float | None = None) -> float:
    """Doorway width that the widest shipped robot (or ``body_width_m``, if wider) passes with a margin."""
    return max(widest_shipped_body_m(), body_width_m or 0.0) + 2.0 * DOOR_MARGIN_M


def _split(rng: np.random.Generator, rect: Outline, k: int, walls: list[Wall]) -> list[Outline]:
    """``k`` room rectangles tiling ``rect``; every split wall is appended to ``walls``."""
    if k == 1:
        return [rect]
    x0, y0, x1, y1 = rect
    k1 = int(rng.integers(1, k))                       # rooms on the low side
    across_x = (x1 - x0) >= (y1 - y0)                  # cut the longer side
    lo, hi = (x0, x1) if across_x else (y0, y1)
    pos = lo + (hi - lo) * (k1 / k + float(rng.uniform(-0.08, 0.08)))
    pos = float(np.clip(pos, lo + MIN_ROOM_SIDE_M, hi - MIN_ROOM_SIDE_M))
    if across_x:
        walls.append(("x", pos, y0, y1))
        return _split(rng, (x0, y0, pos, y1), k1, walls) + _split(rng, (pos, y0, x1, y1), k - k1, walls)
    walls.append(("y", pos, x0, x1))
    return _split(rng, (x0, y0, x1, pos), k1, walls) + _split(rng, (x0, pos, x1, y1), k - k1, walls)


def _door_centre(rng: np.random.Generator, wall: Wall, walls: list[Wall], width_m: float) -> float | None:
    """Where along ``wall`` a doorway fits, clear of its ends and of every wall meeting it (None: nowhere)."""
    axis, pos, lo, hi = wall
    blocked = [lo, hi] + [w[1] for w in walls if w[0] != axis and lo < w[1] < hi
                          and (math.isclose(w[2], pos) or math.isclose(w[3], pos))]
    blocked.sort()
    free = [(a + width_m / 2 + DOOR_JAMB_M, b - width_m / 2 - DOOR_JAMB_M) for a, b in zip(blocked, blocked[1:])]
    free = [(a, b) for a, b in free if b > a]
    if not free:
        return None
    lengths = np.array([b - a for a, b in free])
    a, b = free[int(rng.choice(len(free), p=lengths / lengths.sum()))]
    return float(rng.uniform(a, b))


def _wall_boxes(wall: Wall, centre: float, width_m: float) -> list[tuple[float, float, float, float, float]]:
    """The two boxes of ``wall`` either side of its doorway (ends run into the walls they meet)."""
    axis, pos, lo, hi = wall
    t = WALL_HALF_THICKNESS_M
    out = []
    for a, b in ((lo - t, centre - width_m / 2), (centre + width_m / 2, hi + t)):
        mid, half = (a + b) / 2, (b - a) / 2
        out.append((pos, mid, t, half, 0.0) if axis == "x" else (mid, pos, half, t, 0.0))
    return out


def _reachable(world: WorldSpec, start_xy: np.ndarray, outlines: list[Outline], body_width_m: float,
               lx: float, ly: float) -> bool:
    """Every room and every object (but walls) reachable from the start for a disc of the body's width."""
    xs = np.arange(GRID_M / 2, lx, GRID_M)
    ys = np.arange(GRID_M / 2, ly, GRID_M)
    gx, gy = np.meshgrid(xs, ys)
    pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
    free = clearance_m(world, pts) >= body_width_m / 2
    i0, j0 = int(start_xy[0] / GRID_M), int(start_xy[1] / GRID_M)
    if not free.reshape(gx.shape)[j0, i0]:
        return False
    reach = np.isfinite(cost_to_go(np.where(free, 1.0, np.inf).reshape(gx.shape), (i0, j0), GRID_M)).ravel()
    for x0, y0, x1, y1 in outlines:
        if not np.any(reach & (pts[:, 0] > x0) & (pts[:, 0] < x1) & (pts[:, 1] > y0) & (pts[:, 1] < y1)):
            return False
    nc = len(world.circles)
    for i, label in enumerate(world.labels):
        if label == "wall":
            continue
        one = WorldSpec(circles=world.circles[i:i + 1]) if i < nc else WorldSpec(boxes=world.boxes[i - nc:i - nc + 1])
        if not np.any(reach & (clearance_m(one, pts) <= body_width_m / 2 + REACH_SLACK_M)):
            return False
    return True


def _draw(seed: int, draw: int, target_class: str | None, k: int, elsewhere: bool, width_m: float,
          check_width_m: float, appearance: str, n_rooms: int | None) -> Room | None:
    """One draw of an apartment of ``k`` rooms, or None if its layout or reachability check fails."""
    rng = np.random.default_rng([seed, LAYOUT_STREAM, draw])
    area = k * float(rng.uniform(*ROOM_AREA_M2))
    aspect = float(rng.uniform(1.0, 1.7))
    lx, ly = math.sqrt(area * aspect), math.sqrt(area / aspect)
    if rng.random() < 0.5:
        lx, ly = ly, lx
    walls: list[Wall] = []
    outlines = _split(rng, (0.0, 0.0, lx, ly), k, walls)
    if min(min(x1 - x0, y1 - y0) for x0, y0, x1, y1 in outlines) < MIN_ROOM_SIDE_M - 1e-9:
        return None
    boxes, doorways = outer_walls(lx, ly), []
    for w in walls:
        c = _door_centre(rng, w, walls, width_m)
        if c is None:
            return None
        boxes += _wall_boxes(w, c, width_m)
        axis, pos = w[0], w[1]
        doorways.append((pos, c - width_m / 2, pos, c + width_m / 2) if axis == "x"
                        else (c - width_m / 2, pos, c + width_m / 2, pos))
    # Furniture keeps DOOR_APPROACH_M beyond each doorway's half width (place_objects adds 0.25 m).
    occupied = [((d[0] + d[2]) / 2, (d[1] + d[3]) / 2, width_m / 2 + DOOR_APPROACH_M - 0.25) for d in doorways]
    start_room = int(rng.integers(k))
    sx0, sy0, sx1, sy1 = outlines[start_room]
    start_xy = None
    for _ in range(100):
        p = np.array([rng.uniform(sx0 + 0.8, sx1 - 0.8), rng.uniform(sy0 + 0.8, sy1 - 0.8)])
        if all(math.hypot(p[0] - ox, p[1] - oy) > r + 0.5 for ox, oy, r in occupied):
            start_xy = p
            break
    if start_xy is None:
        return None
    occupied.append((float(start_xy[0]), float(start_xy[1]), 0.6))
    target_room = int((start_room + rng.integers(1, k)) % k) if elsewhere else start_room
    others = [c for c in FURNITURE if c != target_class]
    t = WALL_HALF_THICKNESS_M
    placed = []
    for r, (x0, y0, x1, y1) in enumerate(outlines):
        classes = [target_class] if target_class is not None and r == target_room else []
        classes += [str(c) for c in rng.choice(others, int(rng.integers(1, 3, endpoint=True)))]
        classes += ["clutter"] * int(rng.integers(1, 3, endpoint=True))
        try:
            placed += place_objects(rng, classes, (x0 + t, y0 + t, x1 - t, y1 - t), occupied,
                                    required=target_class, where=f"apartment seed {seed}")
        except InputError:           # no place for the target in this draw: the next draw
            return None
    world = labelled_world(placed, boxes, f"apartment_{seed}")
    if not _reachable(world, start_xy, outlines, check_width_m, lx, ly):
        return None
    cx, cy = (sx0 + sx1) / 2, (sy0 + sy1) / 2
    yaw = float(math.atan2(cy - start_xy[1], cx - start_xy[0])) if math.hypot(cx - start_xy[0], cy - start_xy[1]) > 0.3 \
        else float(rng.uniform(-math.pi, math.pi))
    outlines_t = tuple(tuple(float(v) for v in o) for o in outlines)
    scene = dress(world, look_for(appearance, seed, LOOK_STREAM, outlines_t), (lx, ly))
    return Room(world, scene, (float(start_xy[0]), float(start_xy[1]), yaw), (lx, ly), seed, "apartment",
                outlines_t, tuple(tuple(float(v) for v in d) for d in doorways), start_room,
                rooms_holding(world, target_class, outlines_t),
                {"appearance": appearance, "rooms": n_rooms, "door_width_m": width_m})


def generate_apartment(seed: int, target_class: str | None = None, rooms: int | None = None,
                       door_width_m: float | None = None, body_width_m: float | None = None,
                       appearance: str = "varied") -> Room:
    """An apartment of ``rooms`` (2-4; None: drawn from the seed) rooms joined by doorways.

    ``target_class`` appears exactly once, in another room than the start in about
    ``TARGET_ELSEWHERE_P`` of seeds; every room also holds 1-3 distractors of the other classes
    and 1-3 pieces of clutter. ``door_width_m`` None: ``default_door_width_m(body_width_m)``.
    """
    if target_class is not None and target_class not in FURNITURE:
        raise InputError(f"unknown target class {target_class!r} (known: {', '.join(FURNITURE)})")
    if rooms is not None and rooms not in ROOM_COUNTS:
        raise InputError(f"apartment seed {seed}: rooms must be one of {ROOM_COUNTS}, got {rooms!r}")
    width = default_door_width_m(body_width_m) if door_width_m is None else float(door_width_m)
    # The reachability check's body: the one the doors were sized for.
    check_width = max(width - 2.0 * DOOR_MARGIN_M, 0.2)
    # Drawn once per seed, not per draw, so that redraws (large apartments fail the check more
    # often) do not bias the room count or the share of targets in another room.
    plan = np.random.default_rng([seed, PLAN_STREAM])
    k = int(rooms) if rooms is not None else int(plan.choice(ROOM_COUNTS))
    elsewhere = bool(plan.random() < TARGET_ELSEWHERE_P)
    for draw in range(MAX_DRAWS):
        room = _draw(seed, draw, target_class, k, elsewhere, width, check_width, appearance, rooms)
        if room is not None:
            return room
    raise InputError(f"apartment seed {seed}: no layout in {MAX_DRAWS} draws passes the reachability check "
                     f"(door width {width:.2f} m)")
