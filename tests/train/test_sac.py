"""SAC: a short run of real updates changes every network and stays finite; seeded determinism."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from cerlp_vln.planning.dclp.config import NetworkConfig  # noqa: E402
from cerlp_vln.train.replay import ReplayBuffer  # noqa: E402
from cerlp_vln.train.sac import Sac  # noqa: E402
from cerlp_vln.train.config import SacConfig  # noqa: E402

SMALL = NetworkConfig(point_widths=(16, 32), hidden=32, n_hidden=2)


def _filled_buffer(env_cls, stage, steps=100):
    env = env_cls(n_envs=4)
    env.set_stage(stage)
    obs = env.reset(0)
    buf = ReplayBuffer(1000, 90, seed=0)
    rng = np.random.default_rng(0)
    for _ in range(steps):
        a = rng.uniform(-1, 1, (4, 2)).astype(np.float32)
        res = env.step(a)
        buf.add(obs, a, res.reward, res.final_obs, res.terminated)
        obs = res.obs
    return buf


@pytest.mark.parametrize("bf16, n_updates", [pytest.param(False, 300, marks=pytest.mark.slow), (True, 100)])
def test_a_few_hundred_updates_change_the_networks(free_space_env, tiny_curriculum, bf16, n_updates):
    torch.set_num_threads(1)
    buf = _filled_buffer(free_space_env, tiny_curriculum.stages[0])
    agent = Sac(SMALL, SacConfig(batch_size=32, bf16=bf16), seed=0)
    before = {name: {k: v.clone() for k, v in m.state_dict().items()}
              for name, m in (("actor", agent.actor), ("critic", agent.critic), ("target", agent.critic_target))}
    alpha0 = agent.log_alpha.item()
    for _ in range(n_updates):
        m = agent.update(buf.sample(32))
    assert all(np.isfinite(v) for v in m.values()), m
    for name, mod in (("actor", agent.actor), ("critic", agent.critic), ("target", agent.critic_target)):
        changed = [k for k, v in mod.state_dict().items() if not torch.equal(v, before[name][k])]
        assert len(changed) == len(before[name]), f"{name}: unchanged {set(before[name]) - set(changed)}"
    assert agent.log_alpha.item() != alpha0 and agent.n_updates == n_updates
    # trainable beta moved off its initial 0 (it gets gradients through 1/(d - beta))
    assert agent.actor.encoder.beta.item() != 0.0


def test_same_seed_same_actions_and_updates(free_space_env, tiny_curriculum):
    torch.set_num_threads(1)
    buf_a = _filled_buffer(free_space_env, tiny_curriculum.stages[0], 30)
    buf_b = _filled_buffer(free_space_env, tiny_curriculum.stages[0], 30)
    runs = []
    for buf in (buf_a, buf_b):
        agent = Sac(SMALL, SacConfig(batch_size=16), seed=7)
        for _ in range(20):
            agent.update(buf.sample(16))
        b = buf.sample(8)
        runs.append((agent.act(b.points, b.state), agent.act(b.points, b.state, deterministic=True)))
    assert np.array_equal(runs[0][0], runs[1][0]) and np.array_equal(runs[0][1], runs[1][1])
    other = Sac(SMALL, SacConfig(batch_size=16), seed=8)
    b = buf_a.sample(8)
    assert not np.array_equal(other.act(b.points, b.state, deterministic=True), runs[0][1])


def test_checkpoint_state_round_trip(free_space_env, tiny_curriculum):
    buf = _filled_buffer(free_space_env, tiny_curriculum.stages[0], 20)
    a = Sac(SMALL, SacConfig(batch_size=16), seed=1)
    for _ in range(5):
        a.update(buf.sample(16))
    b = Sac(SMALL, SacConfig(batch_size=16), seed=2)
    b.load_state_dict(a.state_dict())
    for net in ("actor", "critic", "critic_target"):
        sa, sb = getattr(a, net).state_dict(), getattr(b, net).state_dict()
        assert all(torch.equal(sa[k], sb[k]) for k in sa), net
    for opt in ("actor_opt", "critic_opt", "alpha_opt"):
        sa, sb = getattr(a, opt).state_dict()["state"], getattr(b, opt).state_dict()["state"]
        assert all(torch.equal(sa[i][k], sb[i][k]) for i in sa for k in sa[i]), opt
    assert b.n_updates == 5 and torch.equal(a.gen.get_state(), b.gen.get_state())
    # same state and noise -> the same critic losses on the same batch (computed before any step;
    # after a step, MKL kernels may differ in the last bits between two tensors at different addresses)
    batch = buf.sample(16)
    assert a.update(batch)["losses/qf1_loss"] == b.update(batch)["losses/qf1_loss"]


def test_the_prior_term_keeps_a_fine_tuned_actor_near_its_warm_start(free_space_env, tiny_curriculum):
    # The same updates from the same warm start, with and without prior_weight: the actor's
    # deterministic actions drift from the warm start's less with it; the prior itself stays frozen
    # and survives a checkpoint.
    torch.set_num_threads(1)
    buf = _filled_buffer(free_space_env, tiny_curriculum.stages[0])
    torch.manual_seed(3)
    from cerlp_vln.planning.dclp.network import Actor

    warm = Actor(SMALL)
    probe = buf.sample(256)
    p, s = torch.as_tensor(probe.points), torch.as_tensor(probe.state)
    with torch.no_grad():
        a0 = warm.deterministic(p, s)
    drift = {}
    for w in (0.0, 5.0):
        agent = Sac(SMALL, SacConfig(batch_size=32, prior_weight=w, actor_lr=1e-3), seed=0)
        agent.set_prior(warm)
        assert (agent.prior is None) == (w == 0.0)
        for _ in range(150):
            agent.update(buf.sample(32))
        with torch.no_grad():
            drift[w] = float((agent.actor.deterministic(p, s) - a0).pow(2).sum(1).mean())
        if w:
            assert all(torch.equal(a, b) for a, b in zip(agent.prior.state_dict().values(), warm.state_dict().values()))
            again = Sac(SMALL, SacConfig(batch_size=32, prior_weight=w), seed=1)
            again.load_state_dict(agent.state_dict())
            assert all(torch.equal(a, b) for a, b in zip(again.prior.state_dict().values(), warm.state_dict().values()))
    assert drift[5.0] < 0.5 * drift[0.0], drift
