"""The ``dclp`` planner: weights + config round trip, clear errors, a finite command for every robot.

Most tests use a freshly initialised, seeded network of the real architecture saved to a
temporary file (never presented as a trained policy); the last ones load the shipped policy.
"""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from cerlp_vln.config import list_configs  # noqa: E402
from cerlp_vln.embodiment import load_embodiment  # noqa: E402
from cerlp_vln.errors import CerlpError  # noqa: E402
from cerlp_vln.planning import PlannerInput, make_planner  # noqa: E402
from cerlp_vln.planning.dclp.network import Actor  # noqa: E402
from cerlp_vln.planning.dclp.config import NetworkConfig  # noqa: E402
from cerlp_vln.planning.dclp.policy import SHIPPED_WEIGHTS, DclpConfig, DclpPlanner, load_actor, save_policy  # noqa: E402
from cerlp_vln.scan import Scan, ScanGrid  # noqa: E402


@pytest.fixture(scope="module")
def weights(tmp_path_factory):
    torch.manual_seed(0)
    path = tmp_path_factory.mktemp("w") / "dclp.pt"
    return save_policy(Actor(), DclpConfig(), path, {"note": "random init, test only"})


def _scan(emb, rng):
    s = emb.scan
    grid = ScanGrid(s.bins, math.radians(s.fov_deg), s.range_min, s.range_max)
    return Scan(grid, rng.uniform(0.3, s.range_max, s.bins).astype(np.float32))


def test_round_trip_gives_the_same_actions(weights):
    torch.manual_seed(0)
    original = Actor()
    actor, cfg, trained = load_actor(weights)
    pts = torch.rand(3, 90, 6) + 0.1
    st = torch.randn(3, 8)
    assert torch.equal(actor.deterministic(pts, st), original.deterministic(pts, st))
    assert cfg == DclpConfig() and trained == {"note": "random init, test only"}


@pytest.mark.parametrize("robot", list_configs("robots"))
def test_finite_command_within_limits_for_every_shipped_robot(weights, robot):
    emb = load_embodiment(robot)
    planner = make_planner("dclp", weights=str(weights))
    rng = np.random.default_rng(1)
    v0, w0, dt = 0.2, -0.1, 0.1
    inp = PlannerInput(_scan(emb, rng), np.array([3.0, -1.0]), v0, w0, emb.body, emb.limits, dt)
    v, w = planner.command(inp)
    lim = emb.limits
    assert math.isfinite(v) and math.isfinite(w)
    assert abs(v) <= lim.v_max + 1e-9 and abs(w) <= lim.w_max + 1e-9
    assert abs(v - v0) <= lim.a_v_max * dt + 1e-9 and abs(w - w0) <= lim.a_w_max * dt + 1e-9


def test_narrow_field_of_view_scan_works(weights):
    emb = load_embodiment("jackal")
    planner = make_planner("dclp", weights=str(weights))
    grid = ScanGrid(75, math.radians(75.0), 0.05, 10.0)
    scan = Scan(grid, np.full(75, np.nan, np.float32))      # nothing seen (NaN = no return)
    v, w = planner.command(PlannerInput(scan, np.array([1.0, 0.0]), 0.0, 0.0, emb.body, emb.limits))
    assert math.isfinite(v) and math.isfinite(w)


def test_non_finite_goal_is_a_clear_error(weights):
    emb = load_embodiment("dmr1")
    planner = make_planner("dclp", weights=str(weights))
    inp = PlannerInput(_scan(emb, np.random.default_rng(0)), np.array([np.nan, 0.0]), 0.0, 0.0, emb.body, emb.limits)
    with pytest.raises(CerlpError, match="goal_base"):
        planner.command(inp)


def test_missing_weight_file_names_the_file(tmp_path):
    with pytest.raises(CerlpError, match="nope.pt: DCLP weight file not found"):
        make_planner("dclp", weights=str(tmp_path / "nope.pt"))


def test_weights_from_another_save_are_rejected(tmp_path, weights):
    other = save_policy(Actor(NetworkConfig(head="gaussian")), DclpConfig(), tmp_path / "o.pt")
    (tmp_path / "dclp.pt").write_bytes(other.read_bytes())
    (tmp_path / "dclp.json").write_text(weights.with_suffix(".json").read_text())
    with pytest.raises(CerlpError, match="does not match dclp.json"):
        load_actor(tmp_path / "dclp.pt")


def test_config_that_does_not_fit_the_weights_names_the_parameter(tmp_path):
    path = save_policy(Actor(NetworkConfig(hidden=64)), DclpConfig(network=NetworkConfig(hidden=64)), tmp_path / "p.pt")
    meta = json.loads(path.with_suffix(".json").read_text())
    meta["config"]["network"]["hidden"] = 128          # the JSON now claims another size
    path.with_suffix(".json").write_text(json.dumps(meta))
    with pytest.raises(CerlpError, match=r"p.pt: weights do not fit the network of p.json: .*trunk.0.weight"):
        load_actor(path)


def test_unknown_config_key_names_file_and_key(tmp_path, weights):
    meta = json.loads(weights.with_suffix(".json").read_text())
    meta["config"]["network"]["widht"] = 3
    bad = tmp_path / "dclp.pt"
    bad.write_bytes(weights.read_bytes())
    bad.with_suffix(".json").write_text(json.dumps(meta))
    with pytest.raises(CerlpError, match=r"dclp.json: key 'config.network.widht'"):
        load_actor(bad)


def test_importing_the_planning_package_does_not_import_torch():
    code = "import cerlp_vln.planning, cerlp_vln.planning.features, sys; print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


@pytest.mark.parametrize("robot", list_configs("robots"))
def test_shipped_policy_loads_by_default_and_commands_every_robot(robot):
    planner = make_planner("dclp")                  # no weights=: the shipped file
    assert planner.source == str(SHIPPED_WEIGHTS)
    emb = load_embodiment(robot)
    rng = np.random.default_rng(2)
    v0, w0, dt = 0.0, 0.0, 0.1
    inp = PlannerInput(_scan(emb, rng), np.array([4.0, 0.5]), v0, w0, emb.body, emb.limits, dt)
    v, w = planner.command(inp)
    lim = emb.limits
    assert math.isfinite(v) and math.isfinite(w)
    assert abs(v) <= min(lim.v_max, lim.a_v_max * dt) + 1e-9 and abs(w) <= min(lim.w_max, lim.a_w_max * dt) + 1e-9


def test_shipped_weights_record_how_they_were_trained():
    _, _, trained = load_actor(SHIPPED_WEIGHTS)
    assert trained["command_dagger"]["command"] and trained["updates"] > 0 and trained["env_steps"] > 0


def test_planner_set_weights_loads_other_weights(weights, tmp_path):
    from cerlp_vln.errors import ConfigError

    p = make_planner("dclp", overrides=[f"weights={weights}"])
    assert p.source == str(weights)
    shipped = make_planner("dclp")
    pts = torch.rand(2, 90, 6) + 0.1
    st = torch.randn(2, 8)
    assert not torch.equal(p.actor.deterministic(pts, st), shipped.actor.deterministic(pts, st))
    with pytest.raises(ConfigError, match="weights"):
        make_planner("dclp", overrides=[f"weights={tmp_path / 'none.pt'}"])
    with pytest.raises(ConfigError, match=r"weights=NAME\|PATH"):
        make_planner("dclp", overrides=["speed=3"])


@pytest.mark.parametrize("robot", list_configs("robots"))
def test_shipped_policy_drives_every_robot_100_seeded_steps_without_a_nan(robot):
    # Closed loop in the 2D simulator, the shipped weights on the robot's own body and limits:
    # every command finite and within the limits, for 100 periods (or until the episode ends).
    from cerlp_vln.evaluation.cross_embodiment import episodes_for, robot_with_lidar
    from cerlp_vln.geometry import se2_to_base
    from cerlp_vln.sim.world2d.world import BatchedWorld

    emb = robot_with_lidar(robot)
    (world, start, goal), = episodes_for(emb, 1, seed=21, difficulty=0.5)
    sim = BatchedWorld([world], 1, emb.lidar)
    res = sim.reset([0], 0, start[None], goal[None], emb.body, emb.limits)
    planner = make_planner("dclp")
    lim = emb.limits
    for step in range(100):
        inp = PlannerInput(Scan(sim.grid, res.ranges[0]), se2_to_base(res.pose[0], goal), float(res.velocity[0, 0]),
                           float(res.velocity[0, 1]), emb.body, lim, 0.1, pose_world=res.pose[0].copy())
        v, w = planner.command(inp)
        assert math.isfinite(v) and math.isfinite(w), step
        assert abs(v) <= lim.v_max + 1e-9 and abs(w) <= lim.w_max + 1e-9
        res = sim.step(np.array([v]), np.array([w]))
        assert np.all(np.isfinite(res.pose[0]))
        if res.collided[0] or res.dist_to_goal[0] < 0.3:
            break
    assert step >= 10 or res.dist_to_goal[0] < 0.3      # it drove, and did not crash at once


@pytest.mark.parametrize("history", [1, 3])
def test_the_traced_actor_of_a_tick_equals_the_eager_one_bit_for_bit(history):
    # DclpPlanner runs a frozen TorchScript trace of actor.deterministic at batch 1 (for speed);
    # it must give exactly the eager module's action, for any input of that shape.
    import pickle

    torch.manual_seed(history)
    net = NetworkConfig(history=history)
    planner = DclpPlanner(Actor(net).eval(), DclpConfig(network=net))
    rng = np.random.default_rng(history)
    for _ in range(50):
        pts = torch.from_numpy(rng.uniform(0.05, 10.0, (1, 90, 6 + history - 1)).astype(np.float32))
        st = torch.from_numpy(rng.normal(0.0, 1.0, (1, 8)).astype(np.float32))
        with torch.inference_mode():
            assert torch.equal(planner._deterministic(pts, st), planner.actor.deterministic(pts, st))
    assert pickle.loads(pickle.dumps(planner))._frozen == {}      # a copy traces anew
