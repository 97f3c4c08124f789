"""Training configs (``configs/train/*.yaml``): the imitation, SAC and loop settings and the data
sets' row layouts, apart from the torch code that uses them, so a config is read and checked,
and refused in one line, before torch is imported (seconds)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

from cerlp_vln.config import apply_overrides, from_dict, load_config, non_negative, positive
from cerlp_vln.errors import ConfigError
from cerlp_vln.planning.dclp.config import NetworkConfig
from cerlp_vln.planning.features import STATE_DIM, FeatureConfig
from cerlp_vln.train.camera_scan import SensorMix
from cerlp_vln.train.curriculum import CurriculumConfig, check_curriculum

# Seeds are offset and multiplied on their way to the worlds (``seed * 100_003``, int64 in the
# kernels) and to torch's generators (< 2^64): bounded to numpy's classic 32-bit seeds.
SEED_MAX = 2**32 - 1
PROBABILITY = {"min": 0.0, "max": 1.0}


@dataclass(frozen=True)
class WorldMix:
    """Weights of the world kinds of training episodes (``SimVecEnv``); the defaults are the
    shipped policy's mix (no rooms)."""

    barn_like: float = field(default=0.45, metadata={"min": 0.0})
    clutter: float = field(default=0.35, metadata={"min": 0.0})
    corridor: float = field(default=0.1, metadata={"min": 0.0})
    gaps: float = field(default=0.1, metadata={"min": 0.0})
    rooms: float = field(default=0.0, metadata={"min": 0.0})     # furnished rooms (sim.rooms), seeds >= 10000
    apartments: float = field(default=0.0, metadata={"min": 0.0})  # 2-4 rooms and doorways (sim.apartments), same seeds

    def weights(self) -> dict[str, float]:
        return {k: v for k, v in dataclasses.asdict(self).items() if v > 0}


@dataclass(frozen=True)
class ImitationConfig:
    # Upper bounds: far above any run of ours, low enough that a typo cannot ask for the machine.
    n_envs: int = field(default=32, metadata={"min": 1, "max": 4096})
    n_worlds: int = field(default=48, metadata={"min": 1, "max": 100_000})
    steps_per_iter: int = field(default=8192, metadata={"min": 1, "max": 10_000_000})  # env steps per iteration
    updates_per_iter: int = field(default=600, metadata={"min": 1, "max": 1_000_000})  # BC steps per iteration
    batch_size: int = field(default=256, metadata={"min": 1, "max": 65_536})
    lr: float = field(default=1e-3, metadata=positive(max=1.0))
    lr_final: float = field(default=1e-4, metadata=non_negative(max=1.0))   # cosine over max_iters
    max_iters: int = field(default=200, metadata={"min": 1, "max": 1_000_000})
    # DAgger's mixing rate (Ross et al.'s beta): the probability that an episode is the expert's
    expert_prob0: float = field(default=1.0, metadata=PROBABILITY)       # first iteration: expert only (BC)
    expert_prob_decay: float = field(default=0.7, metadata=PROBABILITY)  # expert_prob_i = prob0 * decay^i ...
    expert_prob_min: float = field(default=0.1, metadata=PROBABILITY)    # ... never below (expert states stay)
    student_noise: float = field(default=0.1, metadata=non_negative())   # std of the student's action noise
    capacity: int = field(default=400_000, metadata={"min": 1, "max": 4_000_000})
    max_iters_per_stage: int = field(default=8, metadata={"min": 1})
    eval_every: int = field(default=5, metadata={"min": 1})
    eval_episodes: int = field(default=64, metadata={"min": 1, "max": 4096})
    eval_seed: int = field(default=7_000_000, metadata={"min": 0, "max": SEED_MAX})  # never a training seed
    eval_max_steps: int | None = field(default=None, metadata={"min": 1})  # cap (tests); None: the env's limits
    margin_m: float = field(default=0.03, metadata=non_negative())  # the expert's clearance margin (m)
    bf16: bool = True                 # bf16 autocast of the forward pass where native (train.precision)
    # The expert (train.expert): "xy" point field + full-horizon arcs is the shipped policy's teacher;
    # "pose" field + shorter holds is the one that fixes its timeouts (benchmarks/eval_expert.py).
    # "dwa": no privileged map, DWA + A* on the scans the student is given (train.dwa_teacher).
    expert_field: str = field(default="xy", metadata={"choices": ("xy", "pose", "dwa")})
    expert_holds: tuple[int, ...] = ()
    worlds: WorldMix = WorldMix()
    sensors: SensorMix = SensorMix()
    # "path": goals are lookahead points on the true shortest path; "mixed": half the episodes each;
    # "scan_path": on the A* path of the scans seen so far, as planner dclp-path is given at run time
    goal_mode: str = field(default="final", metadata={"choices": ("final", "path", "mixed", "scan_path")})
    lookahead_m: tuple[float, float] = (1.0, 3.0)


@dataclass(frozen=True)
class SacConfig:
    """SAC hyperparameters (defaults: cleanrl's, except where noted)."""

    gamma: float = field(default=0.99, metadata={"min": 0.0, "max": 1.0})
    tau: float = field(default=0.005, metadata=positive(max=1.0))         # polyak (DRL-DCLP 0.005)
    actor_lr: float = field(default=3e-4, metadata=positive())             # DRL-DCLP: 1e-4
    critic_lr: float = field(default=3e-4, metadata=positive())            # DRL-DCLP: 1e-4
    batch_size: int = field(default=256, metadata={"min": 1, "max": 65_536})  # DRL-DCLP: 100
    alpha: float = field(default=0.01, metadata=positive())                # initial / fixed (DRL-DCLP 0.01, fixed)
    autotune_alpha: bool = True
    target_entropy: float = -2.0                                            # -dim(A)
    actor_l2: float = field(default=0.0, metadata={"min": 0.0})              # DRL-DCLP: 0.001 * sum theta^2
    # Fine-tuning (--init-actor): the actor loss adds prior_weight * mean|Q| * |pi(s) - pi_0(s)|^2,
    # pi_0 the frozen warm-start actor (deterministic actions): TD3+BC's term (Fujimoto & Gu 2021,
    # lambda = 2.5 / mean|Q|, i.e. prior_weight 0.4), which keeps SAC near what imitation taught.
    prior_weight: float = field(default=0.0, metadata={"min": 0.0})
    bf16: bool = False                                                      # bf16 autocast of forward passes, where native


@dataclass(frozen=True)
class LoopConfig:
    """Collection schedule (counts are environment steps summed over all environments)."""

    total_env_steps: int = field(default=1_000_000, metadata={"min": 1})
    warmup_env_steps: int = field(default=10_000, metadata={"min": 0})   # uniform random actions, no updates
    updates_per_step: float = field(default=0.25, metadata={"min": 0.0})  # gradient updates per transition
    replay_capacity: int = field(default=1_000_000, metadata={"min": 1, "max": 4_000_000})
    log_every_env_steps: int = field(default=2_000, metadata={"min": 1})
    checkpoint_every_env_steps: int = field(default=50_000, metadata={"min": 1})
    episode_window: int = field(default=100, metadata={"min": 1})       # for the logged means
    save_replay: bool = True                                           # with each checkpoint (resume keeps data)
    critic_warmup_updates: int = field(default=0, metadata={"min": 0})   # critic-only updates (after --init-actor)
    proximity_penalty: float = field(default=0.0, metadata={"min": 0.0})  # grazing cost per step (0: the paper's reward)
    proximity_margin_m: float = field(default=0.1, metadata={"min": 0.0})  # ... while closer than this
    device: str = "cpu"
    torch_threads: int = field(default=2, metadata={"min": 1, "max": 256})


@dataclass(frozen=True)
class TrainConfig:
    """``configs/train/dclp.yaml``: everything a run needs, stored beside its outputs."""

    seed: int = field(default=0, metadata={"min": 0, "max": SEED_MAX})
    features: FeatureConfig = FeatureConfig()
    network: NetworkConfig = NetworkConfig()
    sac: SacConfig = SacConfig()
    loop: LoopConfig = LoopConfig()
    curriculum: CurriculumConfig = CurriculumConfig(stages=())
    allow_reverse: bool = True
    imitation: ImitationConfig = ImitationConfig()


def load_train_config(path: str | Path, overrides: list[str] | None = None) -> TrainConfig:
    """Load and check a training config, with optional ``key.sub=value`` overrides."""
    data = load_config("train", path)
    if overrides:
        data = apply_overrides(data, overrides)
    cfg = from_dict(TrainConfig, data, str(path))
    check_curriculum(cfg.curriculum, str(path))
    check_buffer_sizes(cfg, str(path))
    return cfg


MAX_BUFFER_BYTES = 4 * 2**30     # per buffer; the defaults take 0.17 (DAgger) and 0.8 GiB (SAC replay)


def check_buffer_sizes(cfg: TrainConfig, source: str) -> None:
    """Each data set is allocated whole when a run starts: refuse, from the config alone, one that
    would not fit (its capacity times the size of a row, which the sectors and history set)."""
    n_sectors, history = cfg.features.n_sectors, cfg.network.history
    for key, capacity, rows in (("imitation.capacity", cfg.imitation.capacity, dataset_rows(n_sectors, history)),
                                ("loop.replay_capacity", cfg.loop.replay_capacity, replay_rows(n_sectors, history))):
        nbytes = capacity * sum(4 * math.prod(tail) for tail in rows.values())      # float32
        if nbytes > MAX_BUFFER_BYTES:
            raise ConfigError(source, key, f"{capacity} rows of {n_sectors} sectors x {history} scans take "
                                           f"{nbytes / 2**30:.1f} GiB, more than the {MAX_BUFFER_BYTES // 2**30} "
                                           "GiB a buffer may take")


def dataset_rows(n_sectors: int, history: int = 1) -> dict[str, tuple[int, ...]]:
    """The arrays of a ``Dataset`` and the shape of one row of each."""
    scan = (n_sectors,) if history == 1 else (history, n_sectors)
    return {"ranges": scan, "body": (3,), "state": (8,), "action": (2,)}




def replay_rows(n_sectors: int, history: int = 1) -> dict[str, tuple[int, ...]]:
    """The per-transition arrays of the buffer and the shape of one row of each; the body is
    stored once (it is fixed within an episode)."""
    scan = (n_sectors,) if history == 1 else (history, n_sectors)   # a scan history: (H, n), newest first
    return {"ranges": scan, "body": (3,), "state": (STATE_DIM,), "actions": (2,), "rewards": (),
            "next_ranges": scan, "next_state": (STATE_DIM,), "terminated": ()}
