"""Soft Actor-Critic for the DCLP networks, read top to bottom (after cleanrl's sac_continuous_action.py).

One ``update()`` shows every loss: twin-Q soft Bellman targets from target critics (polyak),
the actor's ``alpha log pi - min Q``, and the temperature (fixed, or tuned to a target entropy).
Differences from DRL-DCLP (DCLP-FACTS sec. 3-4), on purpose: a' and log pi(a'|s') come from the
current actor (standard SAC, Haarnoja et al. 2018; the repo keeps a target actor), only the
critic has a target copy, and the actor is not recomputed inside the critic step.
``bf16=True`` runs the forward passes under CPU/GPU bfloat16 autocast where the device computes
bf16 natively (``train.precision``; float32 elsewhere); losses stay float32.
"""

from __future__ import annotations

import contextlib
import copy

import numpy as np
import torch
import torch.nn.functional as F

from cerlp_vln.planning.dclp.network import Actor, Critic
from cerlp_vln.planning.dclp.config import NetworkConfig
from cerlp_vln.train.config import SacConfig
from cerlp_vln.train.precision import use_bf16
from cerlp_vln.train.replay import ReplaySamples


def to_torch(b: ReplaySamples, device: torch.device) -> ReplaySamples:
    return ReplaySamples(*(torch.as_tensor(x, device=device) for x in b))


class Sac:
    """Actor, twin critics + target critics, optimisers, temperature; seeded and checkpointable."""

    def __init__(self, net: NetworkConfig, cfg: SacConfig, seed: int = 0, device: str = "cpu"):
        self.cfg = cfg
        self.device = torch.device(device)
        torch.manual_seed(seed)                          # initial weights
        self.actor = Actor(net).to(self.device)
        self.critic = Critic(net).to(self.device)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=cfg.actor_lr)
        self.critic_opt = torch.optim.Adam(self.critic.parameters(), lr=cfg.critic_lr)
        self.log_alpha = torch.tensor(float(np.log(cfg.alpha)), device=self.device, requires_grad=cfg.autotune_alpha)
        self.alpha_opt = torch.optim.Adam([self.log_alpha], lr=cfg.critic_lr) if cfg.autotune_alpha else None
        self.gen = torch.Generator(device=self.device).manual_seed(seed + 1)   # exploration noise
        self.n_updates = 0
        self.bf16 = use_bf16(cfg.bf16, str(self.device))   # emulated bf16 is 5x slower (train.precision)
        self.prior: Actor | None = None                     # set_prior: the warm start, frozen

    def set_prior(self, actor: Actor) -> None:
        """Start the actor from ``actor`` and keep a frozen copy for ``prior_weight``'s term."""
        self.actor.load_state_dict(actor.state_dict())
        self.prior = copy.deepcopy(self.actor).requires_grad_(False) if self.cfg.prior_weight > 0 else None

    def _autocast(self):
        if not self.bf16:
            return contextlib.nullcontext()
        return torch.autocast(device_type=self.device.type, dtype=torch.bfloat16)

    @torch.no_grad()
    def act(self, points: np.ndarray, state: np.ndarray, deterministic: bool = False) -> np.ndarray:
        """(n, 2) actions in (-1, 1) for a batch of observations (collection or evaluation)."""
        p = torch.as_tensor(points, device=self.device)
        s = torch.as_tensor(state, device=self.device)
        a = self.actor.deterministic(p, s) if deterministic else self.actor.sample(p, s, self.gen)[0]
        return a.float().cpu().numpy()

    def update(self, b: ReplaySamples, update_actor: bool = True) -> dict[str, float]:
        """One gradient step of critics, actor and temperature on batch ``b``; returns the losses.

        ``update_actor=False`` steps the critics only (warming them up under a pretrained actor,
        so that their first, random gradients do not undo the imitation warm start)."""
        b = to_torch(b, self.device)
        alpha = self.log_alpha.detach().exp()

        # Critic: soft Bellman target y = r + gamma (1 - term) (min Q'(s', a') - alpha log pi(a'|s')).
        with torch.no_grad(), self._autocast():
            next_a, next_logp = self.actor.sample(b.next_points, b.next_state, self.gen)
            q1_t, q2_t = self.critic_target(b.next_points, b.next_state, next_a)
            y = b.rewards + self.cfg.gamma * (1.0 - b.terminated) * (torch.min(q1_t, q2_t) - alpha * next_logp)
        with self._autocast():
            q1, q2 = self.critic(b.points, b.state, b.actions)
        qf1_loss, qf2_loss = F.mse_loss(q1, y), F.mse_loss(q2, y)
        self.critic_opt.zero_grad(set_to_none=True)
        (qf1_loss + qf2_loss).backward()
        self.critic_opt.step()

        # Actor: minimise alpha log pi(a|s) - min Q(s, a), a reparameterised; critics held fixed.
        self.critic.requires_grad_(False)
        with self._autocast():
            a, logp = self.actor.sample(b.points, b.state, self.gen)
            q1_pi, q2_pi = self.critic(b.points, b.state, a)
        q_pi = torch.min(q1_pi, q2_pi)
        actor_loss = (alpha * logp - q_pi).mean()
        if self.prior is not None:
            with torch.no_grad(), self._autocast():
                a_prior = self.prior.deterministic(b.points, b.state)
            with self._autocast():
                gap = (self.actor.deterministic(b.points, b.state) - a_prior).float().pow(2).sum(1).mean()
            actor_loss = actor_loss + self.cfg.prior_weight * q_pi.abs().mean().detach() * gap
        if self.cfg.actor_l2 > 0:
            actor_loss = actor_loss + self.cfg.actor_l2 * sum(p.pow(2).sum() for p in self.actor.parameters())
        self.actor_opt.zero_grad(set_to_none=True)
        if update_actor:
            actor_loss.backward()
            self.actor_opt.step()
        self.critic.requires_grad_(True)

        # Temperature: drive the entropy toward target_entropy (SAC v2; SB3 sac.py).
        alpha_loss = torch.zeros(())
        if self.alpha_opt is not None and update_actor:
            alpha_loss = -(self.log_alpha * (logp.detach() + self.cfg.target_entropy)).mean()
            self.alpha_opt.zero_grad(set_to_none=True)
            alpha_loss.backward()
            self.alpha_opt.step()

        # Target critics: theta' <- (1 - tau) theta' + tau theta.
        with torch.no_grad():
            tgt, src = list(self.critic_target.parameters()), list(self.critic.parameters())
            torch._foreach_lerp_(tgt, src, self.cfg.tau)
        self.n_updates += 1
        return {"losses/qf1_loss": qf1_loss.item(), "losses/qf2_loss": qf2_loss.item(),
                "losses/qf1_values": q1.mean().item(), "losses/actor_loss": actor_loss.item(),
                "losses/alpha": alpha.item(), "losses/alpha_loss": alpha_loss.item(),
                "losses/entropy": -logp.mean().item(),
                "losses/beta_actor": self.actor.encoder.beta.item()}

    def state_dict(self) -> dict:
        return {"actor": self.actor.state_dict(), "critic": self.critic.state_dict(),
                "critic_target": self.critic_target.state_dict(), "actor_opt": self.actor_opt.state_dict(),
                "critic_opt": self.critic_opt.state_dict(), "log_alpha": self.log_alpha.detach().clone(),
                "alpha_opt": self.alpha_opt.state_dict() if self.alpha_opt else None,
                "gen": self.gen.get_state(), "n_updates": self.n_updates,
                "prior": self.prior.state_dict() if self.prior is not None else None}

    def load_state_dict(self, s: dict) -> None:
        self.actor.load_state_dict(s["actor"])
        self.critic.load_state_dict(s["critic"])
        self.critic_target.load_state_dict(s["critic_target"])
        self.actor_opt.load_state_dict(s["actor_opt"])
        self.critic_opt.load_state_dict(s["critic_opt"])
        with torch.no_grad():
            self.log_alpha.copy_(s["log_alpha"])
        if self.alpha_opt is not None and s["alpha_opt"] is not None:
            self.alpha_opt.load_state_dict(s["alpha_opt"])
        self.gen.set_state(s["gen"])
        self.n_updates = int(s["n_updates"])
        if s.get("prior") is not None and self.cfg.prior_weight > 0:
            self.prior = copy.deepcopy(self.actor).requires_grad_(False)
            self.prior.load_state_dict(s["prior"])
