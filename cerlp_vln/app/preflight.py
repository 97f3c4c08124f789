"""Checks before work: what a navigation command's options and files name, refused in
milliseconds, before anything is printed, opened, loaded or rendered.

Building a navigator takes seconds (torch for DCLP, CLIP's weights, a depth model, the scale
calibration in simulation); an unknown target class, a missing weights file, a bad prompt or
safety file, a camera the robot does not have or an unknown depth model must not wait for it.
``run``, ``eval vln`` and the ROS node call this module first; nothing here imports torch.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable

from cerlp_vln.embodiment import Embodiment
from cerlp_vln.errors import ConfigError, InputError

_ZIP_MAGIC = b"PK\x03\x04"   # torch.save writes a zip archive


def check_camera(emb: Embodiment, vln_cfg: Any, vln_source: str) -> None:
    """The VLN config's ``camera`` is one of the robot's (an unknown name used to fall back to
    the first camera, silently)."""
    names = [c.name for c in emb.cameras]
    if vln_cfg.camera not in names:
        raise ConfigError(vln_source, "camera", f"robot {emb.name} has no camera {vln_cfg.camera!r} "
                                                f"(its cameras: {', '.join(names) or 'none'})")


def check_planner(planner: str, overrides: Iterable[str] = (), option: str = "--planner",
                  emb: Embodiment | None = None) -> None:
    """A known local planner, and the weights file a DCLP ``weights=PATH`` override names: there,
    a torch checkpoint (its content is checked when it is loaded, a second or two later). DWA's
    config with its overrides, and, given the robot, a slowest target it can reach."""
    from cerlp_vln.planning import list_planners

    if planner not in list_planners():
        raise InputError(f"{option} {planner!r}: unknown (known: {', '.join(list_planners())})")
    for item in overrides:
        key, _, value = item.partition("=")
        if key.strip() == "weights" and planner.startswith("dclp"):
            from cerlp_vln.planning.dclp.registry import weights_path

            check_weights_file(weights_path(value), "--planner-set")
    if planner == "dwa":
        from cerlp_vln.config import resolve_config
        from cerlp_vln.planning.dwa.planner import load_dwa_cfg

        cfg = load_dwa_cfg("dwa", list(overrides))
        if emb is not None and cfg.v_min_mps > emb.limits.v_max:
            raise ConfigError(str(resolve_config("planners", "dwa")), "v_min_mps",
                              f"{cfg.v_min_mps:g} m/s is above robot {emb.name}'s v_max ({emb.limits.v_max:g} m/s): "
                              "no velocity could be sampled")


def check_weights_file(path: Path, where: str) -> None:
    """A DCLP weights file and its ``.json`` beside it (``planning.dclp.policy.config_path``)."""
    if not path.is_file():
        raise ConfigError(where, "weights", f"{str(path)!r}: no such weights file")
    try:
        with path.open("rb") as f:
            head = f.read(len(_ZIP_MAGIC))
    except OSError as exc:
        raise ConfigError(where, "weights", f"{path}: cannot be read ({exc.strerror or exc})") from None
    if head != _ZIP_MAGIC:
        raise ConfigError(where, "weights", f"{path}: not a PyTorch checkpoint (no torch.save zip header)")
    if not path.with_suffix(".json").is_file():
        raise ConfigError(where, "weights", f"{path.with_suffix('.json')}: the config saved beside the weights "
                                            "is missing")


def check_depth(depth: str, option: str = "--depth") -> None:
    """A depth source ``assembly.build_depth`` knows: ground truth, a depth model, a checkpoint folder."""
    from cerlp_vln.perception.depth import DEPTH_MODELS, RENDERER_DEPTHS

    if depth in RENDERER_DEPTHS or depth in DEPTH_MODELS:
        return
    if not Path(depth).expanduser().is_dir():
        known = ", ".join(dict.fromkeys(RENDERER_DEPTHS + DEPTH_MODELS))
        raise InputError(f"{option} {depth!r}: not a known depth source ({known}) nor a checkpoint folder")


def check_navigation(emb: Embodiment, vln_cfg: Any, vln_source: str, planner: str,
                     planner_overrides: Iterable[str], depth: str, safety: str | None, options: str = "--"):
    """Everything a navigator of ``emb`` is built from, but the models themselves; returns the
    prompt set (the caller checks instructions against it). ``options``: how the errors name the
    planner and depth settings: ``--`` (``--planner``), ``parameter `` (the ROS node's)."""
    from cerlp_vln.config import overrides_blamed
    from cerlp_vln.vln.prompts import load_prompts

    check_camera(emb, vln_cfg, vln_source)
    prompts = load_prompts(vln_cfg.prompts)
    overrides = tuple(planner_overrides)
    with overrides_blamed(overrides, "--planner-set"):
        check_planner(planner, overrides, f"{options}planner", emb)
    check_depth(depth, f"{options}depth")
    if safety is not None:
        from cerlp_vln.planning.safety import load_safety_config

        load_safety_config(safety, emb.name, limits=emb.limits)
    return prompts


def check_sim_target(instruction: str, prompts) -> Any:
    """The instruction's targets, in order: each must name a class the simulator's scenes hold."""
    from cerlp_vln.vln.instruction import parse_targets

    return parse_targets(instruction, prompts, free_text=False)


def check_sim_command(robots: Iterable[str], instructions: Iterable[str], vln_config: str,
                      vln_overrides: list[str], planner: str, planner_overrides: Iterable[str], depth: str,
                      safety: str | None) -> Any:
    """``run`` and ``eval vln``: every robot, the VLN config (``--set`` blamed for what it set)
    and every instruction, before the first navigator is built; returns the VLN config."""
    from cerlp_vln.config import overrides_blamed, resolve_config
    from cerlp_vln.embodiment import load_embodiment
    from cerlp_vln.vln.config import load_vln_config

    with overrides_blamed(vln_overrides):
        vln_cfg = load_vln_config(vln_config, vln_overrides)
        source = str(resolve_config("vln", vln_config))
        for robot in robots:
            prompts = check_navigation(load_embodiment(robot), vln_cfg, source, planner, planner_overrides, depth,
                                       safety)
    for instruction in instructions:
        check_sim_target(instruction, prompts)
    return vln_cfg
