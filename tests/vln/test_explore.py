"""Policy ``explore``: the paper's decisions whenever the paper's rules see the target, the
paper's stop rule, and a reachable frontier (or a side camera's sighting) otherwise."""

from __future__ import annotations

import math

import numpy as np

from cerlp_vln.app.assembly import build_high_level
from cerlp_vln.app.episode import scaled_embodiment
from cerlp_vln.embodiment import load_embodiment
from cerlp_vln.mapping.candidates import find_candidates
from cerlp_vln.mapping.frontiers import reachability
from cerlp_vln.scan import Scan, ScanGrid
from cerlp_vln.vln.config import load_vln_config
from cerlp_vln.vln.explore import camera_wedges, seen_from_m
from cerlp_vln.vln.oracle import OracleScorer
from cerlp_vln.vln.rules import region_columns

EMB = scaled_embodiment(load_embodiment("dmr1"), 60)     # three cameras (front, left, right), 60 x 45 px
H, W = EMB.cameras[0].intrinsics.height, EMB.cameras[0].intrinsics.width
GRID = ScanGrid(360, 2 * math.pi, 0.05, 10.0)


def planner(policy: str, **over):
    cfg = load_vln_config("paper", [f"policy={policy}", "scorer=oracle"] + [f"{k}={v}" for k, v in over.items()])
    hl = build_high_level(EMB, cfg, OracleScorer({1: "chair", 2: "sofa"}))
    hl.set_instruction("find a chair")
    return hl


def room_scan(half_m: float = 2.5) -> Scan:
    """A square room of side 2 half_m around the robot (at its centre, facing +x)."""
    a = GRID.angles()
    r = half_m / np.maximum(np.abs(np.cos(a)), np.abs(np.sin(a)))
    return Scan(GRID, r.astype(np.float32))


def frames(rng: np.random.Generator, front_fill: float, side_fill: float = 0.0) -> dict[str, np.ndarray]:
    """Segmentations: a chair patch covering about ``front_fill`` of one region of the front camera."""
    out = {}
    for cam in EMB.cameras:
        seg = np.zeros((H, W), dtype=np.int32)
        fill = front_fill if cam.name == "front" else side_fill
        if fill > 0:
            k = int(rng.integers(0, 3))
            u0, u1 = round(k * W / 3), round((k + 1) * W / 3)
            rows = max(1, round(fill * H))
            seg[:rows, u0:u1] = 1
            seg[rng.integers(0, H, 5), rng.integers(0, W, 5)] = 1   # specks elsewhere
        out[cam.name] = seg
    return out


def test_explore_and_paper_agree_whenever_the_rules_see_the_target():
    rng = np.random.default_rng(0)
    paper, explore = planner("paper"), planner("explore")
    scan, pose = room_scan(), np.array([0.0, 0.0, 0.0])
    n_seen = 0
    for _ in range(60):
        seg = frames(rng, float(rng.choice([0.0, 0.02, 0.06, 0.1, 0.3, 0.8])), float(rng.choice([0.0, 0.3])))
        rgb = {n: np.zeros((H, W, 3), np.uint8) for n in seg}
        explore.observe(scan, pose)
        a = paper.step(rgb["front"], pose, seg["front"], scan)
        b = explore.step_views(rgb, pose, seg, scan)
        assert np.array_equal(a.scores.scores, b.scores.scores)
        assert a.reached == b.reached                      # the stop rule is the paper's, always
        if a.command.s_max > paper.cfg.rules.s_turn:
            n_seen += 1
            assert b.command == a.command and np.array_equal(a.goal_world, b.goal_world)
            assert b.path_world is None
        else:
            assert b.command.rule in ("side", "recall", "frontier", "explore")
    assert 10 < n_seen < 60


def test_explore_scores_every_camera_and_heads_for_a_side_sighting():
    hl = planner("explore")
    assert [c.name for c in hl.cameras] == ["front", "left", "right"]
    scan, pose = room_scan(), np.array([0.0, 0.0, 0.0])
    hl.observe(scan, pose)
    seg = {c.name: np.zeros((H, W), np.int32) for c in EMB.cameras}
    seg["left"][:, :] = 1                                   # the chair fills the left camera (yaw +120 deg)
    rgb = {n: np.zeros((H, W, 3), np.uint8) for n in seg}
    step = hl.step_views(rgb, pose, seg, scan)
    assert set(step.views) == {"front", "left", "right"} and step.views["left"].scores.min() > 0.99
    assert step.command.rule == "side" and step.command.theta_cmd_rad > math.radians(60)
    # The value map holds the sighting to the left of the robot, not in front.
    vm, g = hl.memory.values, hl.memory.grid
    left, front = g.cell([-0.5, 1.5]), g.cell([1.5, 0.0])
    assert vm.value[left[1], left[0]] > 0.99 and vm.value[front[1], front[0]] == 0.0


def test_recall_keeps_the_last_sighting_for_a_few_decisions_in_which_nothing_sees_it():
    scan, pose = room_scan(), np.array([0.0, 0.0, 0.0])
    seen = {c.name: np.zeros((H, W), np.int32) for c in EMB.cameras}
    seen["left"][:, :] = 1                                   # the chair fills the left camera
    unseen = {c.name: np.zeros((H, W), np.int32) for c in EMB.cameras}
    rgb = {n: np.zeros((H, W, 3), np.uint8) for n in seen}

    def rules(recall: int) -> list[str]:
        hl = planner("explore", **{"explore.recall_decisions": recall})
        hl.observe(scan, pose)
        first = hl.step_views(rgb, pose, seen, scan)
        steps = [hl.step_views(rgb, pose, unseen, scan) for _ in range(3)]
        assert all(np.allclose(s.goal_world, first.goal_world) for s in steps if s.command.rule == "recall")
        return [first.command.rule] + [s.command.rule for s in steps]

    # A closed room, all seen: no frontier is left, so without recall the paper's exploring step.
    assert rules(0) == ["side", "explore", "explore", "explore"]
    assert rules(2) == ["side", "recall", "recall", "explore"]


def test_a_faint_sighting_is_inspected_from_close_by_once():
    # A closed room, all explored (no frontier): the front camera's center region holds a little
    # chair (S ~0.36, below s_turn) against the wall 2.5 m ahead.
    scan = room_scan()
    seg = {c.name: np.zeros((H, W), np.int32) for c in EMB.cameras}
    seg["front"][H // 2, W // 3:2 * W // 3] = 1
    rgb = {n: np.zeros((H, W, 3), np.uint8) for n in seg}
    rules = []
    for min_value in (0.0, 0.3):
        hl = planner("explore", **{"explore.candidates.min_value": min_value})
        pose = np.zeros(3)
        hl.observe(scan, pose)
        step = hl.step_views(rgb, pose, seg, scan)
        assert 0.3 < step.command.s_max < hl.cfg.rules.s_turn
        rules.append(step.command.rule)
    assert rules == ["explore", "inspect"]
    # The goal: within view_m (0.7 m) of the wall ahead, inside the center wedge, along an A* path.
    assert 1.7 < step.goal_world[0] < 2.3 and abs(step.goal_world[1]) < 1.0 and step.path_world is not None
    # Looked at from there, what lay within 1 m (inspect_m) is inspected: no candidate keeps it.
    near = np.array([step.goal_world[0], step.goal_world[1], 0.0])
    a = GRID.angles()
    c, s_ = np.cos(a), np.sin(a)
    with np.errstate(divide="ignore"):
        walls = [np.where(c > 0, (2.5 - near[0]) / c, np.inf), np.where(c < 0, (-2.5 - near[0]) / c, np.inf),
                 np.where(s_ > 0, (2.5 - near[1]) / s_, np.inf), np.where(s_ < 0, (-2.5 - near[1]) / s_, np.inf)]
    near_scan = Scan(GRID, np.min(walls, axis=0).astype(np.float32))
    hl.observe(near_scan, near)
    blank = {c.name: np.zeros((H, W), np.int32) for c in EMB.cameras}
    hl.step_views(rgb, near, blank, near_scan)
    mem = hl.memory
    _, dist = reachability(mem.grid, near[:2], EMB.body.width, mem.cfg.frontiers)
    left = find_candidates(mem.grid, mem.values.value, mem.values.inspected, dist, mem.cfg.candidates)
    cells = np.concatenate([c.cells for c in left]) if left else np.zeros((0, 2), int)
    assert np.linalg.norm(mem.grid.center_world(cells) - near[:2], axis=1).min(initial=np.inf) > 0.95


def test_explore_goes_to_a_reachable_frontier_when_nothing_is_seen():
    hl = planner("explore")
    # A corridor-like room: walls 1 m left and right, open 3 m ahead (no return), wall behind.
    a = GRID.angles()
    r = np.minimum(np.where(np.abs(np.sin(a)) > 1e-6, 1.0 / np.abs(np.sin(a)), 10.0),
                   np.where(np.cos(a) < -1e-6, -1.0 / np.cos(a), 10.0))
    r = np.where((r * np.cos(a) > 4.0), 10.0, r)
    scan, pose = Scan(GRID, r.astype(np.float32)), np.array([0.0, 0.0, 0.0])
    hl.observe(scan, pose)
    seg = {c.name: np.zeros((H, W), np.int32) for c in EMB.cameras}
    step = hl.step_views({n: np.zeros((H, W, 3), np.uint8) for n in seg}, pose, seg, scan)
    assert step.command.rule == "frontier" and len(step.frontiers) >= 1
    assert step.goal_world[0] > 2.0 and abs(step.goal_world[1]) < 1.0        # ahead, inside the corridor
    assert step.path_world is not None and np.allclose(step.path_world[-1], step.goal_world)
    view = hl.map_view(step)
    assert view.occupancy.dtype == np.uint8 and (view.occupancy == 128).any() and (view.occupancy == 0).any()


def test_stop_max_depth_needs_the_target_near():
    far = planner("paper", **{"stop.max_depth_m": 1.0})
    paper = planner("paper")
    seg = np.zeros((H, W), np.int32)
    seg[:, :] = 1
    rgb, pose = np.zeros((H, W, 3), np.uint8), np.zeros(3)
    # The chair fills the view (center best, S ~ 1) but the scan says it is 2.5 m away: the paper stops
    # after k decisions, the option does not; at 0.8 m it stops as the paper does.
    a = [paper.step(rgb, pose, seg, room_scan(2.5)).reached for _ in range(4)]
    b = [far.step(rgb, pose, seg, room_scan(2.5)).reached for _ in range(4)]
    c = [far.step(rgb, pose, seg, room_scan(0.8)).reached for _ in range(4)]
    assert a == c == [False, False, True, True] and b == [False] * 4


def test_stop_max_depth_by_the_nearest_return_sees_a_thin_target():
    # The room 2.5 m away but for a table leg, 0.8 m straight ahead (three bins of the center
    # wedge): its median is far, its nearest return near.
    scan = room_scan(2.5)
    ranges = scan.ranges.copy()
    ranges[scan.grid.bin_index(np.radians([-1.0, 0.0, 1.0]))] = 0.8
    scan = Scan(GRID, ranges)
    seg = np.zeros((H, W), np.int32)
    seg[:, :] = 1
    rgb, pose = np.zeros((H, W, 3), np.uint8), np.zeros(3)
    median = planner("paper", **{"stop.max_depth_m": 1.0})
    nearest = planner("paper", **{"stop.max_depth_m": 1.0, "stop.depth_statistic": "min"})
    assert [median.step(rgb, pose, seg, scan).reached for _ in range(3)] == [False] * 3
    assert [nearest.step(rgb, pose, seg, scan).reached for _ in range(3)] == [False, False, True]


def test_blind_bearings_of_a_one_camera_robot_get_the_obstacles_the_map_holds():
    emb = scaled_embodiment(load_embodiment("dmr6"), 60)        # one narrow front camera
    cfg = load_vln_config("paper", ["policy=explore", "scorer=oracle", "explore.blind_fill_m=3.0"])
    hl = build_high_level(emb, cfg, OracleScorer({1: "chair"}))
    hl.set_instruction("find a chair")
    a = GRID.angles()
    covered = np.abs(a) < np.radians(30)
    # Facing +x, the camera sees a wall 1 m ahead; the rest of the scan is blind (range_max).
    wall = Scan(GRID, np.where(covered, 1.0 / np.maximum(np.cos(a), 1e-6), GRID.range_max).astype(np.float32))
    hl.observe(wall, np.zeros(3))
    # Turned to face -x (a wall 2 m ahead now): the bins behind it get the wall seen before, ~1 m.
    ahead = Scan(GRID, np.where(covered, 2.0 / np.maximum(np.cos(a), 1e-6), GRID.range_max).astype(np.float32))
    filled = hl.observe(ahead, np.array([0.0, 0.0, math.pi]))
    back = GRID.bin_index(np.array([math.pi]))[0]
    assert abs(float(filled.ranges[back]) - 1.0) < 0.1
    assert np.array_equal(filled.ranges[covered], ahead.ranges[covered])        # what a camera sees stands
    off = build_high_level(emb, load_vln_config("paper", ["policy=explore", "scorer=oracle"]), OracleScorer({}))
    off.set_instruction("find a chair")
    off.observe(wall, np.zeros(3))
    assert off.observe(ahead, np.array([0.0, 0.0, math.pi])).ranges[back] == GRID.range_max


def test_a_camera_ahead_of_the_centre_sees_its_fields_edge_only_far_out():
    """DMR6's camera sits 0.15 m ahead of the drive centre with an 80 deg field: the bearing 35 deg
    off the axis (inside the field as seen from the centre) is in view only from about a metre on,
    the axis from where the floor enters the image; bearings outside the field never. By the
    horizontal field alone, the axis is seen from the camera on, and DMR1's ring of three cameras at
    one point leaves no bearing unseen."""
    emb = scaled_embodiment(load_embodiment("dmr6"), 320)
    cam = emb.cameras[0]
    a = np.radians([0.0, 35.0, -35.0, 90.0, 180.0])
    s = seen_from_m(a, emb.cameras, emb.scan.h_min, 10.0)
    k = cam.intrinsics
    floor_m = cam.mount.x + (cam.mount.z - emb.scan.h_min) * k.fy / (k.height - 0.5 - k.cy)
    assert abs(s[0] - floor_m) < 0.03
    assert 0.9 < s[1] < 2.0 and abs(s[1] - s[2]) < 0.03
    assert np.isinf(s[3]) and np.isinf(s[4])
    level = seen_from_m(a, emb.cameras, None, 10.0)   # at the camera's height: its horizontal field only
    assert level[0] <= cam.mount.x + 0.02 and abs(level[1] - s[1]) < 0.05 and np.isinf(level[3])
    ring = scaled_embodiment(load_embodiment("dmr1"), 320)  # three cameras at one point, fields overlapping
    assert not seen_from_m(GRID.angles(), ring.cameras, None, 10.0).any()
    no_camera = seen_from_m(a, (), 0.05, 10.0)
    assert np.isinf(no_camera).all()


def test_the_near_part_of_a_bearing_the_camera_misses_gets_the_obstacle_the_map_holds():
    """A post seen 0.9 m ahead; the robot turns so that it lies 36 deg off the heading, where the
    camera (0.15 m ahead of the centre) no longer sees it though the bearing is inside its field:
    the map keeps the post (the beam past it does not clear it) and the scan gets it back."""
    emb = scaled_embodiment(load_embodiment("dmr6"), 60)
    cfg = load_vln_config("paper", ["policy=explore", "scorer=oracle", "explore.blind_fill_m=3.0"])
    hl = build_high_level(emb, cfg, OracleScorer({1: "chair"}))
    hl.set_instruction("find a chair")
    a = GRID.angles()
    post = np.zeros(GRID.bins, dtype=bool)
    post[GRID.bin_index(np.radians(np.arange(-4.0, 5.0)))] = True     # 0.14 m wide
    seen = Scan(GRID, np.where(post, 0.9, 4.0).astype(np.float32))
    for _ in range(3):
        hl.observe(seen, np.zeros(3))
    yaw = math.radians(36.0)                       # the post now at bearing -36 deg
    beyond = Scan(GRID, np.full(GRID.bins, 4.0, np.float32))   # the camera looks past it
    for _ in range(5):
        filled = hl.observe(beyond, np.array([0.0, 0.0, yaw]))
    b = GRID.bin_index(np.radians([-36.0]))[0]
    assert abs(float(filled.ranges[b]) - 0.9) < 0.1
    ahead = GRID.bin_index(np.radians([0.0]))[0]
    assert filled.ranges[ahead] == beyond.ranges[ahead]     # what the camera sees stands


def test_stop_range_in_the_best_third_is_not_fooled_by_a_thing_in_front_of_the_target():
    """The chair fills the center region but its right third, where a box stands 0.5 m off; the
    chair itself is 1.6 m away. The nearest return of the whole center region (the box) counts the
    stop; read in the best-scoring third of the region, it does not, and nor does the robot hold.
    With the chair 0.8 m off in that third, the stop counts as before."""
    over = {"rules.center_margin": 0.05, "stop.max_depth_m": 1.0, "stop.depth_statistic": "min", "stop.hold_m": 0.8}
    hl = planner("paper", **over)
    cam = EMB.cameras[0]
    thirds = camera_wedges(cam, region_columns(W)[1]).edges_rad
    a = GRID.angles()
    right = (a <= thirds[2]) & (a >= thirds[3])
    u0, u1 = region_columns(W)[1]
    seg = np.ones((H, W), np.int32)
    seg[:, u0 + 2 * (u1 - u0) // 3:u1] = 0          # the box hides the chair in the right third
    rgb, pose = np.zeros((H, W, 3), np.uint8), np.zeros(3)

    def scan_with(chair_m: float) -> Scan:
        return Scan(GRID, np.where(right, 0.5, np.minimum(room_scan(2.5).ranges, chair_m)).astype(np.float32))

    whole = [hl.step(rgb, pose, seg, scan_with(1.6)) for _ in range(3)]
    assert [s.reached for s in whole] == [False, False, True] and whole[0].hold
    best = planner("paper", **over, **{"stop.depth_where": "best_third"})
    far = [best.step(rgb, pose, seg, scan_with(1.6)) for _ in range(3)]
    assert [s.reached for s in far] == [False] * 3 and not any(s.hold for s in far)
    assert [best.step(rgb, pose, seg, scan_with(0.8)).reached for _ in range(3)] == [False, False, True]


def test_a_stop_needs_the_targets_own_pixels_within_near_pixels_m():
    """A post 0.5 m ahead stands in front of a chair 1.6 m off that fills the center region around
    it: the scan's nearest return (the post's) is in reach and the paper's rule would stop. With
    stop.near_pixels_m 1.0 the center crop is scored again with the pixels beyond 1 m masked, only
    the post is left in it and the stop does not count; with the chair itself 0.8 m off it does.
    The same decisions come from a step_views call without depth as from one with near_pixels_m off."""
    over = {"rules.center_margin": 0.05, "stop.max_depth_m": 1.0, "stop.depth_statistic": "min"}
    u0, u1 = region_columns(W)[1]
    post = slice(u0 + (u1 - u0) // 3, u0 + 2 * (u1 - u0) // 3)
    seg = np.ones((H, W), np.int32)
    seg[:, post] = 0                                  # the post: not the chair
    rgb, pose = np.zeros((H, W, 3), np.uint8), np.zeros(3)
    scan = Scan(GRID, np.minimum(room_scan(2.5).ranges, 0.5).astype(np.float32))   # the post in reach

    def depth_with(chair_m: float) -> dict:
        d = np.full((H, W), chair_m, np.float32)
        d[:, post] = 0.5
        return {EMB.cameras[0].name: d}

    def stops(hl, depth) -> list[bool]:
        return [hl.step_views({"front": rgb}, pose, {"front": seg}, scan, depth).reached for _ in range(3)]

    assert stops(planner("paper", **over), depth_with(1.6)) == [False, False, True]
    near = {**over, "stop.near_pixels_m": 1.0}
    assert stops(planner("paper", **near), depth_with(1.6)) == [False] * 3
    assert stops(planner("paper", **near), depth_with(0.8)) == [False, False, True]
    assert stops(planner("paper", **near), None) == [False, False, True]   # no depth image: as without it


def wall_with_a_narrow_gap() -> "OccupancyGrid":
    """A free room x in [-1, 4], y in [-3, 3], walled, with a wall across it at x = 1.5 from y = -1.2
    to 1.2 but for a 0.6 m gap around y = 0: the way round (1.8 m wide) is open beyond |y| = 1.2."""
    from cerlp_vln.mapping.occupancy import OccupancyConfig, OccupancyGrid

    cfg = OccupancyConfig(resolution_m=0.05, size_m=10.0)
    g = OccupancyGrid(cfg, np.array([1.5, 0.0]))
    xy = g.center_world(np.stack(np.meshgrid(np.arange(g.shape[1]), np.arange(g.shape[0])), axis=-1))
    x, y = xy[..., 0], xy[..., 1]
    inside = (x > -1.0) & (x < 4.0) & (np.abs(y) < 3.0)
    walls = ((x > -1.1) & (x < 4.1) & (np.abs(y) < 3.1) & ~inside) | (
        (np.abs(x - 1.5) < 0.05) & (np.abs(y) < 1.2) & (np.abs(y) > 0.3))
    g.logodds[inside] = cfg.l_min
    g.logodds[walls] = cfg.l_max
    g.touched[:] = inside | walls
    return g


def test_route_goals_takes_a_wide_body_round_a_gap_it_cannot_pass():
    from cerlp_vln.mapping.frontiers import distance_cells
    from cerlp_vln.vln.explore import EpisodeMemory, ExploreConfig

    grid, robot = wall_with_a_narrow_gap(), np.array([0.0, 0.0, 0.0])
    off = EpisodeMemory(ExploreConfig(), 1.0, EMB.cameras)
    on = EpisodeMemory(ExploreConfig(route_goals=True), 1.0, EMB.cameras)
    off.grid = on.grid = grid
    assert off.route(robot, np.array([3.0, 0.0])) is None          # off: the local planner gets the goal itself
    path = on.route(robot, np.array([3.0, 0.0]))
    # The straight line goes through the 0.6 m gap; the 1 m body's path goes round the wall's end,
    # every cell of it at least half the body's width (plus the clearance) from an obstacle.
    assert path is not None and np.allclose(path[-1], [3.0, 0.0])
    assert np.abs(path[:, 1]).max() > 1.2
    clear_m = distance_cells(~grid.occupied()) * grid.resolution_m
    assert clear_m[tuple(grid.cell(path[5:]).T[::-1])].min() > 0.5 + ExploreConfig().frontiers.clearance_m
    # A goal too near the wall for the body: the path leads to the nearest cell the body can hold,
    # then to the goal itself (the local planner's last step).
    near_wall = on.route(robot, np.array([3.0, 2.8]))
    assert np.allclose(near_wall[-1], [3.0, 2.8])
    inflation_m = 0.5 + ExploreConfig().frontiers.clearance_m           # the wall's face is at y = 3
    assert abs(near_wall[-2, 1] - (3.0 - inflation_m)) < 0.1 and abs(near_wall[-2, 0] - 3.0) < 0.1
    # A goal walled off from the robot (a wall across the room at x = 2.5): no path, the goal itself.
    g2 = wall_with_a_narrow_gap()
    g2.logodds[:, g2.cell(np.array([2.5, 0.0]))[0]] = g2.cfg.l_max
    on.grid = g2
    assert on.route(robot, np.array([3.0, 0.0])) is None


def test_an_errand_fills_the_later_targets_value_maps_on_the_way_and_keeps_them():
    """"find a chair, then a sofa": a sofa seen while the chair is sought goes into the sofa's value
    map (not the chair's); after the chair's stop the sofa is sought on the same map."""
    hl = planner("explore")
    targets = hl.set_instruction("find a chair, then a sofa")
    assert [t.class_name for t in targets] == ["chair", "sofa"] and hl.target.class_name == "chair"
    scan, pose = room_scan(), np.array([0.0, 0.0, 0.0])
    hl.observe(scan, pose)
    seg = {c.name: np.zeros((H, W), np.int32) for c in EMB.cameras}
    seg["left"][:, :] = 2                                   # the sofa fills the left camera
    rgb = {n: np.zeros((H, W, 3), np.uint8) for n in seg}
    step = hl.step_views(rgb, pose, seg, scan)
    assert step.command.rule != "side"                      # the chair is sought: a sofa is no sighting
    left = hl.memory.grid.cell([-0.5, 1.5])
    chair_map, sofa_map = hl.memory.value_maps
    assert chair_map.value[left[1], left[0]] == 0.0 and sofa_map.value[left[1], left[0]] > 0.99
    assert hl.seen_ahead[1] > hl.cfg.rules.s_turn and hl.seen_ahead[0] == 0.0
    grid = hl.memory.grid
    assert hl.next_target().class_name == "sofa"
    assert hl.memory.grid is grid and hl.memory.values is sofa_map    # the map and what it learned are kept
    assert hl.stop.count == 0
    assert hl.next_target() is None and hl.target.class_name == "sofa"   # the last stays sought
    hl.set_instruction("find a sofa")                       # a new instruction starts afresh
    assert hl.memory.grid is None and hl.leg == 0
