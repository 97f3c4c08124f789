"""A numpy ring buffer of compact DCLP transitions, sampled into NamedTuple batches (SB3 style)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import NamedTuple

import numpy as np

from cerlp_vln.fileio import load_npz, npz_headers
from cerlp_vln.planning.features import point_features
from cerlp_vln.train.checkpoint import check_loaded_rows, check_rows, load_numpy_rng, restore
from cerlp_vln.train.config import replay_rows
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

    def __init__(self, capacity: int, n_sectors: int, seed: int = 0, history: int = 1):
        self.capacity = int(capacity)
        self.rows = replay_rows(n_sectors, history)
        for name, tail in self.rows.items():
            setattr(self, name, np.zeros((self.capacity, *tail), np.float32))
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
                 **{f: getattr(self, f)[:n] for f in self.rows})
        tmp.replace(path)

    def check_file(self, path: str | Path) -> None:
        """Refuse, from the array headers alone, a ``replay.npz`` that does not fit this buffer."""
        self._check_headers(npz_headers(path, "replay buffer"), f"replay buffer {path}")

    def _check_headers(self, headers: dict, where: str) -> None:
        check_rows(headers, self.rows, _SCALARS, self.capacity, where)

    def load(self, path: str | Path) -> None:
        """What ``save`` wrote, from an untrusted file (``train.checkpoint``): the array headers
        are checked before any data is read, the values before they are copied in."""
        where = f"replay buffer {path}"
        z = load_npz(path, "replay buffer", self._check_headers)
        n, pos = check_loaded_rows(z, self.rows, self.capacity, where)
        rng_state = restore(where, "rng", json.loads, str(z["rng"]))
        restore(where, "rng", load_numpy_rng(self.rng), rng_state)
        for f in self.rows:
            getattr(self, f)[:n] = z[f]
        self.pos, self.size = pos, n


_SCALARS = {"pos": "i", "size": "i", "rng": "U"}
