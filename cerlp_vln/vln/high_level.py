"""The high-level planner of one episode: instruction -> per decision, scores -> goal, reached.

Composes a ``RegionScorer``, the camera's region headings, a policy (the paper's rules by
default) and the stop rule. The app calls ``step`` at ``decision_rate_hz`` and hands the
world-frame goal to the local planner every tick in between.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cerlp_vln.embodiment import Camera
from cerlp_vln.vln.config import VlnConfig
from cerlp_vln.vln.instruction import Target, parse_instruction
from cerlp_vln.vln.prompts import PromptSet, load_prompts
from cerlp_vln.vln.rules import HighLevelCommand, StopRule, make_policy, region_headings_rad
from cerlp_vln.vln.scorer import RegionScorer, RegionScores, make_scorer


@dataclass(frozen=True)
class HighLevelStep:
    """One decision: the command (base frame at decision time), its goal in the world frame,
    whether the stop rule fired, and the scores with their label (print it: it says when the
    scores are privileged or from random weights)."""

    command: HighLevelCommand
    goal_world: np.ndarray   # (2,) m
    reached: bool
    scores: RegionScores
    policy: str


class HighLevelPlanner:
    """Scorer + region headings + policy + stop rule, for one camera."""

    def __init__(self, cfg: VlnConfig, camera: Camera, scorer: RegionScorer, prompts: PromptSet | None = None):
        self.cfg = cfg
        self.camera = camera
        self.scorer = scorer
        self.prompts = prompts if prompts is not None else load_prompts(cfg.prompts)
        self.headings_rad = region_headings_rad(camera)
        self.policy = make_policy(cfg.policy, cfg.rules, cfg.look_around)
        self.stop_rule = StopRule(cfg.stop)
        self.target: Target | None = None

    @classmethod
    def from_config(cls, cfg: VlnConfig, camera: Camera, **scorer_kwargs: object) -> "HighLevelPlanner":
        """Build the configured scorer (``make_scorer(cfg.scorer, ...)``); kwargs override its config."""
        prompts = load_prompts(cfg.prompts)
        kwargs = cfg.scorer_kwargs()
        if "prompts" in kwargs:
            kwargs["prompts"] = prompts
        kwargs.update(scorer_kwargs)
        return cls(cfg, camera, make_scorer(cfg.scorer, **kwargs), prompts)

    def set_instruction(self, instruction: str) -> Target:
        """Parse a new instruction; the policy and the stop rule start afresh."""
        self.target = parse_instruction(instruction, self.prompts)
        self.reset()
        return self.target

    def reset(self) -> None:
        self.policy.reset()
        self.stop_rule.reset()

    def step(self, rgb: np.ndarray, pose_world: np.ndarray, segmentation: np.ndarray | None = None) -> HighLevelStep:
        """One decision from the camera image and the robot pose (x, y, yaw) in the world frame."""
        if self.target is None:
            raise RuntimeError("set_instruction() before step()")
        scores = self.scorer.score(rgb, self.target, segmentation)
        cmd = self.policy.decide(scores.scores, self.headings_rad)
        reached = self.stop_rule.update(cmd)
        return HighLevelStep(cmd, cmd.goal_world(pose_world), reached, scores, self.policy.name)
