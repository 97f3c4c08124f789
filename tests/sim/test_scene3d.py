"""MuJoCo scenes against ray geometry worked out by hand (EGL or OSMesa offscreen)."""

from __future__ import annotations

import dataclasses
import importlib.util

import numpy as np
import pytest

from cerlp_vln.embodiment import Camera, Intrinsics, Mount, load_embodiment
from cerlp_vln.sim.mjcf import Part, SceneSpec, barn_scene, scene_from_world
from cerlp_vln.sim.rooms import FURNITURE, generate_room
from cerlp_vln.sim.world_spec import WorldSpec

from cerlp_vln.sim.scene3d import Scene3D

# Not importorskip: importing mujoco here, before scene3d picks MUJOCO_GL, would fix GLFW.
if importlib.util.find_spec("mujoco") is None:
    pytest.skip("mujoco is not installed", allow_module_level=True)

# Off-centre principal point and fx != fy: rendered exactly through MuJoCo's sensorsize camera.
INTR = Intrinsics(320, 240, 200.0, 180.0, 150.0, 110.0)
CAM = Camera("c", INTR, Mount(0.0, 0.0, 0.4))
WORLD = WorldSpec(circles=[[3.0, 0.5, 0.2]], boxes=[[2.0, -1.0, 0.1, 0.5, 0.0]], circle_heights=[0.8],
                  box_heights=[1.0])


@pytest.fixture(scope="module")
def scene():
    with Scene3D(scene_from_world(WORLD)) as s:
        yield s


def test_box_face_depth_and_id(scene):
    rgb, depth, seg = scene.render((0.0, 0.0, 0.0), CAM)
    assert rgb.shape == (240, 320, 3) and rgb.dtype == np.uint8
    assert depth.dtype == np.float32 and seg.dtype == np.int32
    # Box (id 1) front face x = 2.0 - 0.1 = 1.9 m. World point (1.9, -1.0, 0.5): optical
    # x = 1.0, y = 0.4 - 0.5 = -0.1, z = 1.9 -> u = 150 + 200 * 1/1.9 = 255.26, v = 110 - 180 * 0.1/1.9 = 100.5.
    assert depth[100, 255] == pytest.approx(1.9, abs=1e-4)
    assert seg[100, 255] == 1
    # Cylinder (id 0) at (3.0, 0.5), r 0.2. Pixel u = 114 has optical x/z = (114 - 150)/200 = -0.18,
    # i.e. world ray (Z, 0.18 Z) at height 0.4; (Z - 3)^2 + (0.18 Z - 0.5)^2 = 0.2^2 has the
    # nearer root Z = [6.18 - sqrt(6.18^2 - 4 * 1.0324 * 9.21)] / (2 * 1.0324) = 2.80004.
    assert seg[110, 114] == 0
    assert depth[110, 114] == pytest.approx(2.80004, abs=1e-3)


def test_floor_depth_follows_the_pinhole(scene):
    _, depth, seg = scene.render((0.0, 0.0, 0.0), CAM)
    # A floor pixel in row v sees z = 0 at optical depth Z = h / ((v - cy) / fy) = 0.4 * 180 / (v - 110).
    for v in (150, 200, 230):
        assert depth[v, 20] == pytest.approx(0.4 * 180.0 / (v - 110), rel=1e-4)
        assert seg[v, 20] == -1


def test_camera_follows_robot_pose_and_mount(scene):
    # Turn the robot by +90 deg and move it so that the box is straight ahead again:
    # robot at (2.0, -3.0) facing +y sees the box's face y = -1.5 at 1.5 m along its axis.
    _, depth, seg = scene.render((2.0, -3.0, np.pi / 2), CAM)
    # optical axis pixel (cx, cy) = (150, 110): depth 1.5, object 1
    assert depth[110, 150] == pytest.approx(1.5, abs=1e-4) and seg[110, 150] == 1
    # A mount 0.5 m further forward sees the same face 0.5 m nearer.
    fwd = dataclasses.replace(CAM, mount=Mount(0.5, 0.0, 0.4))
    _, depth2, _ = scene.render((2.0, -3.0, np.pi / 2), fwd)
    assert depth2[110, 150] == pytest.approx(1.0, abs=1e-4)


def test_robot_config_cameras_and_shape(scene):
    emb = load_embodiment("dmr1")
    out = scene.render_cameras((0.0, 0.0, 0.0), emb.cameras, shape=(120, 160))
    assert set(out) == {"front", "left", "right"}
    assert all(v[0].shape == (120, 160, 3) for v in out.values())
    # The box and the cylinder are ahead (x > 0): the front camera sees both; the left and right
    # cameras (yaw +-120 deg) look away from them and see only floor.
    assert {0, 1} <= set(np.unique(out["front"][2]))
    assert set(np.unique(out["left"][2])) == {-1}


def test_nothing_hit_is_inf():
    with Scene3D(SceneSpec((Part("sphere", (0.1,), (2.0, 0.0, 0.4), 0),), floor=False)) as s:
        _, depth, seg = s.render((0.0, 0.0, 0.0), CAM)
    assert np.isinf(depth[0, 0]) and seg[0, 0] == -1
    # sphere centre (2, 0, 0.4): optical (0, 0, 2) -> pixel (150, 110), front surface at 1.9 m
    assert depth[110, 150] == pytest.approx(1.9, abs=1e-4) and seg[110, 150] == 0


def test_room_has_target_and_labels_map_to_segmentation():
    room = generate_room(7, target_class="traffic cone")
    assert "traffic cone" in room.world.labels
    assert room.world.labels.count("wall") == 4
    with Scene3D(room.scene, 160, 120) as s:
        emb = load_embodiment("dmr1")
        ids = set()
        for cam in emb.cameras:
            _, depth, seg = s.render(room.start_pose, cam, shape=(120, 160))
            ids |= set(np.unique(seg).tolist())
            assert np.all(np.isfinite(depth))  # walls and ceiling close the room
    assert ids <= set(range(-1, room.world.n_objects))
    assert any(room.world.labels[i] == "wall" for i in ids if i >= 0)


def test_room_start_is_free_and_target_validated():
    from cerlp_vln.errors import InputError

    room = generate_room(3)
    x, y, _ = room.start_pose
    d_circ = np.hypot(room.world.circles[:, 0] - x, room.world.circles[:, 1] - y) - room.world.circles[:, 2]
    assert np.all(d_circ > 0.5)
    assert set(room.world.labels) <= set(FURNITURE) | {"wall", "clutter"}
    with pytest.raises(InputError, match="unknown target class"):
        generate_room(0, target_class="unicorn")


def test_barn_cylinders_stand_half_a_metre():
    world = WorldSpec(circles=[[2.0, 0.0, 0.075]], circle_heights=[1.0])
    with Scene3D(barn_scene(world), 320, 240) as s:
        _, depth, seg = s.render((0.0, 0.0, 0.0), CAM)
    # Column u = 150 (optical x = 0) hits the cylinder at 1.925 m; its top at z = 0.5 is at
    # v = 110 - 180 * (0.5 - 0.4) / 1.925 = 100.6: row 101 hits, row 100 does not.
    assert seg[101, 150] == 0 and seg[100, 150] != 0
    assert depth[105, 150] == pytest.approx(1.925, abs=1e-3)


def _world_points(depth: np.ndarray, cam: Camera, pose) -> np.ndarray:
    """(H, W, 3) world point of every pixel (its optical depth along the pixel's ray)."""
    from cerlp_vln.sim.scene3d import world_from_base_se3

    k = cam.intrinsics
    v, u = np.mgrid[0:k.height, 0:k.width]
    rays = np.stack([(u - k.cx) / k.fx, (v - k.cy) / k.fy, np.ones_like(u, dtype=float)], -1)
    pts_opt = rays * depth[..., None]
    t = world_from_base_se3(pose) @ cam.base_from_optical
    return pts_opt @ t[:3, :3].T + t[:3, 3]


@pytest.mark.parametrize("kind", ["room", "apartment"])
def test_objects_are_drawn_where_the_collision_world_has_them(kind):
    # Cameras under the ceiling looking straight down, every 2 m over every room: each pixel's 3D
    # point on an object between the floor filter and the body's top lies inside that object's
    # footprint and inside the 2D collision world, and every object is seen so. One source of truth.
    # (Floor pixels may lie inside the 2D world: under a chair's seat or a plant's foliage, seen
    # obliquely, is floor the 2D world blocks for a robot as tall as the overhang.)
    from cerlp_vln.sim.rooms import collision_world
    from cerlp_vln.sim.scenes import generate_scene
    from cerlp_vln.sim.shortest_path import clearance_m

    room = generate_scene(kind, 4, "chair")
    body_h, h_min = 0.45, 0.05
    world2d = collision_world(room, body_h, h_min)
    w = room.world
    nc = len(w.circles)
    cam = Camera("down", Intrinsics(160, 160, 80.0, 80.0, 79.5, 79.5), Mount(0.0, 0.0, 2.4, pitch=np.pi / 2))
    seen: dict[int, int] = {}
    with Scene3D(room.scene, 160, 160) as s:
        for x0, y0, x1, y1 in room.outlines:
            for x in np.arange(x0 + 1.0, x1, 2.0):
                for y in np.arange(y0 + 1.0, y1, 2.0):
                    _, depth, seg = s.render((x, y, 0.0), cam)
                    pts = _world_points(depth, cam, (x, y, 0.0))
                    band = (seg >= 0) & (pts[..., 2] > h_min + 0.01) & (pts[..., 2] < body_h - 0.01)
                    assert np.all(clearance_m(world2d, pts[band][:, :2]) <= 0.01)
                    for i in np.unique(seg[band]):
                        own = WorldSpec(circles=w.circles[i:i + 1]) if i < nc else WorldSpec(
                            boxes=w.boxes[i - nc:i - nc + 1])
                        mine = pts[band & (seg == i)][:, :2]
                        assert np.all(clearance_m(own, mine) <= 0.01), (w.labels[i], i)
                        seen[int(i)] = seen.get(int(i), 0) + len(mine)
    low = [i for i, lab in enumerate(w.labels) if lab != "wall" and
           (w.circle_heights[i] if i < nc else w.box_heights[i - nc]) > h_min + 0.05]
    assert all(seen.get(i, 0) >= 5 for i in low), [(w.labels[i], seen.get(i, 0)) for i in low]
    assert any(w.labels[i] == "wall" for i in seen)


def test_people_are_drawn_where_the_2d_world_has_them_at_every_tick():
    """A person walking across the camera's view: at every tick the 2D world's circle and the
    MuJoCo body stand at the same place, and the depth scan meets the body's front where the
    2D lidar meets the circle."""
    import dataclasses as dc

    from cerlp_vln.embodiment import Body, Lidar, Limits
    from cerlp_vln.sim.mjcf import PersonShape
    from cerlp_vln.sim.pedestrians import Crowd, Pedestrian
    from cerlp_vln.sim.world2d.world import BatchedWorld

    person = Pedestrian([[2.5, -1.0], [2.5, 1.0]], speed_mps=1.0, radius_m=0.25)
    crowd = Crowd((person,))
    world = BatchedWorld([WorldSpec(circles=[[30.0, 30.0, 0.1]])], 1, Lidar(beams=720, fov_deg=360.0))
    world.reset([0], 0, np.zeros((1, 3)), np.array([[5.0, 0.0]]), Body(0.2, 0.2, 0.4, 0.3), Limits(1, 1, 1, 1), crowd)
    spec = dc.replace(SceneSpec((Part("sphere", (0.1,), (30.0, 30.0, 0.4), 0),)),
                      people=(PersonShape(person.radius_m, person.height_m),))
    cam = Camera("c", Intrinsics(320, 240, 200.0, 200.0, 159.5, 119.5), Mount(0.0, 0.0, 0.4))
    with Scene3D(spec, 320, 240) as s:
        for tick in range(0, 21, 4):
            if tick:
                for _ in range(4):
                    world.step(np.zeros(1), np.zeros(1))
            people = world.people(0)
            np.testing.assert_allclose(people[:, :2], crowd.positions(tick * 0.1), atol=1e-12)
            s.set_people(people[:, :2])
            np.testing.assert_allclose(s.data.xpos[1, :2], people[0, :2], atol=1e-9)   # body 1: the person
            _, depth, seg = s.render((0.0, 0.0, 0.0), cam)
            y = people[0, 1]
            # The optical ray through the person's centre at camera height: it meets the
            # cylinder at (distance to the centre) - r, the same as the 2D lidar's beam.
            u = int(round(159.5 - 200.0 * y / 2.5))
            if 0 <= u < 320:
                z = depth[120, u]
                x_hit = z
                y_hit = -(u - 159.5) / 200.0 * z
                assert np.hypot(x_hit - 2.5, y_hit - y) == pytest.approx(0.25, abs=0.01), tick
                assert seg[120, u] == -1     # not a WorldSpec object
    with pytest.raises(Exception, match="set_people"):
        with Scene3D(spec, 64, 48) as s2:
            s2.set_people(np.zeros((2, 2)))
