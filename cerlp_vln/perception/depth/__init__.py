"""Depth models behind one interface (``base.DepthModel``) and the ``make_depth_model`` registry.

Keys: ``simulated`` (ground truth through a hidden affine map; offline runs), ``sim-trained``
(ours, trained on the simulator's renders, in the weight registry: a small U-Net or Depth Anything
V2's architecture, as its card says), ``depth-anything-v2-small|base|large`` (transformers; weights
from the local cache), or the path of a local folder: a downloaded Depth Anything V2 checkpoint or
one ``cerlp-vln train depth`` wrote. torch/transformers load only when a model is made.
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
        reg.check()
        kw.setdefault("input_size", int(reg.card.get("input_size", 182)))
        model = load_depth_folder(reg.path, **kw)
        model.name, model.label = name, f"{reg.label} ({model.label.split('(', 1)[1]}"
        return model
    if Path(name).expanduser().is_dir():
        return load_depth_folder(Path(name).expanduser(), **kw)
    if name in DEPTH_MODELS or Path(name).expanduser().exists() or "/" in name:
        from cerlp_vln.perception.depth.depth_anything import DepthAnythingV2

        return DepthAnythingV2.from_pretrained(name, **kw)
    raise CerlpError(f"unknown depth model {name!r} (known: {', '.join(DEPTH_MODELS)}, or a local checkpoint folder)")


def load_depth_folder(folder: str | Path, input_size: int = 518, **kw: Any):
    """A depth model folder of either architecture ``train depth`` makes: ours (``conv_depth``,
    ``config.json`` of model_type ``cerlp-conv-depth``: its input size is in it) or a transformers
    Depth Anything V2 checkpoint (``input_size``, ``kw`` as ``DepthAnythingV2.from_pretrained``)."""
    from cerlp_vln.perception.depth import conv_depth

    folder = Path(folder)
    if conv_depth.is_conv_folder(folder):
        return conv_depth.ConvDepth.from_folder(folder)
    from cerlp_vln.perception.depth.depth_anything import DepthAnythingV2

    return DepthAnythingV2.from_pretrained(str(folder), input_size=input_size, **kw)
