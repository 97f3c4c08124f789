"""When the robot stops at a target: the paper's stop rule and every gate of ours, in one place.

The paper (CeRLP Sec. IV-D): "If the optimal direction is center for several consecutive frames
and exceeds the threshold, the destination is then considered reached": ``StopRule``, k = 3
decisions above 0.80 (``configs/vln/paper.yaml`` is exactly that).

The default config adds gates of ours to it (deviations from the paper, each off in paper.yaml):

- ``max_depth_m`` (with ``depth_statistic``, ``depth_where``): a decision counts only when the scan's
  range over the center region (or over its best-scoring third) is within reach, so a large target
  filling the view from afar does not end the episode;
- ``near_pixels_m``: ... and only when the center region, with every pixel farther than that masked
  out, still scores above s_turn (the target's own pixels are in reach, not a thing before it);
- ``hold_m``: stand while the rule counts with something within reach (confirm, do not drive on);
- ``approach_m``: once the rule fires, drive on straight ahead before the target counts (``Approach``).

``StopJudge`` is what the high level calls per decision (the crops its gates score go into the same
scorer call as the cameras' images); ``Approach`` is what the navigator calls on each tick after.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from cerlp_vln.embodiment import Camera
from cerlp_vln.geometry import se2_to_base, se2_to_world, wrap_angle
from cerlp_vln.scan import Scan, clear_goal_base
from cerlp_vln.vln.explore import camera_wedges
from cerlp_vln.vln.rules import HighLevelCommand, best_region, region_columns
from cerlp_vln.vln.scorer import RegionScores


@dataclass(frozen=True)
class StopConfig:
    """Reached: best region is the center with S_max > threshold for k consecutive decisions."""

    k: int = field(default=3, metadata={"min": 1})
    threshold: float = field(default=0.80, metadata={"min": 0.0, "max": 1.0})
    # Ours (None = the paper): also require the range measured in the center region (the scan over
    # its wedge, reduced by ``depth_statistic``) within this, so a large target filling the view
    # from afar does not end the episode. The median misses what fills little of the wedge (a table's
    # legs, a cone); ``min`` is the nearest return.
    max_depth_m: float | None = field(default=None, metadata={"min": 0.0, "exclusive_min": True})
    depth_statistic: str = field(default="median", metadata={"choices": ("median", "min")})
    # Ours ("center" = the whole center region): where in the center region that range is read.
    # "best_third": the center region's crop is scored as an image of its own (3 more crops in the
    # same scorer call) and the range is read over its best-scoring third, so a small thing in front
    # of the target (a box before a sofa 1.5 m off) is not taken for the target in reach.
    depth_where: str = field(default="center", metadata={"choices": ("center", "best_third")})
    # Ours (None = off; with max_depth_m set): a decision counts towards the stop only if the center
    # region, scored again with every pixel its camera's depth image puts farther than near_pixels_m
    # masked out, still scores above s_turn: the target's own pixels are in reach, not only a thing
    # in front of it.
    near_pixels_m: float | None = field(default=None, metadata={"min": 0.0, "exclusive_min": True})
    # Ours (None = the paper): while the rule is counting (center best over the threshold, not yet k
    # decisions in a row) and the scan's nearest return in the center region (its best third with
    # depth_where best_third) is within hold_m, the robot stands: the paper's rule confirms from where
    # the target is in reach instead of driving on towards it (up to a metre of path at 0.5 m/s over
    # k - 1 = 2 decisions).
    hold_m: float | None = field(default=None, metadata={"min": 0.0, "exclusive_min": True})
    # Ours (0 = the paper): once the rule fires, drive on straight ahead (the robot faces the center
    # region) up to approach_m, stopping approach_clearance_m before the first obstacle ahead, and only
    # then count the target reached; a large target (a sofa) fires the rule from afar.
    approach_m: float = field(default=0.0, metadata={"min": 0.0})
    approach_clearance_m: float = field(default=0.35, metadata={"min": 0.0})   # beyond the body's front
    approach_max_s: float = field(default=8.0, metadata={"min": 0.0, "exclusive_min": True})

    @property
    def locates(self) -> bool:
        """Whether the range is read over the center region's best third (its crop is scored too)."""
        return self.max_depth_m is not None and self.depth_where == "best_third"


class StopRule:
    """The paper's stop rule, stateful: ``update(cmd)`` is True once the target counts as reached.

    Reached when the best region is the center and S_max > threshold (strict: "exceeds") for
    ``k`` consecutive decisions; any other decision resets the count. With ``max_depth_m`` (ours)
    a decision counts only when ``center_range_m`` is given and within it.
    """

    def __init__(self, cfg: StopConfig = StopConfig()):
        self.cfg = cfg
        self.count = 0

    def reset(self) -> None:
        self.count = 0

    def update(self, cmd: HighLevelCommand, center_range_m: float | None = None) -> bool:
        near = self.cfg.max_depth_m is None or (center_range_m is not None and center_range_m <= self.cfg.max_depth_m)
        if cmd.best_region == "center" and cmd.s_max > self.cfg.threshold and near:
            self.count += 1
        else:
            self.count = 0
        return self.count >= self.cfg.k


@dataclass(frozen=True)
class StopVerdict:
    """A decision's part of the stop: the target counts as reached; stand until the next decision."""

    reached: bool
    hold: bool = False


class StopJudge:
    """The stop rule with its gates for one camera (the high level's configured one).

    Per decision: ``extra_views`` gives the images the gates score beside the camera's own (appended,
    in this order, to the scorer call's images); ``judge`` takes the command, those images' scores and
    the scan and gives the ``StopVerdict``.
    """

    def __init__(self, cfg: StopConfig, camera: Camera, s_turn: float):
        self.cfg = cfg
        self.rule = StopRule(cfg)
        self.s_turn = s_turn
        self._center_wedge = camera_wedges(camera)
        self._center_columns = region_columns(camera.intrinsics.width)[1]
        self._center_thirds = camera_wedges(camera, self._center_columns)   # depth_where best_third

    @property
    def count(self) -> int:
        """Consecutive decisions the paper's rule has counted so far."""
        return self.rule.count

    def reset(self) -> None:
        self.rule.reset()

    def extra_views(self, rgb: np.ndarray | None, seg: np.ndarray | None,
                    depth_m: np.ndarray | None) -> list[tuple[np.ndarray | None, np.ndarray | None]]:
        """(RGB, segmentation) of the images the gates score, from the camera's own: the center
        region's crop (``depth_where: best_third``), then the near pixels' view (``near_pixels_m``)."""
        views = []
        if self.cfg.locates:
            u0, u1 = self._center_columns
            views.append((None if rgb is None else rgb[:, u0:u1], None if seg is None else seg[:, u0:u1]))
        near = self._near_pixels_view(rgb, seg, depth_m)
        if near is not None:
            views.append(near)
        return views

    def judge(self, cmd: HighLevelCommand, extra: list[RegionScores], scan: Scan | None) -> StopVerdict:
        """Count the decision (the paper's rule, gated by ours) from the scores of ``extra_views``
        (the near pixels' view is there only when a depth image was)."""
        cfg = self.cfg
        third = best_region(extra[0].scores) if cfg.locates else None
        near_ok = len(extra) <= int(cfg.locates) or extra[int(cfg.locates)].scores.max() > self.s_turn
        reached = self.rule.update(cmd, None if cfg.max_depth_m is None or not near_ok else
                                   self.center_range_m(scan, getattr(np, cfg.depth_statistic), third))
        return StopVerdict(reached, self._holds(reached, scan, third))

    def center_range_m(self, scan: Scan | None, reduce=np.median, third: int | None = None) -> float | None:
        """Scan range over the camera's center wedge, or over ``third`` (0 left, 1 center, 2 right)
        of it, reduced by its median by default (None without a scan)."""
        if scan is None:
            return None
        e = self._center_wedge.edges_rad[1:3] if third is None else self._center_thirds.edges_rad[third:third + 2]
        off = wrap_angle(scan.grid.angles() - 0.5 * (e[0] + e[1]))
        r = scan.ranges[np.abs(off) <= 0.5 * abs(wrap_angle(e[0] - e[1]))]
        return float(reduce(r)) if r.size else None

    def _holds(self, reached: bool, scan: Scan | None, third: int | None) -> bool:
        """``hold_m``: the rule is counting and something in the center region (its best third) is
        within ``hold_m``: stand while it confirms instead of driving on for k - 1 more decisions."""
        hold_m = self.cfg.hold_m
        if hold_m is None or reached or self.rule.count == 0:
            return False
        near = self.center_range_m(scan, np.min, third)
        return near is not None and near <= hold_m

    def _near_pixels_view(self, rgb: np.ndarray | None, seg: np.ndarray | None, depth_m: np.ndarray | None):
        """``near_pixels_m``: the center region's crop (RGB, segmentation) with every pixel the depth
        image puts beyond near_pixels_m (or gives no return) masked: grey, and a segment id no object
        has. None when off (it refines ``max_depth_m``, so off without it too) or without a depth
        image. Depth is compared in whole centimetres, as logs store it, so ``replay --rescore``
        decides the same."""
        near_m = self.cfg.near_pixels_m
        image = rgb if rgb is not None else seg
        if near_m is None or self.cfg.max_depth_m is None or depth_m is None or image is None:
            return None
        shape = image.shape[:2]
        d = np.nan_to_num(np.asarray(depth_m, dtype=np.float32), nan=0.0, posinf=0.0, neginf=0.0)
        if d.shape != shape:
            d = cv2.resize(d, shape[::-1], interpolation=cv2.INTER_NEAREST)
        cm = np.round(d * 100.0)
        u0, u1 = self._center_columns
        far = ~((cm[:, u0:u1] > 0) & (cm[:, u0:u1] <= round(near_m * 100.0)))
        crop_rgb = None if rgb is None else np.where(far[..., None], np.uint8(127), rgb[:, u0:u1])
        if seg is None:
            return crop_rgb, None
        s = seg[:, u0:u1]
        nobody = -1 if np.issubdtype(s.dtype, np.signedinteger) else np.iinfo(s.dtype).max
        return crop_rgb, np.where(far, np.asarray(nobody, dtype=s.dtype), s)


APPROACH_MIN_M = 0.1    # an approach goal nearer than this is reached (or there is no room for one)


class Approach:
    """``approach_m`` (ours): after the stop rule fires, a goal straight ahead, up to ``approach_m``,
    held back ``approach_clearance_m`` beyond the body's front from the first return ahead; the
    target counts as reached when the robot is there, stalls, or ``approach_max_s`` is over."""

    def __init__(self, cfg: StopConfig, l_front_m: float):
        self.cfg = cfg
        self.clearance_m = l_front_m + cfg.approach_clearance_m
        self.until_s: float | None = None

    @property
    def active(self) -> bool:
        return self.until_s is not None

    def reset(self) -> None:
        self.until_s = None

    def start(self, pose_world: np.ndarray, scan: Scan, time_s: float) -> np.ndarray | None:
        """The approach's goal in the world frame; None when the option is off or there is no room
        to approach (then the stop stands)."""
        if self.cfg.approach_m <= 0:
            return None
        goal_base = clear_goal_base(np.array([self.cfg.approach_m, 0.0]), scan, self.clearance_m, min_m=0.0)
        if float(np.hypot(*goal_base)) < APPROACH_MIN_M:
            return None
        self.until_s = time_s + self.cfg.approach_max_s
        return se2_to_world(pose_world, goal_base)

    def done(self, pose_world: np.ndarray, goal_world: np.ndarray, scan: Scan, velocity: np.ndarray,
             time_s: float) -> bool:
        """Whether the approach is over: at its goal, no room left ahead, stalled, or out of time."""
        goal_base = se2_to_base(pose_world, goal_world)
        ahead = clear_goal_base(np.array([self.cfg.approach_m, 0.0]), scan, self.clearance_m, min_m=0.0)
        # Stalled (the local planner will not go closer, e.g. DWA's obstacle cost) after the first second.
        stalled = (abs(velocity[0]) < 0.02 and abs(velocity[1]) < 0.05
                   and time_s >= self.until_s - self.cfg.approach_max_s + 1.0)
        return (float(np.hypot(*goal_base)) < APPROACH_MIN_M or float(np.hypot(*ahead)) < APPROACH_MIN_M
                or stalled or time_s >= self.until_s)
