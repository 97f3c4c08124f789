"""The region-scorer interface and its registry: RGB -> the probability of the target per region.

A scorer looks at one camera image split into left, center and right thirds
(``rules.region_columns``) and returns, for each, the probability that the target is there
(CeRLP Sec. IV-D). Two implementations sit behind this interface:

- ``clip:<open_clip model>`` (``clip:ViT-B-32``, ``clip:MobileCLIP2-S0``): ``ClipScorer``;
- ``oracle``: ``OracleScorer``, from the simulator's segmentation, **privileged** information
  that a real robot does not have; its scores say so (``privileged=True``) wherever they go.

Scorers are imported on first use: ``clip`` pulls in torch and open_clip.
"""

from __future__ import annotations

import abc
import importlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from cerlp_vln.errors import ConfigError, InputError
from cerlp_vln.vln.instruction import Target
from cerlp_vln.vln.rules import REGIONS, check_scores

PRIVILEGED_NOTE = "PRIVILEGED: simulator ground truth, not a perception result"


@dataclass(frozen=True)
class RegionScores:
    """Scores of one image: (left, center, right) in [0, 1], and what produced them.

    label:      the scorer ("clip:ViT-B-32", "oracle"), with "random weights" or the privileged
                note where it applies; print it with every figure made from these scores.
    privileged: True for scores from simulator ground truth (the oracle).
    """

    scores: np.ndarray
    label: str
    privileged: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "scores", check_scores(self.scores))

    def as_dict(self) -> dict[str, Any]:
        """For logs and result files: the scores by region name and the label."""
        return {**{name: float(s) for name, s in zip(REGIONS, self.scores)},
                "label": self.label, "privileged": self.privileged}


class RegionScorer(abc.ABC):
    """``score(rgb, target) -> RegionScores`` for one (H, W, 3) uint8 RGB image."""

    name: str = "?"
    privileged: bool = False
    reads_rgb: bool = True   # False: it scores from the segmentation alone (a simulator need not render RGB)

    @property
    def label(self) -> str:
        """What this scorer's figures must be labelled with."""
        return self.name

    @abc.abstractmethod
    def score(self, rgb: np.ndarray, target: Target, segmentation: np.ndarray | None = None) -> RegionScores:
        """Scores of the left, center and right thirds of ``rgb``.

        Args:
            rgb: (H, W, 3) uint8 image, RGB order.
            target: what to look for (``instruction.parse_instruction``).
            segmentation: (H, W) integer segment ids; only privileged scorers use it.
        """

    def score_batch(self, rgbs: list[np.ndarray], target: Target,
                    segmentations: list[np.ndarray | None] | None = None) -> list[RegionScores]:
        """Scores of several images (one per camera) in one call; the same as ``score`` on each.
        Scorers with a model batch all crops into one forward pass (``ClipScorer``)."""
        segs = segmentations if segmentations is not None else [None] * len(rgbs)
        if len(segs) != len(rgbs):
            raise InputError(f"{len(rgbs)} images but {len(segs)} segmentations")
        return [self.score(rgb, target, seg) for rgb, seg in zip(rgbs, segs)]

    def score_targets(self, rgbs: list[np.ndarray], targets: tuple[Target, ...],
                      segmentations: list[np.ndarray | None] | None = None) -> list[list[RegionScores]]:
        """``score_batch`` of the same images for each target (an errand's later targets fill their
        value maps on the way); a model scorer encodes the images once (``ClipScorer``)."""
        return [self.score_batch(rgbs, t, segmentations) for t in targets]


def check_rgb(rgb: np.ndarray) -> np.ndarray:
    """An (H, W, 3) uint8 array with W >= 3, or an InputError naming what is wrong."""
    a = np.asarray(rgb)
    if a.ndim != 3 or a.shape[2] != 3:
        raise InputError(f"RGB image must have shape (H, W, 3), got {a.shape}")
    if a.dtype != np.uint8:
        raise InputError(f"RGB image must be uint8, got {a.dtype}")
    if a.shape[0] < 1 or a.shape[1] < 3:
        raise InputError(f"RGB image of {a.shape[1]}x{a.shape[0]} px is too small for three regions")
    return a


# family -> "module:factory"; "clip:ViT-B-32" calls the clip factory with model_name="ViT-B-32".
_REGISTRY: dict[str, str] = {
    "oracle": "cerlp_vln.vln.oracle:OracleScorer",
    "clip": "cerlp_vln.vln.clip_scorer:ClipScorer",
}
EXAMPLES = ("clip:ViT-B-32", "clip:MobileCLIP2-S0", "oracle")


def list_scorers() -> list[str]:
    """Registry keys, with examples of the open_clip models that ``clip:`` takes."""
    return list(EXAMPLES)


def scorer_key_problem(name: Any) -> str:
    """What is wrong with a scorer key (empty: nothing), without importing the scorer."""
    family, _, model = str(name).partition(":")
    if isinstance(name, str) and family in _REGISTRY and (family == "clip") == bool(model.strip()):
        return ""
    return f"unknown scorer {name!r} (known: {', '.join(EXAMPLES)}; 'clip:' takes any open_clip model name)"


def make_scorer(name: str, **cfg: Any) -> RegionScorer:
    """A ready scorer by key: ``oracle`` or ``clip:<open_clip model name>``.

    ``cfg`` goes to the scorer's constructor (``pretrained=...`` for CLIP,
    ``segment_classes=...`` for the oracle). Unknown keys list the known ones.
    """
    if scorer_key_problem(name):
        raise ConfigError("scorer", None, scorer_key_problem(name))
    family, _, model = name.partition(":")
    module, attr = _REGISTRY[family].split(":")
    factory = getattr(importlib.import_module(module), attr)
    return factory(model_name=model, **cfg) if model else factory(**cfg)
