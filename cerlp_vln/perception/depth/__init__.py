"""Depth models behind one interface (``base.DepthModel``) and the ``make_depth_model`` registry.

Keys: ``simulated`` (ground truth through a hidden affine map; offline runs), ``sim-trained``
(ours: Depth Anything V2's architecture, small, trained on the simulator's renders; shipped),
``depth-anything-v2-small|base|large`` (transformers; weights from the local cache), or the
path of a local folder holding a downloaded Depth Anything V2 checkpoint.
torch/transformers load only when a Depth Anything model is made.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from cerlp_vln.errors import CerlpError

DEPTH_MODELS = ("simulated", "sim-trained", "depth-anything-v2-small", "depth-anything-v2-base",
                "depth-anything-v2-large")
# Depth sources that read a renderer's (or a depth camera's) metric depth, not the RGB image.
RENDERER_DEPTHS = ("ground-truth", "simulated")


def list_depth_models() -> list[str]:
    return list(DEPTH_MODELS)


def make_depth_model(name: str, **kw: Any):
    """A ready depth model by registry key or local checkpoint folder."""
    if name == "simulated":
        from cerlp_vln.perception.depth.simulated import SimulatedRelativeDepth

        return SimulatedRelativeDepth(**kw)
    from cerlp_vln.weights_registry import shipped

    reg = shipped(name, "depth")
    if reg is not None:          # ours, trained on the simulator's renders (train/depth.py)
        from cerlp_vln.perception.depth.depth_anything import DepthAnythingV2

        reg.check()
        kw.setdefault("input_size", int(reg.card.get("input_size", 182)))
        model = DepthAnythingV2.from_pretrained(str(reg.path), **kw)
        model.name, model.label = name, f"{reg.label} ({model.label.split('(', 1)[1]}"
        return model
    if name in DEPTH_MODELS or Path(name).expanduser().exists() or "/" in name:
        from cerlp_vln.perception.depth.depth_anything import DepthAnythingV2

        return DepthAnythingV2.from_pretrained(name, **kw)
    raise CerlpError(f"unknown depth model {name!r} (known: {', '.join(DEPTH_MODELS)}, or a local checkpoint folder)")
