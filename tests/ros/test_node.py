"""The node on a real ROS graph (loopback, a domain of this run): one node process for the module.

The test process publishes a camera image, its metric depth and odometry, and checks the
node's cmd_vel and virtual scan against the pipeline run directly on the same frames; then
bad messages, stopped images and shutdown, which must each give a zero command and a status
that names the cause. The closed-loop test runs sim-ros + the node until a goal is reached.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from cerlp_vln.ros.client import GraphClient, start_cli, stop_process

pytestmark = pytest.mark.usefixtures("ros_env")

# The robot of the test: the Jackal config (one 320x240 camera, 75 deg), DWA, metric depth from
# the depth topic, no lidar, no VLN (no CLIP weights here).
NODE_ARGS = ["ros", "--robot", "jackal", "--planner", "dwa", "--depth", "ground-truth", "--scorer", "none",
             "--ros-args", "-p", "use_lidar:=false", "-p", "stale_timeout_s:=0.5"]
POSE = np.array([1.0, 2.0, 0.3])
VEL = (0.1, 0.0)
GOAL = POSE[:2] + 4.0 * np.array([math.cos(0.3), math.sin(0.3)])   # 4 m straight ahead


def frames():
    """A wall 2 m in front of the camera (depth 2 m everywhere: a plane normal to the optical axis)."""
    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 256, (240, 320, 3), dtype=np.uint8)
    depth = np.full((240, 320), 2.0, np.float32)
    return rgb, depth


@pytest.fixture(scope="module")
def graph(tmp_path_factory):
    from geometry_msgs.msg import PoseStamped, Twist
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import Image, LaserScan
    from std_msgs.msg import String

    folder = tmp_path_factory.mktemp("node")
    log = folder / "node.log"
    i = NODE_ARGS.index("--ros-args")
    proc = start_cli(*NODE_ARGS[:i], "--bag", str(folder / "node_bag"), *NODE_ARGS[i:], log=log)
    client = GraphClient({"cmd_vel": Twist, "virtual_scan": LaserScan, "cerlp/status": String},
                         {"front/image_raw": Image, "front/depth/image_raw": Image, "odom": Odometry,
                          "goal_pose": PoseStamped})
    # Discovery (and the node's start-up): wait until the node subscribes, never a blind sleep.
    ok = client.wait_matched("goal_pose", 90.0) and client.wait_matched("front/image_raw", 30.0)
    client.wait_for(lambda: client.received["cerlp/status"], 60.0)
    if not ok or proc.poll() is not None:
        stop_process(proc)
        pytest.fail(f"node did not come up:\n{log.read_text()}")
    yield client, proc, log
    stop_process(proc)
    client.close()


def _publish_inputs(client, rgb=None, depth=None, image_msg=None):
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import Image

    from cerlp_vln.ros import convert

    if image_msg is not None:
        client.pub("front/image_raw", image_msg)
    elif rgb is not None:
        client.pub("front/image_raw", convert.fill_image(Image(), rgb, "rgb8"))
    if depth is not None:
        client.pub("front/depth/image_raw", convert.fill_image(Image(), depth, "32FC1"))
    client.pub("odom", convert.fill_odometry(Odometry(), POSE, VEL))


def feeder(node):
    """Fresh inputs put straight into an in-process node (no transport to wait for)."""
    from nav_msgs.msg import Odometry

    from cerlp_vln.ros import convert

    rgb, depth = frames()
    odom = convert.fill_odometry(Odometry(), POSE, VEL)

    def feed():
        now = node._now_s()
        node.inputs.put("odom", convert.odometry_to_state, odom, now)
        node.inputs.put("image/front", lambda _: rgb, None, now)
        node.inputs.put("depth/front", lambda _: depth, None, now)
    return feed


def _status(client) -> str:
    s = client.received["cerlp/status"]
    return s[-1].data if s else ""


def _fresh_status(client, start: int) -> list[str]:
    return [m.data for m in client.received["cerlp/status"][start:]]


def test_cmd_and_scan_match_the_pipeline_run_directly(graph):
    from geometry_msgs.msg import PoseStamped

    from cerlp_vln.app.navigator import TickInput
    from cerlp_vln.ros.params import NodeConfig
    from cerlp_vln.ros.pipeline import build_pipeline

    client, proc, log = graph
    rgb, depth = frames()
    assert client.wait_for(lambda: _status(client).startswith("no goal"), 20.0,
                           every=lambda: _publish_inputs(client, rgb, depth)), _status(client)
    n_status, n_cmd, n_scan = (len(client.received[t]) for t in ("cerlp/status", "cmd_vel", "virtual_scan"))
    goal = PoseStamped()
    goal.header.frame_id = "odom"
    goal.pose.position.x, goal.pose.position.y = float(GOAL[0]), float(GOAL[1])
    client.pub("goal_pose", goal)
    assert client.wait_for(lambda: any(s.startswith("ok") for s in _fresh_status(client, n_status)), 20.0,
                           every=lambda: _publish_inputs(client, rgb, depth)), _status(client)

    # The same frames through the pipeline directly: the first tick after the goal.
    nav, _ = build_pipeline(NodeConfig(robot="jackal", planner="dwa", depth="ground-truth", scorer="none",
                                       use_lidar=False))
    nav.set_goal_world(GOAL)
    out = nav.tick(TickInput(0.0, POSE.copy(), VEL, rgb={"front": rgb}, depth_m={"front": depth}))
    first_ok = next(s for s in _fresh_status(client, n_status) if s.startswith("ok"))
    detail = json.loads(first_ok.split(": ", 1)[1])
    assert (detail["v_mps"], detail["w_radps"]) == pytest.approx(out.cmd, abs=1e-4)
    cmds = [(m.linear.x, m.angular.z) for m in client.received["cmd_vel"][n_cmd:]]
    assert any(c == pytest.approx(out.cmd, abs=1e-6) for c in cmds), (cmds[-5:], out.cmd)
    assert out.cmd[0] > 0.0 or out.cmd[1] != 0.0   # it does move: a real comparison, not two zeros
    # The scan is a pure function of the depth: every scan the node published equals it.
    scans = client.received["virtual_scan"][n_scan:]
    assert scans
    np.testing.assert_array_equal(np.asarray(scans[-1].ranges, np.float32), out.scan.ranges)
    # The wall (plane 2 m ahead of a camera 0.12 m ahead of the drive centre) is 2.12 m straight ahead.
    assert float(out.scan.ranges[out.scan.grid.bin_index(np.array([0.0]))[0]]) == pytest.approx(2.12, abs=0.02)
    assert scans[-1].header.frame_id == "base_link"


def test_bad_messages_give_a_status_error_and_zero_velocity(graph):
    from sensor_msgs.msg import Image

    from cerlp_vln.ros import convert

    client, proc, log = graph
    rgb, depth = frames()
    client.wait_for(lambda: _status(client).startswith("ok"), 20.0, every=lambda: _publish_inputs(client, rgb, depth))
    wrong_encoding = convert.fill_image(Image(), rgb, "rgb8")
    wrong_encoding.encoding = "yuv422"
    wrong_size = convert.fill_image(Image(), rgb[:120, :160], "rgb8")
    for bad, says in ((wrong_encoding, "encoding 'yuv422'"), (wrong_size, "is 160x120, the camera is 320x240")):
        n_status, n_cmd = len(client.received["cerlp/status"]), len(client.received["cmd_vel"])
        assert client.wait_for(lambda: any(says in s for s in _fresh_status(client, n_status)), 20.0,
                               every=lambda: _publish_inputs(client, None, depth, image_msg=bad)), _status(client)
        s = next(s for s in _fresh_status(client, n_status) if says in s)
        # The bad image is named; on a loaded machine a stream the test feeds may be named stale beside it.
        assert s.startswith("stopped: ") and "image/front: bad message" in s
        client.wait_for(lambda: len(client.received["cmd_vel"]) > n_cmd + 1, 5.0)
        last = client.received["cmd_vel"][-1]
        assert (last.linear.x, last.angular.z) == (0.0, 0.0)
        assert proc.poll() is None   # no crash
    # A good image again: moving again.
    assert client.wait_for(lambda: _status(client).startswith("ok"), 20.0,
                           every=lambda: _publish_inputs(client, rgb, depth))


def test_watchdog_stops_the_robot_when_images_stop(graph):
    client, proc, log = graph
    rgb, depth = frames()
    assert client.wait_for(lambda: _status(client).startswith("ok"), 20.0,
                           every=lambda: _publish_inputs(client, rgb, depth))
    assert any(m.linear.x != 0.0 or m.angular.z != 0.0 for m in client.received["cmd_vel"][-5:])
    n_status = len(client.received["cerlp/status"])
    # Odometry keeps coming; the camera goes quiet.
    assert client.wait_for(lambda: any("image/front: stale" in s for s in _fresh_status(client, n_status)), 10.0,
                           every=lambda: _publish_inputs(client)), _status(client)
    n_cmd = len(client.received["cmd_vel"])

    def held_at_zero() -> bool:
        # A command sent before the stale tick may still be in flight on another topic (DDS keeps
        # no order across topics), so judge the commands that follow, not one message.
        after = [(m.linear.x, m.angular.z) for m in client.received["cmd_vel"][n_cmd:]]
        return len(after) >= 3 and all(c == (0.0, 0.0) for c in after[-3:])

    assert client.wait_for(held_at_zero, 10.0, every=lambda: _publish_inputs(client)), \
        [(m.linear.x, m.angular.z) for m in client.received["cmd_vel"][n_cmd:]]
    assert _status(client).startswith("stopped: ")


def test_an_obstacle_against_the_front_gives_zero_cmd_vel_from_the_safety_layer(graph):
    # Depth 0.05 m everywhere: a surface 0.17 m ahead of the drive centre, inside the Jackal's
    # footprint (l_front 0.21 m). The planner still has its goal 4 m ahead; the node's safety
    # layer (on by default) must send zero and say why.
    client, proc, log = graph
    rgb, _ = frames()
    contact = np.full((240, 320), 0.05, np.float32)
    n_status = len(client.received["cerlp/status"])

    def stopped_by_safety() -> bool:
        for s in _fresh_status(client, n_status):
            if s.startswith(("ok", "recovering")) and '"safety"' in s:
                d = json.loads(s.split(": ", 1)[1])
                if d["safety"]["action"] == "stop":
                    return True
        return False

    assert client.wait_for(stopped_by_safety, 20.0, every=lambda: _publish_inputs(client, rgb, contact)), _status(client)
    n_cmd = len(client.received["cmd_vel"])
    client.wait_for(lambda: len(client.received["cmd_vel"]) > n_cmd + 2, 5.0,
                    every=lambda: _publish_inputs(client, rgb, contact))
    assert all((m.linear.x, m.angular.z) == (0.0, 0.0) for m in client.received["cmd_vel"][n_cmd:])


def test_shutdown_publishes_a_zero_command_and_closes_the_bag(graph):
    client, proc, log = graph
    rgb, depth = frames()
    assert client.wait_for(lambda: _status(client).startswith("ok"), 20.0,
                           every=lambda: _publish_inputs(client, rgb, depth))
    n_status = len(client.received["cerlp/status"])
    assert stop_process(proc) == 0, log.read_text()

    def said_and_stopped() -> bool:      # the status and the zero come on two topics, in either order
        last = client.received["cmd_vel"][-1]
        return (any("shutdown" in s for s in _fresh_status(client, n_status))
                and (last.linear.x, last.angular.z) == (0.0, 0.0))

    client.wait_for(said_and_stopped, 5.0)
    assert _status(client) == "stopped: shutdown"
    last = client.received["cmd_vel"][-1]
    assert (last.linear.x, last.angular.z) == (0.0, 0.0)
    # The node recorded its topics, in and out; its last command in the bag is the zero of shutdown.
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    with Reader(log.parent / "node_bag") as reader:
        topics = {c.topic for c in reader.connections}
        cmd_conn = [c for c in reader.connections if c.topic == "/cmd_vel"]
        cmds = [ts.deserialize_cdr(raw, c.msgtype) for c, _, raw in reader.messages(connections=cmd_conn)]
    assert {"/cmd_vel", "/virtual_scan", "/cerlp/status", "/front/image_raw", "/odom", "/goal_pose"} <= topics
    assert (cmds[-1].linear.x, cmds[-1].angular.z) == (0.0, 0.0)
    assert any(c.linear.x != 0.0 for c in cmds)


@pytest.mark.slow
def test_sim_ros_and_node_reach_a_goal_in_closed_loop(tmp_path):
    """sim-ros (jackal: camera + lidar, room 1) and the node over ROS, driving to a free goal;
    sim-ros records a bag of its topics, which then replays (MCAP) into the same outcome."""
    from geometry_msgs.msg import PoseStamped
    from std_msgs.msg import String

    from cerlp_vln.ros.sim_bridge import free_goal
    from cerlp_vln.sim.rooms import generate_room

    room = generate_room(1)
    goal_xy = free_goal(room, 0.25 + 0.3, seed=1)   # what sim-ros prints: max(l_front, l_rear, width / 2) + 0.3
    sim = start_cli("sim-ros", "--robot", "jackal", "--seed", "1", "--bag", str(tmp_path / "sim_bag"),
                    log=tmp_path / "sim.log")
    node = start_cli("ros", "--robot", "jackal", "--planner", "dwa", "--depth", "ground-truth", "--scorer", "none",
                     "--use-sim-time", log=tmp_path / "node.log")
    client = GraphClient({"cerlp/status": String, "sim/status": String}, {"goal_pose": PoseStamped})
    try:
        assert client.wait_matched("goal_pose", 90.0)
        assert client.wait_for(lambda: _status(client).startswith("no goal"), 60.0), \
            _status(client) + (tmp_path / "node.log").read_text()
        goal = PoseStamped()
        goal.header.frame_id = "odom"
        goal.pose.position.x, goal.pose.position.y = float(goal_xy[0]), float(goal_xy[1])
        client.pub("goal_pose", goal)
        # sim/status may not have arrived yet when the first predicate runs: no news is no collision.
        sim_state = lambda: (json.loads(client.received["sim/status"][-1].data)  # noqa: E731
                             if client.received["sim/status"] else {"collided": False})
        done = client.wait_for(lambda: _status(client).startswith("reached") or sim_state()["collided"], 90.0)
        state = sim_state()
        assert done and not state["collided"], (state, _status(client))
        # Reached: within the node's goal tolerance (0.3 m) of the goal, by the simulator's own pose.
        assert math.dist(state["pose"][:2], goal_xy) < 0.3 + 0.05, (state, goal_xy)
        assert state["path_m"] >= math.dist(room.start_pose[:2], goal_xy) - 0.3
    finally:
        stop_process(node)
        sim_rc = stop_process(sim)
        client.close()
    assert sim_rc == 0, (tmp_path / "sim.log").read_text()
    from cerlp_vln.ros.bag_replay import replay_bag
    from cerlp_vln.ros.params import NodeConfig

    res = replay_bag(tmp_path / "sim_bag", NodeConfig(robot="jackal", planner="dwa", depth="ground-truth",
                                                      scorer="none"), goal_xy=goal_xy)
    assert {"/odom", "/front/image_raw", "/front/camera_info", "/front/depth/image_raw", "/scan"} <= set(res.topics)
    assert res.ticks > 30 and res.summary.outcome == "reached"


def test_raising_pipeline_nan_and_over_limit_commands_are_made_safe(ros_env):
    """In this process (no transport to wait for): the planner answers NaN, then far over the
    limits, then the pipeline raises. cmd_vel must be zero, clipped, zero; the status says which."""
    from geometry_msgs.msg import Twist
    from rclpy.parameter import Parameter
    from std_msgs.msg import String

    from cerlp_vln.ros.node import NavigatorNode

    client = GraphClient({"cmd_vel": Twist, "cerlp/status": String}, {})
    node = NavigatorNode(parameter_overrides=[
        Parameter("robot", value="jackal"), Parameter("planner", value="dwa"), Parameter("depth", value="ground-truth"),
        Parameter("scorer", value="none"), Parameter("use_lidar", value=False),
        Parameter("safety", value="off")])   # the node's own last clip, without the smoother's ramp
    client.executor.add_node(node)
    feed = feeder(node)

    def last_cmd():
        m = client.received["cmd_vel"][-1]
        return m.linear.x, m.angular.z

    try:
        node.nav.set_goal_world(GOAL)
        assert client.wait_for(lambda: _status(client).startswith("ok"), 20.0, every=feed), _status(client)
        node.nav.planner.command = lambda inp: (float("nan"), 1.0)
        n = len(client.received["cmd_vel"])
        client.wait_for(lambda: len(client.received["cmd_vel"]) > n + 2, 10.0, every=feed)
        assert last_cmd() == (0.0, 0.0)
        node.nav.planner.command = lambda inp: (10.0, -10.0)
        n = len(client.received["cmd_vel"])
        client.wait_for(lambda: len(client.received["cmd_vel"]) > n + 2, 10.0, every=feed)
        # Jackal limits: v_max 0.5 m/s, w_max 1.5708 rad/s
        assert last_cmd() == pytest.approx((0.5, -1.5708))

        # No CLIP weights here: an instruction is refused, named in the status; the robot keeps its goal.
        node._on_instruction(String(data="find a chair"))
        n = len(client.received["cerlp/status"])
        assert client.wait_for(lambda: any("VLN unavailable" in s for s in _fresh_status(client, n)), 10.0, every=feed)

        def boom(_):
            raise RuntimeError("boom")
        node.nav.tick = boom
        n = len(client.received["cerlp/status"])
        assert client.wait_for(lambda: any("pipeline raised RuntimeError: boom" in s
                                           for s in _fresh_status(client, n)), 10.0, every=feed)
        assert _status(client).startswith("error: ")
        assert last_cmd() == (0.0, 0.0)
    finally:
        client.executor.remove_node(node)
        node.destroy_node()
        client.close()


def test_twist_stamped_by_parameter(ros_env):
    from geometry_msgs.msg import TwistStamped
    from rclpy.parameter import Parameter

    from cerlp_vln.ros.node import NavigatorNode

    client = GraphClient({"cmd_vel": TwistStamped}, {})
    node = NavigatorNode(parameter_overrides=[
        Parameter("robot", value="jackal"), Parameter("planner", value="dwa"), Parameter("depth", value="ground-truth"),
        Parameter("scorer", value="none"), Parameter("twist_stamped", value=True)])
    client.executor.add_node(node)
    try:
        # No inputs at all: the node's timer publishes zeros; this one is over the limit (v_max 0.5).
        assert client.wait_for(lambda: any(m.twist.linear.x == 0.5 for m in client.received["cmd_vel"]), 10.0,
                               every=lambda: node.publish_command(10.0, 0.25))
        m = next(m for m in client.received["cmd_vel"] if m.twist.linear.x == 0.5)
        assert m.twist.angular.z == 0.25 and m.header.frame_id == "base_link"
    finally:
        client.executor.remove_node(node)
        node.destroy_node()
        client.close()


def test_an_errand_on_the_instruction_topic_reports_each_target_reached(ros_env):
    """The instruction topic takes an errand; the status names the target sought (k/n) and says
    once when each is reached, then the node goes on to the next. No CLIP weights here: the node
    gets the oracle high level (which scores no image, so its stops are set by hand)."""
    from rclpy.parameter import Parameter
    from std_msgs.msg import String

    from cerlp_vln.app.assembly import build_high_level
    from cerlp_vln.ros.node import NavigatorNode
    from cerlp_vln.vln.config import load_vln_config
    from cerlp_vln.vln.oracle import OracleScorer

    client = GraphClient({"cerlp/status": String}, {"instruction": String})
    node = NavigatorNode(parameter_overrides=[
        Parameter("robot", value="jackal"), Parameter("planner", value="dwa"), Parameter("depth", value="ground-truth"),
        Parameter("scorer", value="none"), Parameter("use_lidar", value=False)])
    node.nav.high_level = build_high_level(node.nav.embodiment, load_vln_config("default", ["scorer=oracle"]),
                                           OracleScorer({1: "chair", 2: "sofa"}))
    client.executor.add_node(node)
    feed = feeder(node)

    def said(text: str, start: int = 0) -> bool:
        return any(text in s for s in _fresh_status(client, start))

    try:
        assert client.wait_matched("instruction", 30.0)
        client.pub("instruction", String(data="go to the chair, then the sofa"))
        assert client.wait_for(lambda: said('"target": "1/2 chair"'), 20.0, every=feed), _status(client)
        node.nav.reached = True                       # the stop rule fired at the chair
        assert client.wait_for(lambda: said('"target_reached": "1/2 chair"'), 10.0, every=feed)
        assert client.wait_for(lambda: said('"target": "2/2 sofa"'), 10.0, every=feed)
        node.nav.reached = True                       # ... and at the sofa: the errand is done
        assert client.wait_for(lambda: said('"target_reached": "2/2 sofa"'), 10.0, every=feed)
        n = len(client.received["cerlp/status"])
        client.wait_for(lambda: len(client.received["cerlp/status"]) > n + 5, 10.0, every=feed)
        assert not said("target_reached", n)           # said once
        # An instruction it does not understand is refused in the status; the task is kept.
        client.pub("instruction", String(data="find the chair, not the sofa"))
        assert client.wait_for(lambda: said("'not' is a negation", n), 10.0, every=feed)
    finally:
        client.executor.remove_node(node)
        node.destroy_node()
        client.close()


def test_the_node_keeps_publishing_cmd_vel_while_a_slow_decision_runs(ros_env):
    """decisions: async (the node's default): a decision that takes a second runs beside the control
    timer, which keeps publishing cmd_vel; the status then says how old the decision was."""
    from geometry_msgs.msg import Twist
    from rclpy.parameter import Parameter
    from std_msgs.msg import String

    from cerlp_vln.app.assembly import build_high_level
    from cerlp_vln.app.decision_worker import DecisionWorker
    from cerlp_vln.ros.node import NavigatorNode
    from cerlp_vln.vln.config import load_vln_config
    from tests.app.test_decision_worker import SlowScorer

    client = GraphClient({"cmd_vel": Twist, "cerlp/status": String}, {})
    node = NavigatorNode(parameter_overrides=[
        Parameter("robot", value="jackal"), Parameter("planner", value="dwa"), Parameter("depth", value="ground-truth"),
        Parameter("scorer", value="none"), Parameter("use_lidar", value=False)])
    assert node.cfg.decisions == "async"
    hl = build_high_level(node.nav.embodiment, load_vln_config("paper"), SlowScorer(1.0))
    node.nav.high_level, node.nav.worker = hl, DecisionWorker(hl)
    client.executor.add_node(node)
    feed = feeder(node)
    try:
        node._on_instruction(String(data="find a chair"))
        busy = lambda: node.nav.worker.busy  # noqa: E731
        assert client.wait_for(busy, 10.0, every=feed)
        n = len(client.received["cmd_vel"])
        assert client.wait_for(lambda: not busy(), 10.0, every=feed)
        assert len(client.received["cmd_vel"]) - n >= 5      # ~10 in the second the decision took
        assert client.wait_for(lambda: any("decision_latency_ms" in s for s in _fresh_status(client, 0)), 10.0,
                               every=feed)
    finally:
        client.executor.remove_node(node)
        node.close()
        node.destroy_node()
        client.close()
