"""``cerlp-vln train``: train the DCLP policy in the batched 2D simulator (procedural worlds only).

Phases: ``dagger``, the default (behaviour cloning of a privileged expert with DAgger,
``train.imitation``; the shipped policy is imitation-trained this way) and ``sac`` (the paper's
method, the SAC trainer ``train.trainer``, optionally warm-started from a DAgger policy with
``--init-actor``; implemented, not used for the shipped weights). Outputs go to ``--out``; ``--resume``
continues a run from its checkpoint there; ``--minutes`` is a wall-clock budget.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

from cerlp_vln.config import CONFIG_ROOT, overrides_blamed
from cerlp_vln.commands.options import positive, seed
from cerlp_vln.errors import InputError

if TYPE_CHECKING:
    from cerlp_vln.train.config import TrainConfig


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("train", help="train the DCLP policy (DAgger warm start, SAC) in the 2D simulator")
    p.add_argument("--config", default=str(CONFIG_ROOT / "train" / "dclp.yaml"), help="training config YAML")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a config key")
    p.add_argument("--out", default="runs/dclp", help="output folder (checkpoints, metrics.csv, policy.pt)")
    p.add_argument("--phase", choices=["dagger", "sac"], default="dagger",
                   help="dagger (default): imitation, DAgger of a privileged expert; how the shipped policy was "
                        "trained. sac: the paper's method (Soft Actor-Critic), implemented but not used for the "
                        "shipped weights")
    p.add_argument("--seed", type=seed, default=None, help="overrides the config's seed (>= 0)")
    p.add_argument("--resume", action="store_true", help="continue from the checkpoint in --out")
    p.add_argument("--minutes", type=positive, default=None,
                   help="stop (with a checkpoint) after this wall time, > 0 (default: the config's budget)")
    p.add_argument("--device", default="cpu", choices=["cpu", "cuda"])
    p.add_argument("--init-actor", default=None, metavar="POLICY.pt",
                   help="start the actor from these weights (sac: fine-tuning; dagger: more imitation, e.g. in a "
                        "later stage with --set curriculum.start_stage=K); the config's network must match them")
    p.add_argument("--rerun", action="store_true", help="also log the curves to a rerun .rrd file")
    p.set_defaults(func=_train)
    # Without a MODEL: the DCLP planner, with the options above. With one: that model's own options.
    sub = p.add_subparsers(dest="model", metavar="MODEL", title="other models (each has its own --help)")
    from cerlp_vln.commands import train_perception

    train_perception.register(sub)


def _train(args: argparse.Namespace) -> int:
    from cerlp_vln.fileio import atomic_write_json, check_output_dir
    from cerlp_vln.train.config import load_train_config

    seed_override = [f"seed={args.seed}"] if args.seed is not None else []
    overrides = list(args.set) + seed_override + [f"loop.device={args.device}"]
    with overrides_blamed(args.set), overrides_blamed(seed_override, "--seed"):
        cfg = load_train_config(args.config, overrides)     # before torch loads (seconds): a bad config is refused at once
    out = check_output_dir(args.out, "--out")
    _scan_given_checkpoints(args, out)                  # a payload is refused before torch loads (seconds)
    import numba
    import torch

    from cerlp_vln.planning.dclp.network import Actor
    from cerlp_vln.planning.dclp.policy import DclpConfig
    from cerlp_vln.train.curriculum import Curriculum
    from cerlp_vln.train.precision import use_bf16

    if args.init_actor is not None:
        if not Path(args.init_actor).is_file():
            raise InputError(f"--init-actor {args.init_actor}: file not found")
        from cerlp_vln.planning.dclp.policy import load_actor

        pretrained, pcfg, _ = load_actor(Path(args.init_actor))      # checks checksum and shapes
        if pcfg.network != cfg.network:
            raise InputError(f"--init-actor {args.init_actor}: its network ({pcfg.network}) is not the config's "
                             f"({cfg.network}); set network.* to match")
    if args.device == "cuda" and not torch.cuda.is_available():
        raise InputError("--device cuda: no CUDA device is available here")
    if args.resume:
        _check_resumable(out, args.phase, cfg)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(cfg.loop.torch_threads)
    numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
    argv = ["cerlp-vln", *sys.argv[1:]]          # not this machine's path to the script: the record is shared
    atomic_write_json(out / f"command_{args.phase}.json", {"command": " ".join(argv), "argv": argv, "overrides": overrides,
                                                          "config_file": _portable(args.config)})
    atomic_write_json(out / f"config_{args.phase}.json", dataclasses.asdict(cfg))
    t0 = time.perf_counter()
    progress = sys.stderr.isatty()
    bf16 = cfg.imitation.bf16 if args.phase == "dagger" else cfg.sac.bf16
    device = "cpu" if args.phase == "dagger" else args.device
    if bf16:
        native = use_bf16(True, device)
        print(f"train: bf16 autocast {'on' if native else 'off: this ' + device + ' has no native bf16 (float32 is faster)'}",
              file=sys.stderr)
    if args.phase == "dagger":
        from cerlp_vln.train.imitation import dagger

        torch.manual_seed(cfg.seed)
        actor = Actor(cfg.network)
        if args.init_actor is not None and not args.resume:
            actor.load_state_dict(pretrained.state_dict())
        summary = dagger(actor, DclpConfig(cfg.features, cfg.network, cfg.allow_reverse), Curriculum(cfg.curriculum),
                         cfg.imitation, out, seed=cfg.seed, minutes=args.minutes, resume=args.resume,
                         progress=progress, rerun=args.rerun)
    else:
        from cerlp_vln.train.imitation import expert_env_kw
        from cerlp_vln.train.sim_env import SimVecEnv
        from cerlp_vln.train.trainer import train

        env = SimVecEnv(cfg.imitation.n_envs, seed=cfg.seed, n_worlds=cfg.imitation.n_worlds,
                        allow_reverse=cfg.allow_reverse, features=cfg.features, margin_m=cfg.imitation.margin_m,
                        history=cfg.network.history, proximity_penalty=cfg.loop.proximity_penalty,
                        proximity_margin_m=cfg.loop.proximity_margin_m, **expert_env_kw(cfg.imitation))
        summary = train(cfg, env, out, resume=args.resume, progress=progress, rerun=args.rerun,
                        init_actor=args.init_actor, minutes=args.minutes)
    summary["wall_s_this_call"] = time.perf_counter() - t0
    print(json.dumps(summary, indent=1, default=str))
    return 0


def _portable(path: str) -> str:
    """``path`` as a run record should hold it: relative to the working folder or to the checkout's
    configs where it lies inside them (a default config is an absolute path), else as given."""
    resolved = Path(path).resolve()
    for base in (Path.cwd(), CONFIG_ROOT.parent):
        if resolved.is_relative_to(base):
            return str(resolved.relative_to(base))
    return str(path)


def _scan_given_checkpoints(args: argparse.Namespace, out: Path) -> None:
    """Refuse, without torch, a checkpoint or ``--init-actor`` file that torch's safe loader would refuse."""
    from cerlp_vln.pickle_scan import check_torch_pickle

    checkpoint = out / ("imitation.pt" if args.phase == "dagger" else "checkpoint.pt")
    if args.resume and checkpoint.is_file():
        check_torch_pickle(checkpoint, f"checkpoint {checkpoint}")
    if args.init_actor is not None and Path(args.init_actor).is_file():
        check_torch_pickle(Path(args.init_actor), f"DCLP weights {args.init_actor}")


def _check_resumable(out: Path, phase: str, cfg: TrainConfig) -> None:
    """Refuse a run folder that cannot be resumed (no checkpoint, or one that does not load or fit
    this config), before anything is written in it: a shared run folder is untrusted input."""
    if phase == "sac":
        from cerlp_vln.train.trainer import check_resumable

        check_resumable(out, cfg)
        return
    if not (out / "imitation.pt").is_file():
        raise InputError(f"--resume: no DAgger checkpoint {out / 'imitation.pt'} to continue from")
    from cerlp_vln.planning.dclp.policy import DclpConfig
    from cerlp_vln.train.imitation import check_resumable

    check_resumable(out, DclpConfig(cfg.features, cfg.network, cfg.allow_reverse), cfg.curriculum, cfg.imitation)
