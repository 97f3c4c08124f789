"""Option types shared by the subcommands: a bad value is refused by argparse, naming the option
(``argument --seed: must be >= 0, got -1``), before any config is read or work starts.

An option's range is checked here, not left to the config it overrides, so the error blames
``--bins`` and not the shipped robot YAML the value would have been written into.
"""

from __future__ import annotations

import argparse
import math
from typing import Callable

from cerlp_vln.evaluation.resumable import MAX_TRIALS


def number(*, minimum: float | None = None, above: float | None = None,
           maximum: float | None = None) -> Callable[[str], float]:
    """A finite float, optionally ``>= minimum``, ``> above`` and ``<= maximum``."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
        if above is not None and not value > above:
            raise argparse.ArgumentTypeError(f"must be > {above:g}, got {text}")
        if minimum is not None and not value >= minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum:g}, got {text}")
        if maximum is not None and not value <= maximum:
            raise argparse.ArgumentTypeError(f"must be <= {maximum:g}, got {text}")
        return value

    parse.__name__ = "number"
    return parse


def integer(*, minimum: int | None = None, maximum: int | None = None) -> Callable[[str], int]:
    """A whole number, optionally within ``[minimum, maximum]``."""

    def parse(text: str) -> int:
        try:
            value = int(text.strip())
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
        if minimum is not None and value < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {text}")
        if maximum is not None and value > maximum:
            raise argparse.ArgumentTypeError(f"must be <= {maximum}, got {text}")
        return value

    parse.__name__ = "integer"
    return parse


# Seeds feed numpy's generators, which take only non-negative integers.
seed = integer(minimum=0)
positive_int = integer(minimum=1)
people_count = integer(minimum=0, maximum=32)   # --pedestrians: a few per world, as the kernels search them all
trial_count = integer(minimum=1, maximum=MAX_TRIALS)   # --episodes / --runs: bounded before the trial table is built
positive = number(above=0.0)
non_negative = number(minimum=0.0)


def scan_width(text: str) -> int | str | None:
    """--scan-width: pixels, ``auto`` (as wide as the scan needs) or ``full`` (the camera's width)."""
    if text.strip() == "auto":
        return "auto"
    if text.strip() == "full":
        return None
    try:
        return positive_int(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"must be a width in pixels (>= 1), auto or full, got {text!r}") from None


def add_safety_args(p: argparse.ArgumentParser, default: str) -> None:
    p.add_argument("--safety", choices=["on", "off"], default=default,
                   help="the safety layer behind the local planner: velocity smoother, footprint collision monitor, "
                        "recovery (default: %(default)s)")
    p.add_argument("--safety-config", default="default", metavar="NAME",
                   help="configs/safety/NAME.yaml or a path (default: %(default)s)")


def add_pedestrian_behaviour(p: argparse.ArgumentParser, default: str) -> None:
    from cerlp_vln.sim.yielding import BACK_OFF_S, BEHAVIOURS, PATIENCE_S, YIELD_GAP_M

    p.add_argument("--pedestrian-behaviour", choices=sorted(BEHAVIOURS, reverse=True), default=default,
                   help="with --pedestrians: yielding people wait while their next step would bring them within "
                        f"{YIELD_GAP_M:g} m of the robot and, after {PATIENCE_S:g} s, walk back the way they came "
                        f"for {BACK_OFF_S:g} s to make room, as people do; blind ones walk their paths whatever "
                        "is in the way, as DynaBARN's moving obstacles (default: %(default)s)")


def add_decision_args(p: argparse.ArgumentParser, default: str) -> None:
    p.add_argument("--decisions", choices=["lockstep", "async"], default=default,
                   help="lockstep: each high-level decision is applied on the tick that asks for it (rows do not "
                        "depend on the machine); async: the robot drives on with its last goal until the decision "
                        "arrives, --decision-latency-s after the frames it was taken from, as on a robot whose "
                        "model runs beside the control loop (default: %(default)s)")
    p.add_argument("--decision-latency-s", type=number(minimum=0.0, maximum=60.0), default=None, metavar="S",
                   help="with --decisions async: simulated seconds from a decision's frames to its effect "
                        "(default: the decision's measured wall time on this machine)")


def decision_timing(args: argparse.Namespace):
    """The navigator's ``DecisionTiming`` of ``--decisions`` / ``--decision-latency-s`` (refused alone)."""
    from cerlp_vln.app.navigator import DecisionTiming
    from cerlp_vln.errors import InputError

    if args.decision_latency_s is not None and args.decisions != "async":
        raise InputError("--decision-latency-s applies to --decisions async")
    timing = DecisionTiming(args.decisions, args.decision_latency_s)
    if args.decision_latency_s is not None and args.decision_latency_s > timing.max_age_s:
        raise InputError(f"--decision-latency-s {args.decision_latency_s:g}: over the {timing.max_age_s:g} s after which "
                         "a decision is too old to use; every decision would be dropped")
    return timing


def safety_config(args: argparse.Namespace) -> str | None:
    """The safety config to build the layer from, or None when ``--safety off``."""
    return args.safety_config if args.safety == "on" else None


# --perception: both perception models at once. learned = the two shipped sim-trained models, nothing
# privileged; privileged = the renderer's segmentation (oracle) and its depth through a hidden map.
PERCEPTION = {"learned": {"scorer": "clip", "clip_weights": "sim", "depth": "sim-trained"},
              "privileged": {"scorer": "oracle", "clip_weights": None, "depth": "simulated"}}


def add_perception_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--perception", choices=sorted(PERCEPTION), default=None,
                   help="learned: the sim-trained CLIP scorer and depth model (ours, trained on this simulator's "
                        "renders), nothing privileged; privileged: the oracle scorer (the renderer's "
                        "segmentation) and simulated depth. Sets --scorer, --clip-weights and --depth "
                        "(default: as those options say)")


def apply_perception(args: argparse.Namespace, defaults: dict[str, str | None]) -> None:
    """Fill --scorer, --clip-weights and --depth from --perception (an option set to something else
    beside it is refused: one line naming both), else from ``defaults`` where not given."""
    from cerlp_vln.errors import InputError

    chosen = PERCEPTION.get(args.perception or "", {})
    for key, default in defaults.items():
        given = getattr(args, key)
        if chosen and given is not None and given != chosen[key]:
            raise InputError(f"--perception {args.perception} sets --{key.replace('_', '-')} {chosen[key]}; "
                             f"drop --{key.replace('_', '-')} {given} or --perception")
        setattr(args, key, chosen[key] if chosen else default if given is None else given)
