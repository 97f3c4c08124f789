"""The ``dclp`` LocalPlanner: a trained DCLP actor, loaded from a weight file and its JSON config.

Weights are saved SB3-style as two files side by side: ``NAME.pt`` (the actor's state_dict,
float32) and ``NAME.json`` (format version, the feature and network configs, the SHA-256 of
the ``.pt``, and how it was trained). ``make_dclp()`` loads the shipped
``cerlp_vln/planning/dclp/weights/dclp.pt`` by default; a missing file, a checksum that does
not match, or a state_dict that does not fit the config is a ``CerlpError`` naming the file.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from cerlp_vln.config import from_dict
from cerlp_vln.errors import CerlpError, ConfigError
from cerlp_vln.fileio import atomic_write_json
from cerlp_vln.planning.base import LocalPlanner, PlannerInput
from cerlp_vln.planning.command import limit_command, scale_action
from cerlp_vln.planning.dclp.network import Actor, NetworkConfig
from cerlp_vln.planning.features import FeatureConfig, limits_vector, observe

WEIGHTS_FORMAT = 1
SHIPPED_WEIGHTS = Path(__file__).resolve().parent / "weights" / "dclp.pt"


@dataclass(frozen=True)
class DclpConfig:
    """Everything needed to rebuild a policy from its weights."""

    features: FeatureConfig = FeatureConfig()
    network: NetworkConfig = NetworkConfig()
    allow_reverse: bool = True      # DRL-DCLP lets v go down to -v_max (DCLP-FACTS sec. 2)


@dataclass(frozen=True)
class _WeightsMeta:
    format: int
    config: DclpConfig
    sha256: str
    trained: dict = field(default_factory=dict)   # command, training config, steps, seed, ...


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def config_path(weights: Path) -> Path:
    return weights.with_suffix(".json")


def save_policy(actor: Actor, cfg: DclpConfig, path: str | Path, trained: dict[str, Any] | None = None) -> Path:
    """Write ``path`` (.pt, actor state_dict) and its ``.json`` beside it; returns the .pt path."""
    path = Path(path).with_suffix(".pt")
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().float().cpu().clone() for k, v in actor.state_dict().items()}
    tmp = path.with_name(f".{path.name}.tmp")
    torch.save(state, tmp)
    tmp.replace(path)
    meta = {"format": WEIGHTS_FORMAT, "config": dataclasses.asdict(cfg), "sha256": _sha256(path),
            "trained": trained or {}}
    atomic_write_json(config_path(path), meta)
    return path


def load_actor(path: str | Path) -> tuple[Actor, DclpConfig, dict]:
    """Load an actor saved by ``save_policy``; every mismatch is a CerlpError naming the file."""
    path = Path(path)
    cfg_file = config_path(path)
    if not path.is_file():
        raise CerlpError(f"{path}: DCLP weight file not found")
    if not cfg_file.is_file():
        raise CerlpError(f"{cfg_file}: config of the DCLP weights {path.name} not found (they are saved together)")
    try:
        raw = json.loads(cfg_file.read_text())
    except json.JSONDecodeError as exc:
        raise ConfigError(str(cfg_file), None, f"not valid JSON: {exc}") from None
    meta = from_dict(_WeightsMeta, raw, str(cfg_file))
    if meta.format != WEIGHTS_FORMAT:
        raise ConfigError(str(cfg_file), "format", f"weights format {meta.format}, this version reads {WEIGHTS_FORMAT}")
    digest = _sha256(path)
    if digest != meta.sha256:
        raise CerlpError(f"{path}: SHA-256 {digest[:12]}... does not match {cfg_file.name} ({meta.sha256[:12]}...): "
                         "the weights and their config are from different saves")
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 (torch raises many types for a corrupt file)
        raise CerlpError(f"{path}: cannot read DCLP weights: {exc}") from None
    actor = Actor(meta.config.network)
    expected = {k: tuple(v.shape) for k, v in actor.state_dict().items()}
    got = {k: tuple(v.shape) for k, v in state.items()} if isinstance(state, dict) else {}
    if expected != got:
        missing = sorted(set(expected) - set(got))
        extra = sorted(set(got) - set(expected))
        shapes = sorted(k for k in set(expected) & set(got) if expected[k] != got[k])
        detail = "; ".join(s for s in (f"missing {missing[:3]}" if missing else "",
                                       f"unexpected {extra[:3]}" if extra else "",
                                       ", ".join(f"{k} is {got[k]}, config needs {expected[k]}" for k in shapes[:3]))
                           if s)
        raise CerlpError(f"{path}: weights do not fit the network of {cfg_file.name}: {detail}")
    if not all(torch.isfinite(v).all() for v in state.values()):
        raise CerlpError(f"{path}: weights contain NaN or inf")
    actor.load_state_dict(state)
    actor.eval()
    return actor, meta.config, meta.trained


class DclpPlanner(LocalPlanner):
    """Deterministic DCLP actor: scan + goal + velocity + body + limits -> (v, w) within the limits."""

    name = "dclp"

    def __init__(self, actor: Actor, cfg: DclpConfig, source: str = "?"):
        self.actor = actor
        self.cfg = cfg
        self.source = source

    def action(self, inp: PlannerInput) -> np.ndarray:
        """(2,) the network's deterministic action in (-1, 1), before scaling and clipping."""
        goal = np.asarray(inp.goal_base, dtype=float)
        if goal.shape != (2,) or not np.all(np.isfinite(goal)) or not (math.isfinite(inp.v_mps)
                                                                         and math.isfinite(inp.w_radps)):
            raise CerlpError(f"dclp: goal_base must be 2 finite numbers and v, w finite; got goal {goal}, "
                             f"v {inp.v_mps}, w {inp.w_radps}")
        points, state = observe(inp.scan, goal, inp.v_mps, inp.w_radps, inp.body, inp.limits, self.cfg.features)
        with torch.inference_mode():
            a = self.actor.deterministic(torch.from_numpy(points)[None], torch.from_numpy(state)[None])
        return a[0].numpy().astype(np.float64)

    def command(self, inp: PlannerInput) -> tuple[float, float]:
        lim = limits_vector(inp.limits)
        desired = scale_action(self.action(inp), lim, self.cfg.allow_reverse)
        v, w = limit_command(desired, np.array([inp.v_mps, inp.w_radps]), lim, inp.dt_s, self.cfg.allow_reverse)
        return float(v), float(w)


def make_dclp(weights: str | Path | None = None, torch_threads: int | None = 1) -> DclpPlanner:
    """The ``dclp`` planner from ``weights`` (default: the shipped file).

    Args:
        torch_threads: if given, ``torch.set_num_threads`` (process-wide; None leaves it). Default 1:
            the fastest at batch 1, and on this shared 2-core machine two threads per evaluator
            worker made a batch-1 pass ~10x slower (measured during training).
    """
    path = Path(weights) if weights is not None else SHIPPED_WEIGHTS
    if torch_threads is not None:
        torch.set_num_threads(torch_threads)
    actor, cfg, _ = load_actor(path)
    return DclpPlanner(actor, cfg, str(path))


__all__ = ["DclpConfig", "DclpPlanner", "load_actor", "make_dclp", "save_policy"]
