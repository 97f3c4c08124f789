"""Re-run the high-level planner on a logged episode's frames with other prompts, scorer or
thresholds, and list where its decisions differ (how a user tunes prompts on recorded runs).

Open loop: the recorded trajectory stays as it was; only the decisions are recomputed. On an
errand ("find a chair, then a sofa") each decision is re-scored for the target the episode sought
then: the planner goes on to the next target after each logged stop, as the episode did.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cerlp_vln.app.records import REGIONS
from cerlp_vln.app.replay_log import EpisodeLog
from cerlp_vln.errors import InputError
from cerlp_vln.fileio import decode_image
from cerlp_vln.scan import Scan, ScanGrid


@dataclass(frozen=True)
class DecisionDiff:
    tick: int
    old_scores: tuple[float, float, float]
    new_scores: tuple[float, float, float]
    old: str          # "center, d 1.28 m" / "... STOP"
    new: str
    differs: bool
    target: str = ""  # the target sought at this decision (its text)

    def to_dict(self) -> dict:
        return {"tick": self.tick, "target": self.target, "old_scores": [round(v, 4) for v in self.old_scores],
                "new_scores": [round(v, 4) for v in self.new_scores], "old": self.old, "new": self.new,
                "differs": self.differs}


def stops_by_target(diffs: list[DecisionDiff], targets) -> list[dict]:
    """Per target of the instruction: the first tick the logged and the re-scored decisions
    stopped at (None: never, while that target was sought)."""
    def first(k: int, which: str):
        return next((d.tick for d in diffs if d.target == targets[k].text and getattr(d, which).endswith("STOP")),
                    None)

    return [{"text": t.text, "class": t.class_name, "old_stop_tick": first(k, "old"),
             "new_stop_tick": first(k, "new")} for k, t in enumerate(targets)]


def _describe(best: int, d_m: float, stop: bool) -> str:
    return f"{REGIONS[best]}, d {d_m:.2f} m" + (", STOP" if stop else "")


def _frames(log: EpisodeLog, cameras: list[str], tick: int) -> tuple[dict, dict, dict]:
    """The logged RGB (decoded JPEG), segmentation and depth of each camera at ``tick``."""
    rgb, seg, depth = {}, {}, {}
    for cam in cameras:
        jpeg = dict(log.images_jpeg.get(cam, [])).get(tick)
        if jpeg is not None:
            bgr = decode_image(jpeg, f"{log.path}: the logged image of camera {cam} at tick {tick}")
            rgb[cam] = np.ascontiguousarray(bgr[..., ::-1])
        s = log.segmentation.get(cam, {}).get(int(tick))
        if s is not None:
            seg[cam] = s
        d = log.depth_m.get(cam, {}).get(int(tick))
        if d is not None:
            depth[cam] = d
    return rgb, seg, depth


def rescore(log: EpisodeLog, high_level, camera: str, scan_grid: ScanGrid | None = None) -> list[DecisionDiff]:
    """Every logged decision tick, re-decided by ``high_level`` (a fresh ``HighLevelPlanner``).

    A high level with an episode map (policy ``explore``) rebuilds it from the logged scans and
    poses of every tick (``scan_grid``: the robot's scan geometry), as the navigator built it."""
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
    mapped = getattr(high_level, "memory", None) is not None
    if mapped and (scan_grid is None or not any(r is not None for r in log.scan_ranges)):
        raise InputError(f"{log.path}: re-scoring with the explore policy rebuilds its map from the logged "
                         "scans, and this log has none")
    cameras = [c.name for c in high_level.cameras]
    out = []
    for i, tick in enumerate(log.ticks):
        scan = None
        if mapped and i < len(log.scan_ranges) and log.scan_ranges[i] is not None:
            scan = Scan(scan_grid, log.scan_ranges[i])
            high_level.observe(scan, log.poses_world[i])
        dv = log.decision_values[i]
        if not np.isfinite(dv).all() or tick not in frames:
            continue
        rgb, seg, depth = _frames(log, cameras, int(tick))
        target = high_level.target
        step = high_level.step_views(rgb, log.poses_world[i], seg, scan, depth)
        old = _describe(int(dv[2]), float(dv[1]), bool(dv[3]))
        new = _describe(REGIONS.index(step.command.best_region), step.command.d_cmd_m, step.reached)
        out.append(DecisionDiff(int(tick), tuple(float(v) for v in log.region_scores[i]),
                                tuple(float(v) for v in step.scores.scores), old, new, old != new, target.text))
        if bool(dv[3]):
            high_level.next_target()    # the episode went on to the next target after this stop
    return out
