"""A numpy ring buffer of compact DCLP transitions, sampled into NamedTuple batches (SB3 style)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import NamedTuple

import numpy as np

from cerlp_vln.planning.features import STATE_DIM, point_features
from cerlp_vln.train.env import Obs


class ReplaySamples(NamedTuple):
    """A batch ready for the networks (float32 numpy)."""

    points: np.ndarray        # (B, n_sectors, 6)
    state: np.ndarray         # (B, 8)
    actions: np.ndarray       # (B, 2) in [-1, 1]
    rewards: np.ndarray       # (B,)
    next_points: np.ndarray   # (B, n_sectors, 6)
    next_state: np.ndarray    # (B, 8)
    terminated: np.ndarray    # (B,) 1.0 where the episode ended by goal or collision


class ReplayBuffer:
    """Fixed-capacity FIFO of transitions; the body is stored once (it is fixed within an episode)."""

    _FIELDS = ("ranges", "body", "state", "actions", "rewards", "next_ranges", "next_state", "terminated")

    def __init__(self, capacity: int, n_sectors: int, seed: int = 0, history: int = 1):
        self.capacity = int(capacity)
        c = self.capacity
        scan = (n_sectors,) if history == 1 else (history, n_sectors)   # a scan history: (H, n), newest first
        self.ranges = np.zeros((c, *scan), np.float32)
        self.body = np.zeros((c, 3), np.float32)
        self.state = np.zeros((c, STATE_DIM), np.float32)
        self.actions = np.zeros((c, 2), np.float32)
        self.rewards = np.zeros(c, np.float32)
        self.next_ranges = np.zeros((c, *scan), np.float32)
        self.next_state = np.zeros((c, STATE_DIM), np.float32)
        self.terminated = np.zeros(c, np.float32)
        self.pos = 0
        self.size = 0
        self.rng = np.random.default_rng(seed)

    def __len__(self) -> int:
        return self.size

    def add(self, obs: Obs, actions: np.ndarray, rewards: np.ndarray, next_obs: Obs, terminated: np.ndarray) -> None:
        """Store a batch of n transitions (one per environment)."""
        n = len(rewards)
        idx = (self.pos + np.arange(n)) % self.capacity
        self.ranges[idx], self.body[idx], self.state[idx] = obs.ranges, obs.body, obs.state
        self.actions[idx], self.rewards[idx], self.terminated[idx] = actions, rewards, terminated
        self.next_ranges[idx], self.next_state[idx] = next_obs.ranges, next_obs.state
        self.pos = int((self.pos + n) % self.capacity)
        self.size = int(min(self.size + n, self.capacity))

    def sample(self, batch_size: int) -> ReplaySamples:
        """Uniform sample with replacement (DRL-DCLP biases toward recent data; we do not, yet)."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        i = self.rng.integers(0, self.size, batch_size)
        body = self.body[i]
        return ReplaySamples(point_features(self.ranges[i], body), self.state[i], self.actions[i], self.rewards[i],
                             point_features(self.next_ranges[i], body), self.next_state[i], self.terminated[i])

    def save(self, path: str | Path) -> None:
        """The filled part, the write position and the sampler's RNG state (.npz, written via a temp file)."""
        path = Path(path)
        tmp = path.with_name(f".{path.stem}.tmp.npz")
        n = self.size
        np.savez(tmp, pos=self.pos, size=n, rng=np.array(json.dumps(self.rng.bit_generator.state)),
                 **{f: getattr(self, f)[:n] for f in self._FIELDS})
        tmp.replace(path)

    def load(self, path: str | Path) -> None:
        with np.load(path) as z:
            n = int(z["size"])
            if n > self.capacity:
                raise ValueError(f"{path}: holds {n} transitions, capacity is {self.capacity}")
            for f in self._FIELDS:
                getattr(self, f)[:n] = z[f]
            self.pos, self.size = int(z["pos"]) % self.capacity, n
            self.rng.bit_generator.state = json.loads(str(z["rng"]))
