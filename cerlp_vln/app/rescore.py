"""Re-run the high-level planner on a logged episode's frames with other prompts, scorer or
thresholds, and list where its decisions differ (how a user tunes prompts on recorded runs).

Open loop: the recorded trajectory stays as it was; only the decisions are recomputed.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from cerlp_vln.app.records import REGIONS
from cerlp_vln.app.replay_log import EpisodeLog
from cerlp_vln.errors import InputError


@dataclass(frozen=True)
class DecisionDiff:
    tick: int
    old_scores: tuple[float, float, float]
    new_scores: tuple[float, float, float]
    old: str          # "center, d 1.28 m" / "... STOP"
    new: str
    differs: bool

    def to_dict(self) -> dict:
        return {"tick": self.tick, "old_scores": [round(v, 4) for v in self.old_scores],
                "new_scores": [round(v, 4) for v in self.new_scores], "old": self.old, "new": self.new,
                "differs": self.differs}


def _describe(best: int, d_m: float, stop: bool) -> str:
    return f"{REGIONS[best]}, d {d_m:.2f} m" + (", STOP" if stop else "")


def rescore(log: EpisodeLog, high_level, camera: str) -> list[DecisionDiff]:
    """Every logged decision tick, re-decided by ``high_level`` (a fresh ``HighLevelPlanner``)."""
    if not log.instruction or log.instruction == "(point-to-point)":
        raise InputError(f"{log.path}: a point-to-point episode has no high-level decisions to re-score")
    frames = dict(log.images_jpeg.get(camera, []))
    if not frames:
        raise InputError(f"{log.path}: no frames of camera {camera!r} in the log (cameras: {sorted(log.images_jpeg)})")
    scorer = high_level.scorer
    if hasattr(scorer, "set_scene"):
        classes = log.scene.get("segment_classes")
        if not classes or camera not in log.segmentation:
            raise InputError(f"{log.path}: the oracle needs the logged segmentation and object table "
                             "(simulation logs have them; use the CLIP scorer for robot logs)")
        scorer.set_scene({int(k): v for k, v in classes.items()})
    high_level.set_instruction(log.instruction)
    out = []
    for i, tick in enumerate(log.ticks):
        dv = log.decision_values[i]
        if not np.isfinite(dv).all() or tick not in frames:
            continue
        bgr = cv2.imdecode(np.frombuffer(frames[tick], np.uint8), cv2.IMREAD_COLOR)
        step = high_level.step(np.ascontiguousarray(bgr[..., ::-1]), log.poses_world[i],
                               log.segmentation.get(camera, {}).get(int(tick)))
        old = _describe(int(dv[2]), float(dv[1]), bool(dv[3]))
        new = _describe(REGIONS.index(step.command.best_region), step.command.d_cmd_m, step.reached)
        out.append(DecisionDiff(int(tick), tuple(float(v) for v in log.region_scores[i]),
                                tuple(float(v) for v in step.scores.scores), old, new, old != new))
    return out
