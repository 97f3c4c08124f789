"""The paper's high-level rules: region scores -> (d_cmd, theta_cmd) -> a goal.

CeRLP Sec. IV-D "Planning" (Eq. 17-18): the image is split into left, center and right regions; each
gets a confidence S (the probability that the target is there); with the best region re* and
S_max,

    theta_cmd = phi_re*                if S_max > 0.65,  else 0
    d_cmd     = 1.0 + 0.3 S_max        if S_max > 0.80
                2.0 + 0.5 S_max        if 0.65 < S_max <= 0.80
                3.0                    otherwise

turned into the world frame for the local planner. The thresholds and constants are fields of
``RulesConfig`` with the paper's values as defaults. When the target counts as reached (the
paper's stop rule and the gates of ours) is ``vln/stop.py``.

Angles follow REP-103 (base frame x forward, y left): a region to the left has a positive
heading. ``LookAroundPolicy`` is an optional extension (not in the paper), selected by config.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cerlp_vln.config import non_negative, positive
from cerlp_vln.embodiment import Camera
from cerlp_vln.errors import InputError
from cerlp_vln.geometry import se2_to_world, wrap_angle

REGIONS = ("left", "center", "right")
_CENTER = 1
# Ties go to the center (no turn when the evidence does not prefer a side), then left, right.
_TIE_ORDER = (1, 0, 2)


@dataclass(frozen=True)
class RulesConfig:
    """The paper's piecewise rules (Eqs. for theta_cmd and d_cmd), constants as fields."""

    s_turn: float = field(default=0.65, metadata={"min": 0.0, "max": 1.0})  # above: head for the best region
    s_near: float = field(default=0.80, metadata={"min": 0.0, "max": 1.0})  # above: the short, near step
    d_near_m: float = field(default=1.0, metadata=non_negative())           # d = d_near_m + d_near_gain_m S
    d_near_gain_m: float = 0.3
    d_mid_m: float = field(default=2.0, metadata=non_negative())            # d = d_mid_m + d_mid_gain_m S
    d_mid_gain_m: float = 0.5
    d_explore_m: float = field(default=3.0, metadata=positive())            # S_max <= s_turn: straight ahead
    # Ours, not the paper's (0 = the paper): the center counts as best when its score is within this
    # of the maximum. A target filling the whole view scores ~1 in every region; without a margin the
    # argmax among near-equal scores flips sides and the stop rule (center best) never fires.
    center_margin: float = field(default=0.0, metadata={"min": 0.0, "max": 1.0})

    def __post_init__(self) -> None:
        if not self.s_near >= self.s_turn:
            raise ValueError(f"s_near ({self.s_near}) must be >= s_turn ({self.s_turn})")


@dataclass(frozen=True)
class LookAroundConfig:
    """Extension: after ``patience`` low-score decisions, turn on the spot instead of driving on.

    A sweep is up to ``max_turns`` turns of ``turn_rad`` (towards the side region that scored
    higher when the sweep began); a sweep that finds nothing ends with one exploring step of
    d_explore_m, towards the best-scoring view of the sweep if ``explore_best`` (else straight
    ahead, as the paper), and the count starts again.
    """

    patience: int = field(default=2, metadata={"min": 1})
    turn_rad: float = field(default=math.pi / 2, metadata={"min": 0.0, "exclusive_min": True, "max": math.pi})
    d_m: float = field(default=0.5, metadata=positive())   # goal distance of a turn (the local planner needs a point)
    max_turns: int = field(default=3, metadata={"min": 1})  # 3 x 90 deg: with the start view, the full circle
    explore_best: bool = True   # after a sweep, explore towards its best view (assumes turns were completed)


@dataclass(frozen=True)
class HighLevelCommand:
    """One high-level decision, in the base frame at decision time.

    theta_cmd_rad: heading of the goal (REP-103: left positive).
    d_cmd_m:       distance of the goal.
    s_max:         the best region's score; best_region its name ("left" / "center" / "right").
    scores:        (left, center, right) scores in [0, 1].
    rule:          the branch that produced it: "near", "mid", "explore" (paper), or "look" /
                   "explore_best" (the look-around extension).
    """

    theta_cmd_rad: float
    d_cmd_m: float
    s_max: float
    best_region: str
    scores: tuple[float, float, float]
    rule: str

    @property
    def goal_base(self) -> np.ndarray:
        """(2,) goal in the base frame at decision time (m)."""
        return np.array([self.d_cmd_m * math.cos(self.theta_cmd_rad), self.d_cmd_m * math.sin(self.theta_cmd_rad)])

    def goal_world(self, pose_world: np.ndarray) -> np.ndarray:
        """(2,) goal in the world frame, from the robot pose (x, y, yaw) at decision time."""
        return se2_to_world(np.asarray(pose_world, dtype=float), self.goal_base)


def region_columns(width: int) -> list[tuple[int, int]]:
    """Pixel column ranges [u0, u1) of the left, center and right thirds of an image."""
    if width < 3:
        raise InputError(f"image is {width} px wide: need at least 3 columns for three regions")
    edges = [round(k * width / 3) for k in range(4)]
    return [(edges[k], edges[k + 1]) for k in range(3)]


def region_headings_rad(camera: Camera) -> np.ndarray:
    """(3,) base-frame yaw of the left, center and right regions of ``camera`` (rad, left positive).

    Each region's heading is the ray through the centre of its third of the image, on the
    principal row, by the pinhole model: in continuous image coordinates the third k spans
    x in [k W/3, (k+1) W/3], its centre is pixel u = (k + 1/2) W/3 - 1/2 (pixel centres at
    integers), the optical ray is ((u - cx)/fx, 0, 1), turned into the base frame by the
    camera mount. For an unrotated camera that is atan((cx - u) / fx).
    """
    k = camera.intrinsics
    u = (np.arange(3) + 0.5) * k.width / 3.0 - 0.5
    rays_optical = np.stack([(u - k.cx) / k.fx, np.zeros(3), np.ones(3)], axis=1)
    rays_base = rays_optical @ camera.base_from_optical[:3, :3].T
    return np.arctan2(rays_base[:, 1], rays_base[:, 0])


def check_scores(scores: np.ndarray) -> np.ndarray:
    """(3,) float scores in [0, 1], or an InputError that says what is wrong."""
    s = np.asarray(scores, dtype=float)
    if s.shape != (3,):
        raise InputError(f"region scores must have shape (3,) (left, center, right), got {s.shape}")
    if not np.all(np.isfinite(s)) or np.any(s < 0.0) or np.any(s > 1.0):
        raise InputError(f"region scores must be finite and in [0, 1], got {s.tolist()}")
    return s


def best_region(scores: np.ndarray, center_margin: float = 0.0) -> int:
    """Index of the highest score; ties prefer the center, then left, then right. With a
    ``center_margin`` (ours; 0 is the paper), the center wins when within it of the maximum."""
    s = check_scores(scores)
    if center_margin > 0 and s[_CENTER] >= s.max() - center_margin:
        return _CENTER
    return max(_TIE_ORDER, key=lambda i: (s[i], -_TIE_ORDER.index(i)))


def paper_command(scores: np.ndarray, headings_rad: np.ndarray, cfg: RulesConfig = RulesConfig()) -> HighLevelCommand:
    """The paper's piecewise rules, exactly (strict '>' at both thresholds, as in the paper)."""
    s = check_scores(scores)
    best = best_region(s, cfg.center_margin)
    s_max = float(s[best])
    theta = float(headings_rad[best]) if s_max > cfg.s_turn else 0.0
    if s_max > cfg.s_near:
        d, rule = cfg.d_near_m + cfg.d_near_gain_m * s_max, "near"
    elif s_max > cfg.s_turn:
        d, rule = cfg.d_mid_m + cfg.d_mid_gain_m * s_max, "mid"
    else:
        d, rule = cfg.d_explore_m, "explore"
    return HighLevelCommand(theta, d, s_max, REGIONS[best], (float(s[0]), float(s[1]), float(s[2])), rule)


class PaperPolicy:
    """The paper's rules as a (stateless) policy: ``decide(scores, headings) -> HighLevelCommand``."""

    name = "paper"

    def __init__(self, rules: RulesConfig = RulesConfig()):
        self.rules = rules

    def reset(self) -> None:
        """Nothing to forget."""

    def decide(self, scores: np.ndarray, headings_rad: np.ndarray) -> HighLevelCommand:
        return paper_command(scores, headings_rad, self.rules)


class LookAroundPolicy:
    """Extension, not in the paper: look around on the spot when the target stays unseen.

    The paper's rules drive d_explore_m (3 m) straight ahead whenever S_max <= s_turn, however
    long the target stays unseen, which in a room means driving at a wall while the target may
    be behind the robot. This policy follows the paper's rules except after ``patience``
    consecutive low decisions, when it turns by ``turn_rad`` (goal ``d_m`` away at that heading)
    for up to ``max_turns`` decisions, then takes one exploring step: towards the region that
    scored highest over the sweep's views (``explore_best``; its heading is worked out from the
    turns commanded since, so it assumes the local planner completed them), or straight ahead.
    Any decision above s_turn is the paper's and ends the sweep.
    """

    name = "look_around"

    def __init__(self, rules: RulesConfig = RulesConfig(), look: LookAroundConfig = LookAroundConfig()):
        self.rules = rules
        self.look = look
        self.reset()

    def reset(self) -> None:
        self.low_count = 0       # consecutive decisions with S_max <= s_turn
        self._new_sweep()

    def _new_sweep(self) -> None:
        self.turns_done = 0      # turns in the current sweep
        self.turn_sign = 1.0     # +1 left, -1 right, chosen when the sweep starts
        self.best_s = -1.0       # best region score seen in this sweep ...
        self.best_yaw_rad = 0.0  # ... and its heading relative to the sweep's first view

    def decide(self, scores: np.ndarray, headings_rad: np.ndarray) -> HighLevelCommand:
        cmd = paper_command(scores, headings_rad, self.rules)
        if cmd.rule != "explore":
            self.reset()
            return cmd
        self.low_count += 1
        if self.low_count < self.look.patience:
            return cmd
        if self.turns_done == 0:
            self.turn_sign = 1.0 if cmd.scores[0] >= cmd.scores[2] else -1.0
        view_yaw = self.turns_done * self.turn_sign * self.look.turn_rad   # this view, from the first one
        if cmd.s_max > self.best_s:
            self.best_s = cmd.s_max
            self.best_yaw_rad = view_yaw + float(headings_rad[REGIONS.index(cmd.best_region)])
        if self.turns_done >= self.look.max_turns:
            # A whole sweep saw nothing above s_turn: move on to a new place.
            theta = float(wrap_angle(self.best_yaw_rad - view_yaw)) if self.look.explore_best else 0.0
            self.low_count = 0
            self._new_sweep()
            return HighLevelCommand(theta, cmd.d_cmd_m, cmd.s_max, cmd.best_region, cmd.scores,
                                    "explore_best" if self.look.explore_best else "explore")
        self.turns_done += 1
        return HighLevelCommand(self.turn_sign * self.look.turn_rad, self.look.d_m, cmd.s_max, cmd.best_region,
                                cmd.scores, "look")


def make_policy(name: str, rules: RulesConfig = RulesConfig(),
                look: LookAroundConfig = LookAroundConfig()) -> PaperPolicy | LookAroundPolicy:
    """``paper`` (the default, the paper's rules) or ``look_around`` (the extension)."""
    if name == "paper":
        return PaperPolicy(rules)
    if name == "look_around":
        return LookAroundPolicy(rules, look)
    raise InputError(f"unknown high-level policy {name!r} (known: paper, look_around)")
