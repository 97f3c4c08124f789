"""The trainer end to end on the free-space point robot: outputs, loadable policy, resume, determinism."""

import csv
import dataclasses
import math

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from cerlp_vln.embodiment import load_embodiment  # noqa: E402
from cerlp_vln.errors import ConfigError  # noqa: E402
from cerlp_vln.planning import PlannerInput, make_planner  # noqa: E402
from cerlp_vln.planning.dclp.config import NetworkConfig  # noqa: E402
from cerlp_vln.scan import ScanGrid  # noqa: E402
from cerlp_vln.train.config import SacConfig  # noqa: E402
from cerlp_vln.train.trainer import train  # noqa: E402
from cerlp_vln.train.config import LoopConfig, TrainConfig  # noqa: E402


def _cfg(curriculum, total=400):
    return TrainConfig(seed=3, network=NetworkConfig(point_widths=(16, 32), hidden=32, n_hidden=2),
                       sac=SacConfig(batch_size=32),
                       loop=LoopConfig(total_env_steps=total, warmup_env_steps=80, updates_per_step=0.25,
                                       replay_capacity=2000, log_every_env_steps=40, checkpoint_every_env_steps=200,
                                       episode_window=20, torch_threads=1),
                       curriculum=curriculum)


def test_short_run_writes_curves_checkpoint_and_a_loadable_policy(tmp_path, free_space_env, tiny_curriculum):
    out = tmp_path / "run"
    summary = train(_cfg(tiny_curriculum), free_space_env(n_envs=4), out, progress=False)
    # (400 - 80) env steps after warm-up at 0.25 updates per step -> 80 updates
    assert summary["updates"] == 80 and summary["env_steps"] == 400
    rows = list(csv.DictReader((out / "metrics.csv").open()))
    assert [int(r["env_step"]) for r in rows] == list(range(40, 401, 40))
    assert math.isfinite(float(rows[-1]["losses/qf1_loss"])) and rows[-1]["charts/episodes"] != ""
    for f in ("checkpoint.pt", "replay.npz", "policy.pt", "policy.json", "config.json"):
        assert (out / f).is_file(), f
    planner = make_planner("dclp", weights=str(out / "policy.pt"))
    emb = load_embodiment("dmr3")
    scan = ScanGrid(360, 2 * math.pi, 0.05, 10.0).empty()
    v, w = planner.command(PlannerInput(scan, np.array([2.0, 0.5]), 0.0, 0.0, emb.body, emb.limits))
    assert math.isfinite(v) and math.isfinite(w)


def test_resume_continues_counters_and_does_not_repeat_rows(tmp_path, free_space_env, tiny_curriculum):
    out = tmp_path / "run"
    train(_cfg(tiny_curriculum, total=200), free_space_env(n_envs=4), out, progress=False)
    ck = torch.load(out / "checkpoint.pt", weights_only=False)
    assert ck["env_steps"] == 200 and ck["agent"]["n_updates"] == 30      # (200 - 80) * 0.25
    summary = train(_cfg(tiny_curriculum, total=400), free_space_env(n_envs=4), out, resume=True, progress=False)
    assert summary["updates"] == 80 and summary["env_steps"] == 400
    steps = [int(r["env_step"]) for r in csv.DictReader((out / "metrics.csv").open())]
    assert steps == list(range(40, 401, 40))
    ck = torch.load(out / "checkpoint.pt", weights_only=False)
    assert ck["agent"]["actor_opt"]["state"][0]["step"].item() == 80     # Adam moments carried over


def test_resume_without_checkpoint_is_a_clear_error(tmp_path, free_space_env, tiny_curriculum):
    with pytest.raises(ConfigError, match="checkpoint.pt"):
        train(_cfg(tiny_curriculum), free_space_env(), tmp_path, resume=True, progress=False)


def test_seeded_runs_are_identical(tmp_path, free_space_env, tiny_curriculum):
    cfg = dataclasses.replace(_cfg(tiny_curriculum, total=160), loop=dataclasses.replace(
        _cfg(tiny_curriculum).loop, total_env_steps=160, checkpoint_every_env_steps=1000))
    for name in ("a", "b"):
        train(cfg, free_space_env(n_envs=4), tmp_path / name, progress=False)
    a = torch.load(tmp_path / "a" / "policy.pt", weights_only=True)
    b = torch.load(tmp_path / "b" / "policy.pt", weights_only=True)
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_sac_fine_tune_from_a_dagger_actor_with_the_grazing_cost_changes_the_actor(tmp_path):
    """SAC from a saved (DAgger-style) actor in the real 2D simulator, with the proximity penalty:
    the critic warms up first, then the actor moves away from its starting weights."""
    import torch

    from cerlp_vln.planning.dclp.network import Actor
    from cerlp_vln.planning.dclp.policy import DclpConfig, load_actor, save_policy
    from cerlp_vln.train.curriculum import CurriculumConfig, load_curriculum
    from cerlp_vln.train.sim_env import SimVecEnv

    net = NetworkConfig(point_widths=(16, 32), hidden=32, n_hidden=2)
    torch.manual_seed(0)
    init = save_policy(Actor(net), DclpConfig(network=net), tmp_path / "dagger" / "policy.pt", {"phase": "dagger"})
    stage = load_curriculum().stages[0]
    cfg = TrainConfig(seed=1, network=net, sac=SacConfig(batch_size=32),
                      loop=LoopConfig(total_env_steps=240, warmup_env_steps=0, updates_per_step=0.25,
                                      replay_capacity=2000, log_every_env_steps=80, checkpoint_every_env_steps=240,
                                      episode_window=20, torch_threads=1, critic_warmup_updates=20,
                                      proximity_penalty=1.0, proximity_margin_m=0.3),
                      curriculum=CurriculumConfig(stages=(stage,), window_episodes=20))
    env = SimVecEnv(4, seed=1, n_worlds=2, proximity_penalty=1.0, proximity_margin_m=0.3)
    summary = train(cfg, env, tmp_path / "sac", progress=False, init_actor=str(init))
    assert summary["updates"] > cfg.loop.critic_warmup_updates     # the actor was updated too
    before, _, _ = load_actor(init)
    after, _, _ = load_actor(tmp_path / "sac" / "policy.pt")
    moved = [not torch.equal(a, b) for a, b in zip(before.state_dict().values(), after.state_dict().values())]
    assert any(moved)


def test_footprint_clearance_by_hand():
    from cerlp_vln.train.sim_env import footprint_clearance

    # Returns at 1.0 m ahead and 0.5 m to the left of a 0.4 x 0.4 body centred on the drive centre:
    # 1.0 - 0.2 = 0.8 ahead, 0.5 - 0.2 = 0.3 to the left -> 0.3.
    c = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    d = footprint_clearance(np.array([[1.0, 0.5]]), c[0], c[1], np.array([[0.2, 0.2, 0.4]]))
    assert np.allclose(d, [0.3])
