"""Apartments (sim/apartments.py) and the scene entry point (sim/scenes.py): connected rooms,
doorways every shipped robot passes, the target's room, determinism, documents, SPL."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from cerlp_vln.config import list_configs
from cerlp_vln.embodiment import load_embodiment
from cerlp_vln.errors import InputError
from cerlp_vln.grid_search import cost_to_go
from cerlp_vln.sim.apartments import DOOR_MARGIN_M, MIN_ROOM_SIDE_M, default_door_width_m, generate_apartment
from cerlp_vln.sim.mjcf import to_mjcf
from cerlp_vln.sim.rooms import FURNITURE, WALL_HALF_THICKNESS_M
from cerlp_vln.sim.scenes import SceneConfig, generate, generate_scene, scene_document, scene_from_document
from cerlp_vln.sim.shortest_path import clearance_m
from cerlp_vln.sim.world_spec import WorldSpec

SEEDS = range(24)
ROBOTS = [load_embodiment(name) for name in list_configs("robots")]


@pytest.fixture(scope="module")
def apartments():
    return {s: generate_apartment(s, FURNITURE[s % len(FURNITURE)]) for s in SEEDS}


def _walls_only(world: WorldSpec) -> WorldSpec:
    nc = len(world.circles)
    keep = [j for j in range(len(world.boxes)) if world.labels[nc + j] == "wall"]
    return WorldSpec(boxes=world.boxes[keep])


def _reachable_cells(world: WorldSpec, start_xy, radius_m: float, size_m, res_m: float = 0.05):
    """(points (n, 2), reachable (n,)) of a grid over the floor for a disc of ``radius_m``."""
    xs = np.arange(res_m / 2, size_m[0], res_m)
    ys = np.arange(res_m / 2, size_m[1], res_m)
    gx, gy = np.meshgrid(xs, ys)
    pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
    free = clearance_m(world, pts) >= radius_m
    start = (int(start_xy[0] / res_m), int(start_xy[1] / res_m))
    assert free.reshape(gx.shape)[start[1], start[0]], "the start itself is blocked"
    g = cost_to_go(np.where(free, 1.0, np.inf).reshape(gx.shape), start, res_m)
    return pts, np.isfinite(g).ravel()


def _in(pts, outline, inset_m: float = 0.0):
    x0, y0, x1, y1 = outline
    return ((pts[:, 0] > x0 + inset_m) & (pts[:, 0] < x1 - inset_m) & (pts[:, 1] > y0 + inset_m)
            & (pts[:, 1] < y1 - inset_m))


def test_layout_rooms_doorways_and_labels(apartments):
    counts = set()
    for seed, apt in apartments.items():
        k = len(apt.outlines)
        counts.add(k)
        assert apt.kind == "apartment" and 2 <= k <= 4
        assert len(apt.doorways) == k - 1                        # a tree of rooms
        area = sum((x1 - x0) * (y1 - y0) for x0, y0, x1, y1 in apt.outlines)
        assert area == pytest.approx(apt.size_m[0] * apt.size_m[1])   # the rooms tile the floor
        assert min(min(x1 - x0, y1 - y0) for x0, y0, x1, y1 in apt.outlines) >= MIN_ROOM_SIDE_M - 1e-9
        for d in apt.doorways:
            assert math.hypot(d[2] - d[0], d[3] - d[1]) == pytest.approx(default_door_width_m())
        target = FURNITURE[seed % len(FURNITURE)]
        labels = list(apt.world.labels)
        assert labels.count(target) == 1                         # distractors are of the other classes
        assert set(labels) <= set(FURNITURE) | {"wall", "clutter"} and len(set(labels) - {"wall", "clutter"}) >= 2
        assert apt.room_index(apt.start_pose[:2]) == apt.start_room and len(apt.target_rooms) == 1
    assert counts == {2, 3, 4}


def test_door_width_is_the_widest_shipped_robot_plus_margins():
    widest = max(r.body.width for r in ROBOTS)
    assert default_door_width_m() == pytest.approx(widest + 2 * DOOR_MARGIN_M)
    assert default_door_width_m(widest + 0.5) == pytest.approx(widest + 0.5 + 2 * DOOR_MARGIN_M)  # a wider body
    assert default_door_width_m(0.1) == default_door_width_m()


def test_every_shipped_robot_passes_every_doorway(apartments):
    # On the walls alone, a disc of each robot's circumscribed radius (the body turned any way,
    # turning in place included) reaches every room from the start.
    for apt in list(apartments.values())[:8]:
        walls = _walls_only(apt.world)
        for robot in ROBOTS:
            b = robot.body
            radius = max(math.hypot(b.l_front, b.width / 2), math.hypot(b.l_rear, b.width / 2))
            pts, reach = _reachable_cells(walls, apt.start_pose, radius, apt.size_m)
            for outline in apt.outlines:
                assert np.any(reach & _in(pts, outline)), (apt.world.name, robot.name, outline)


def test_every_object_reachable_by_the_widest_robot(apartments):
    widest = max(r.body.width for r in ROBOTS)
    for apt in apartments.values():
        w = apt.world
        pts, reach = _reachable_cells(w, apt.start_pose, widest / 2, apt.size_m)
        nc = len(w.circles)
        for i, label in enumerate(w.labels):
            if label == "wall":
                continue
            one = WorldSpec(circles=w.circles[i:i + 1]) if i < nc else WorldSpec(boxes=w.boxes[i - nc:i - nc + 1])
            assert np.any(reach & (clearance_m(one, pts) <= 1.0)), (w.name, label)   # EpisodeConfig.reach_m


def test_target_is_in_another_room_in_most_seeds(apartments):
    elsewhere = [apt.start_room not in apt.target_rooms for apt in apartments.values()]
    # Drawn with probability 0.75 (TARGET_ELSEWHERE_P); 24 seeds: binomial sd ~0.09.
    assert 0.5 <= np.mean(elsewhere) < 1.0


def test_same_seed_same_apartment_other_seed_other():
    a, b, c = generate_apartment(5, "sofa"), generate_apartment(5, "sofa"), generate_apartment(6, "sofa")
    assert np.array_equal(a.world.circles, b.world.circles) and np.array_equal(a.world.boxes, b.world.boxes)
    assert a.world.labels == b.world.labels and a.start_pose == b.start_pose and a.doorways == b.doorways
    assert to_mjcf(a.scene, 64, 48) == to_mjcf(b.scene, 64, 48)
    assert a.size_m != c.size_m
    assert generate_apartment(5, "sofa", rooms=4).outlines != a.outlines or len(a.outlines) == 4
    assert len(generate_apartment(5, "sofa", rooms=2).outlines) == 2


def test_looks_vary_by_seed_and_never_move_the_layout():
    from cerlp_vln.sim.looks import FIXED
    from cerlp_vln.sim.rooms import generate_room

    for make in (lambda s, app: generate_room(s, "chair", appearance=app),
                 lambda s, app: generate_apartment(s, "chair", appearance=app)):
        varied, fixed = make(3, "varied"), make(3, "fixed")
        assert np.array_equal(varied.world.boxes, fixed.world.boxes) and varied.start_pose == fixed.start_pose
        assert fixed.scene.materials == FIXED.materials and fixed.scene.lights == FIXED.lights
        assert varied.scene.materials != fixed.scene.materials
        assert make(4, "varied").scene.textures != varied.scene.textures
        # One lamp per room, over its centre, besides the sun.
        lamps = [lt for lt in varied.scene.lights if lt.kind == "point"]
        assert len(lamps) == len(varied.outlines)
        for lamp, (x0, y0, x1, y1) in zip(lamps, varied.outlines):
            assert lamp.pos[:2] == pytest.approx(((x0 + x1) / 2, (y0 + y1) / 2), abs=1e-3)


FIXED_ROOM3_SHA256 = "510639c1a814c853135775faa510bc0a83e47083aef3ce59971fb16cdeb665b1"


def test_fixed_room_look_is_the_one_before_looks_varied():
    # sha256 of the MJCF of room 3 (chair) on main at b721eaa, before looks were varied by seed:
    # `appearance: fixed` must give those rooms back to the byte (tests and logs of that time rely on them).
    # The floor plane's grid spacing changed since (0.1 -> 10 m, a render-speed change that only MuJoCo's
    # floor tessellation sees), so the comparison uses the old spacing; and round shapes are drawn as
    # 16-gons since (the <quality> tessellation, another render-speed change), taken out here.
    import dataclasses
    import hashlib
    import re

    from cerlp_vln.sim.rooms import generate_room

    scene = dataclasses.replace(generate_room(3, "chair", appearance="fixed").scene, floor_grid_m=0.1)
    xml, _ = to_mjcf(scene, 320, 240)
    xml = re.sub(r"\n *<!-- Round shapes.*?-->", "", xml, flags=re.S).replace(' numslices="16" numstacks="8"', "")
    assert hashlib.sha256(xml.encode()).hexdigest() == FIXED_ROOM3_SHA256


def test_documents_rebuild_the_scene():
    for cfg in (SceneConfig(seed=9), SceneConfig(kind="apartment", seed=9),
                SceneConfig(kind="apartment", seed=2, rooms=3, door_width_m=1.8, appearance="fixed")):
        room = generate(cfg, "table")
        doc = json.loads(json.dumps(scene_document(room, "table")))   # as the recording stores it
        assert doc["kind"] == cfg.kind and doc["room_seed"] == cfg.seed
        again = scene_from_document(doc, "x.rrd")
        assert np.array_equal(again.world.boxes, room.world.boxes) and again.world.labels == room.world.labels
        assert again.outlines == room.outlines and again.doorways == room.doorways
        assert to_mjcf(again.scene, 64, 48) == to_mjcf(room.scene, 64, 48)
    # A document of a log from before scene kinds: a room, in the fixed look of that time.
    old = scene_from_document({"room_seed": 3, "target": "chair"})
    assert old.kind == "room" and old.options == {"appearance": "fixed"}
    for bad, culprit in [({"room_seed": -1, "target": "chair"}, "room_seed"), ({"kind": "house", "room_seed": 1}, "house"),
                         ({"kind": "apartment", "room_seed": 1, "rooms": 7}, "rooms"),
                         ({"kind": "apartment", "room_seed": 1, "door_width_m": "wide"}, "door_width_m"),
                         ({"room_seed": 3, "target": "chair", "start_pose": [0, 0, 0]}, "starts at")]:
        with pytest.raises(InputError, match=rf"x.rrd: .*{culprit}"):
            scene_from_document(bad, "x.rrd")


def test_generate_scene_refuses_bad_arguments():
    with pytest.raises(InputError, match="kind 'house'"):
        generate_scene("house", 1)
    with pytest.raises(InputError, match="takes no rooms"):
        generate_scene("room", 1, rooms=3)
    with pytest.raises(InputError, match="unknown target class"):
        generate_scene("apartment", 1, "unicorn")
    with pytest.raises(InputError, match="appearance"):
        generate_scene("apartment", 1, appearance="dark")


def test_spl_shortest_path_goes_through_doorways(apartments):
    from cerlp_vln.evaluation.vln import shortest_to_target

    apt = next(a for a in apartments.values() if a.start_room not in a.target_rooms)
    target = FURNITURE[apt.seed % len(FURNITURE)]
    width = ROBOTS[0].body.width
    length = shortest_to_target(apt, target, width, 1.0)
    assert math.isfinite(length)
    # The same apartment with its doorways walled up: the target cannot be reached at all.
    t = WALL_HALF_THICKNESS_M
    plugs = [((d[0] + d[2]) / 2, (d[1] + d[3]) / 2, max(abs(d[2] - d[0]) / 2, t), max(abs(d[3] - d[1]) / 2, t), 0.0)
             for d in apt.doorways]
    w = apt.world
    closed = WorldSpec(circles=w.circles, boxes=np.vstack([w.boxes, plugs]), labels=w.labels + ("wall",) * len(plugs))
    assert shortest_to_target(replace(apt, world=closed), target, width, 1.0) == math.inf


def test_every_room_seed_holds_every_target_class():
    # Room 519 with a sofa found no place for it in its first draw (eval vln then stopped at that
    # episode): such a draw is replaced by the next draw of the same seed, the others stay as they were.
    from cerlp_vln.sim.rooms import FURNITURE, generate_room

    for seed in range(0, 600):
        for target in FURNITURE:
            room = generate_room(seed, target_class=target, appearance="fixed")
            assert target in room.world.labels
    assert generate_room(3, "chair").size_m == generate_room(3, "chair", appearance="fixed").size_m
