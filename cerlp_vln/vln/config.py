"""The VLN high-level planner's config: ``configs/vln/*.yaml`` -> ``VlnConfig`` (frozen).

``load_vln_config("default")`` reads ``configs/vln/default.yaml``; ``--set rules.s_turn=0.7``
style overrides are applied before validation, and every error names the file and the key.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from cerlp_vln.config import CONFIG_ROOT, apply_overrides, from_dict, load_config, positive, resolve_config
from cerlp_vln.errors import ConfigError
from cerlp_vln.vln.explore import ExploreConfig
from cerlp_vln.vln.rules import LookAroundConfig, RulesConfig
from cerlp_vln.vln.stop import StopConfig

POLICIES = ("paper", "look_around", "explore")


@dataclass(frozen=True)
class ClipConfig:
    """ClipScorer settings other than the model (see ``clip_scorer.ClipScorer``)."""

    device: str = "auto"         # auto | cpu | cuda | cuda:N
    precision: str = "auto"      # auto | fp32 | fp16 | bf16
    resize_mode: str = "squash"  # squash | shortest | longest
    cache_size: int = field(default=16, metadata={"min": 1})


@dataclass(frozen=True)
class OracleConfig:
    """OracleScorer settings (privileged, simulation only)."""

    fraction_scale: float = field(default=0.05, metadata=positive())


@dataclass(frozen=True)
class VlnConfig:
    """Everything the high-level planner is configured by."""

    scorer: str = "clip:ViT-B-32"       # registry key of vln.scorer.make_scorer
    pretrained: str | None = None       # open_clip tag or checkpoint path
    prompts: str = "default"            # prompt set name or path
    camera: str = "front"               # camera whose image is scored
    decision_rate_hz: float = field(default=1.0, metadata=positive())
    policy: str = field(default="paper", metadata={"choices": POLICIES})   # paper | look_around | explore
    # Ours (0 = the paper): pull a decision's goal back to this far in front of the first obstacle
    # the scan shows along its heading, so the local planner is never sent into a wall or an object.
    goal_clearance_m: float = field(default=0.0, metadata={"min": 0.0})
    # Ours: a goal pulled back is kept at least this far out along its bearing. A goal beside the
    # robot, within the local planner's arrival radius (DCLP: 0.2 m), makes it stop instead of
    # turning to face a target seen in a side region (observed: 30 s stuck at 0.1 m).
    goal_min_m: float = field(default=0.1, metadata=positive())
    # Ours (0 = off, the paper): while a decision's goal lies more than this off the heading, turn on the
    # spot towards it instead of asking the local planner (as Nav2's rotation shim controller does). A
    # target seen in a side region from close by gives a goal pulled back to beside the robot, which
    # DCLP does not turn to (observed: the rest of the episode spent 0.6 m from the chair, right region 1.0).
    rotate_to_goal_deg: float = field(default=0.0, metadata={"min": 0.0, "max": 180.0})
    rules: RulesConfig = RulesConfig()
    stop: StopConfig = StopConfig()
    look_around: LookAroundConfig = LookAroundConfig()
    explore: ExploreConfig = ExploreConfig()
    clip: ClipConfig = ClipConfig()
    oracle: OracleConfig = OracleConfig()

    def __post_init__(self) -> None:
        if self.policy not in POLICIES:
            raise ValueError(f"policy must be one of {', '.join(POLICIES)}, got {self.policy!r}")

    def scorer_kwargs(self) -> dict:
        """Constructor arguments of the configured scorer (for ``make_scorer``)."""
        if self.scorer == "oracle":
            return {"fraction_scale": self.oracle.fraction_scale}
        return {"pretrained": self.pretrained, "prompts": self.prompts, "device": self.clip.device,
                "precision": self.clip.precision, "resize_mode": self.clip.resize_mode,
                "cache_size": self.clip.cache_size}


def load_vln_config(name_or_path: str | Path = "default", overrides: list[str] | None = None) -> VlnConfig:
    """A shipped VLN config by name (``default``) or a path, with optional ``key=value`` overrides."""
    path = resolve_config("vln", name_or_path)
    data = _explore_only_with_explore(load_config("vln", path), overrides or [], str(path))
    cfg = from_dict(VlnConfig, data, str(path))
    _check_stop_gates(cfg.stop, str(path))
    if cfg.stop.threshold < cfg.rules.s_turn:
        # A stop below s_turn would stop on a center region the rules do not even head for.
        raise ConfigError(str(path), "stop.threshold", f"must be >= rules.s_turn ({cfg.rules.s_turn})")
    from cerlp_vln.vln.scorer import scorer_key_problem

    if scorer_key_problem(cfg.scorer):   # checked here, not when (or whether) a scorer is made
        raise ConfigError(str(path), "scorer", scorer_key_problem(cfg.scorer))
    return cfg


def _explore_only_with_explore(data: dict, overrides: list[str], source: str) -> dict:
    """``explore.*`` does something only with ``policy: explore``: a file that sets both policy and
    explore keys otherwise, or an ``explore.*`` override of a config whose policy is not explore, is
    refused. An override of the policy alone (``--policy paper`` on the default) sets the file's
    explore keys aside, since the new policy does not read them."""
    if data.get("policy", "paper") != "explore" and "explore" in data:
        raise ConfigError(source, "explore", f"applies only with policy: explore (this file's policy is "
                                             f"{data.get('policy', 'paper')!r})")
    out = apply_overrides(data, overrides) if overrides else data
    if out.get("policy", "paper") != "explore":
        set_here = [o for o in overrides if o.split("=", 1)[0].strip().startswith("explore.")]
        if set_here:
            raise ConfigError(f"--set {set_here[0]}", set_here[0].split("=", 1)[0].strip(),
                              f"applies only with policy: explore (the policy is {out.get('policy', 'paper')!r})")
        out.pop("explore", None)
    return out


def _check_stop_gates(stop: StopConfig, source: str) -> None:
    """The stop's refinements read the range ``stop.max_depth_m`` bounds: set without it they would do
    nothing, which a user would not notice; refuse them alone."""
    if stop.max_depth_m is not None:
        return
    for key, value, off in (("near_pixels_m", stop.near_pixels_m, None), ("depth_where", stop.depth_where, "center"),
                            ("depth_statistic", stop.depth_statistic, "median")):
        if value != off:
            raise ConfigError(source, f"stop.{key}", f"{value!r} does nothing without stop.max_depth_m "
                                                     "(the range it refines); set that too, or leave this out")


def describe_vln_config(name_or_path: str | Path, cfg: VlnConfig) -> str:
    """One line saying which VLN config a command uses and what it does (``run`` and ``eval vln`` print it)."""
    path = resolve_config("vln", name_or_path)
    try:
        path = path.resolve().relative_to(CONFIG_ROOT.resolve().parent)
    except ValueError:
        pass
    extras = [f"goal clearance {cfg.goal_clearance_m:g} m"] if cfg.goal_clearance_m > 0 else []
    extras += [f"center margin {cfg.rules.center_margin:g}"] if cfg.rules.center_margin > 0 else []
    extras += [f"turn on the spot to goals beyond {cfg.rotate_to_goal_deg:g} deg"] if cfg.rotate_to_goal_deg > 0 else []
    where = "center region's best third" if cfg.stop.depth_where == "best_third" else "center region"
    extras += ([f"stop within {cfg.stop.max_depth_m:g} m ({cfg.stop.depth_statistic} of the {where}'s scan)"]
               if cfg.stop.max_depth_m is not None else [])
    extras += ([f"the target's own pixels within {cfg.stop.near_pixels_m:g} m"]
               if cfg.stop.near_pixels_m is not None and cfg.stop.max_depth_m is not None else [])
    extras += ["the rules' goals reached along A* paths"] if cfg.policy == "explore" and cfg.explore.route_goals else []
    extras += [f"stand while the stop confirms within {cfg.stop.hold_m:g} m"] if cfg.stop.hold_m is not None else []
    extras += [f"approach up to {cfg.stop.approach_m:g} m after the stop"] if cfg.stop.approach_m > 0 else []
    paper = cfg.policy == "paper" and not extras
    return (f"vln config {name_or_path} ({path}): policy {cfg.policy}"
            + (f", {', '.join(extras)}" if extras else "") + (" = the paper's rules" if paper else ""))
