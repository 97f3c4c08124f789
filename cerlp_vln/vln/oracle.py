"""``OracleScorer``: region scores from the simulator's segmentation. PRIVILEGED.

It reads the renderer's per-pixel segment ids, which a real robot does not have, so it is an
upper bound on what a perfect detector could do, used to test the rest of the stack offline
(no CLIP weights can be downloaded here). Every ``RegionScores`` it returns carries
``privileged=True`` and a label that says so; print that label with any figure made from it and
never report its results as CLIP's.

Score of a region: s = 1 - exp(-f / f0), with f the fraction of the region's pixels that
belong to the target class and f0 = ``fraction_scale``: 0 when the target is absent, rising
with how much of the region it fills, saturating at 1. With the default f0 = 0.05 the paper's
thresholds mean: s > 0.65 when f > 0.05 ln(1/0.35) = 0.0525, s > 0.80 when f > 0.05 ln 5 = 0.0805.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np

from cerlp_vln.errors import CerlpError, InputError
from cerlp_vln.vln.instruction import Target
from cerlp_vln.vln.rules import region_columns
from cerlp_vln.vln.scorer import PRIVILEGED_NOTE, RegionScorer, RegionScores, check_rgb


class OracleScorer(RegionScorer):
    """Target pixel fraction per region from an (H, W) segmentation -> score in [0, 1].

    Args:
        segment_classes: segment id -> class name for the current scene (the simulator's
            object table); ids not listed are background.
        fraction_scale: f0 of s = 1 - exp(-f / f0) (fraction of a region's pixels).
        known_classes: if given, every class in ``segment_classes`` must be one of them (the
            prompt file's classes), so a misspelt scene label fails here, not as silent zeros.
    """

    name = "oracle"
    privileged = True
    reads_rgb = False

    def __init__(self, segment_classes: Mapping[int, str] | None = None, fraction_scale: float = 0.05,
                 known_classes: Iterable[str] | None = None):
        if not fraction_scale > 0:
            raise InputError(f"oracle fraction_scale must be > 0, got {fraction_scale}")
        self.fraction_scale = float(fraction_scale)
        self.known_classes = None if known_classes is None else {c.lower() for c in known_classes}
        self.set_scene(segment_classes or {})

    @property
    def label(self) -> str:
        return f"oracle ({PRIVILEGED_NOTE})"

    def set_scene(self, segment_classes: Mapping[int, str]) -> None:
        """The segment id -> class table of a new scene."""
        table = {int(i): str(c).lower() for i, c in segment_classes.items()}
        if self.known_classes is not None:
            unknown = sorted(set(table.values()) - self.known_classes)
            if unknown:
                raise InputError(f"scene segment classes {unknown} are not known classes "
                                 f"(known: {', '.join(sorted(self.known_classes))})")
        self.segment_classes = table

    def target_ids(self, target: Target) -> np.ndarray:
        """Segment ids of the target's class in this scene (empty when it is not in the scene)."""
        if target.class_name is None:
            raise CerlpError(f"the oracle scorer needs a known target class, and {target.text!r} "
                             "is none: add it (or a synonym) to the prompt file's classes, or use a "
                             "clip scorer, which takes free text")
        return np.array(sorted(i for i, c in self.segment_classes.items() if c == target.class_name), dtype=np.int64)

    def fractions(self, segmentation: np.ndarray, target: Target) -> np.ndarray:
        """(3,) fraction of each region's pixels that belong to the target."""
        seg = np.asarray(segmentation)
        if seg.ndim != 2 or not np.issubdtype(seg.dtype, np.integer):
            raise InputError(f"segmentation must be an (H, W) integer image, got {seg.shape} {seg.dtype}")
        mask = np.isin(seg, self.target_ids(target))
        return np.array([mask[:, u0:u1].mean() for u0, u1 in region_columns(seg.shape[1])])

    def score(self, rgb: np.ndarray, target: Target, segmentation: np.ndarray | None = None) -> RegionScores:
        if segmentation is None:
            raise InputError("the oracle scorer reads the simulator's segmentation image; none was given "
                             "(it cannot run on a real camera: use a clip scorer there)")
        if rgb is not None and check_rgb(rgb).shape[:2] != np.shape(segmentation)[:2]:
            raise InputError(f"segmentation {np.shape(segmentation)[:2]} and RGB {np.shape(rgb)[:2]} differ in size")
        s = 1.0 - np.exp(-self.fractions(segmentation, target) / self.fraction_scale)
        return RegionScores(s, self.label, privileged=True)
