"""A small convolutional encoder-decoder (U-Net) for relative inverse depth: ours, for CPU robots.

The issue's alternative to Depth Anything V2's architecture where it measures better on this CPU:
at 1.2 M parameters the ViT of ``train/depth.py`` learned little beyond a floor prior (a box just
ahead of the robot was missing from its output), while convolutions see edges and surfaces from the first
layer. U-Net (Ronneberger et al. 2015): ``widths`` channels per scale, two 3x3 conv + batch norm +
ReLU per block, max-pool down, transposed conv up with the encoder's skip, a 1x1 head with no
activation (relative inverse depth, larger is nearer, up to the affine map Alg. 1 fits).

Saved as a folder: ``config.json`` (``model_type: cerlp-conv-depth``, the widths, the input height)
and ``model.safetensors`` (tensors only: loading runs no code). torch is imported only in here.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from cerlp_vln.errors import CerlpError, first_line
from cerlp_vln.fileio import read_json_file
from cerlp_vln.perception.depth.depth_anything import IMAGENET_MEAN, IMAGENET_STD

MODEL_TYPE = "cerlp-conv-depth"
MAX_CONFIG_BYTES = 64 * 1024
MAX_WIDTH, MAX_SCALES, MAX_INPUT_PX = 512, 6, 1024


@dataclass(frozen=True)
class ConvDepthConfig:
    """The network's shape; ``input_height``: the height frames are resized to (px, the aspect kept)."""

    widths: tuple[int, ...] = (16, 32, 64, 128)
    input_height: int = field(default=128, metadata={"min": 16})

    @property
    def multiple(self) -> int:
        """Both input sides are rounded to this: one pooling per scale below the first."""
        return 2 ** (len(self.widths) - 1)

    def input_shape(self, height: int, width: int) -> tuple[int, int]:
        m = self.multiple
        h = max(m, int(round(self.input_height / m)) * m)
        return h, max(m, int(round(width * h / height / m)) * m)


def is_conv_folder(folder: Path) -> bool:
    """Whether ``folder`` says it holds this architecture (a small config.json naming its type)."""
    path = Path(folder) / "config.json"
    if not path.is_file():
        return False
    try:
        raw = read_json_file(path, MAX_CONFIG_BYTES, "model config", CerlpError)
    except CerlpError:
        return False
    return isinstance(raw, dict) and raw.get("model_type") == MODEL_TYPE


def read_config(folder: Path) -> ConvDepthConfig:
    """``folder/config.json`` checked before anything is allocated: its type, and widths, scales and
    input size within bounds no small depth network exceeds."""
    path = folder / "config.json"
    if not path.is_file():
        raise CerlpError(f"{folder}: no config.json (not a depth model folder)")
    raw = read_json_file(path, MAX_CONFIG_BYTES, "model config", CerlpError)
    if not isinstance(raw, dict) or raw.get("model_type") != MODEL_TYPE:
        raise CerlpError(f"{path}: key 'model_type' must be {MODEL_TYPE!r}")
    widths, height = raw.get("widths"), raw.get("input_height")
    if (not isinstance(widths, list) or not 1 <= len(widths) <= MAX_SCALES
            or not all(isinstance(w, int) and not isinstance(w, bool) and 1 <= w <= MAX_WIDTH for w in widths)):
        raise CerlpError(f"{path}: key 'widths' must be 1 to {MAX_SCALES} integers in 1..{MAX_WIDTH}")
    if not isinstance(height, int) or isinstance(height, bool) or not 16 <= height <= MAX_INPUT_PX:
        raise CerlpError(f"{path}: key 'input_height' must be an integer in 16..{MAX_INPUT_PX}")
    return ConvDepthConfig(tuple(widths), height)


def build_network(cfg: ConvDepthConfig) -> Any:
    """The torch module (random weights): (B, 3, h, w) normalised RGB -> (B, h, w)."""
    import torch
    from torch import nn

    def block(c_in: int, c_out: int) -> nn.Sequential:
        return nn.Sequential(nn.Conv2d(c_in, c_out, 3, padding=1, bias=False), nn.BatchNorm2d(c_out), nn.ReLU(True),
                             nn.Conv2d(c_out, c_out, 3, padding=1, bias=False), nn.BatchNorm2d(c_out), nn.ReLU(True))

    class UNet(nn.Module):
        def __init__(self, widths: tuple[int, ...]):
            super().__init__()
            ins = (3, *widths[:-1])
            self.down = nn.ModuleList(block(i, o) for i, o in zip(ins, widths))
            self.up = nn.ModuleList(nn.ConvTranspose2d(widths[k + 1], widths[k], 2, stride=2)
                                    for k in reversed(range(len(widths) - 1)))
            self.merge = nn.ModuleList(block(2 * widths[k], widths[k]) for k in reversed(range(len(widths) - 1)))
            self.head = nn.Conv2d(widths[0], 1, 1)

        def forward(self, x: torch.Tensor) -> torch.Tensor:
            skips = []
            for k, down in enumerate(self.down):
                x = down(x if k == 0 else nn.functional.max_pool2d(x, 2))
                skips.append(x)
            x = skips.pop()
            for up, merge in zip(self.up, self.merge):
                x = merge(torch.cat([up(x), skips.pop()], 1))
            return self.head(x)[:, 0]

    return UNet(cfg.widths)


def save_folder(network: Any, cfg: ConvDepthConfig, folder: Path) -> None:
    """``config.json`` + ``model.safetensors`` (what ``ConvDepth.from_folder`` reads)."""
    from safetensors.torch import save_file

    folder.mkdir(parents=True, exist_ok=True)
    save_file({k: v.contiguous() for k, v in network.state_dict().items()}, str(folder / "model.safetensors"))
    (folder / "config.json").write_text(json.dumps({"model_type": MODEL_TYPE, **asdict(cfg)}, indent=2) + "\n")


def normalise(rgbs: np.ndarray, shape_hw: tuple[int, int]) -> np.ndarray:
    """(n, H, W, 3) uint8 RGB -> (n, 3, h, w) float32 network input (bilinear, ImageNet mean/std)."""
    h, w = shape_hw
    x = np.stack([cv2.resize(im, (w, h), interpolation=cv2.INTER_AREA) for im in rgbs]).astype(np.float32) / 255.0
    return np.ascontiguousarray(((x - IMAGENET_MEAN) / IMAGENET_STD).transpose(0, 3, 1, 2))


class ConvDepth:
    """A loaded ``ConvDepthConfig`` network behind the ``DepthModel`` interface (CPU, float32)."""

    def __init__(self, network: Any, cfg: ConvDepthConfig, name: str = "conv-depth"):
        self.network, self.cfg = network.eval(), cfg
        self.name = name
        self.label = f"{name} (U-Net {'-'.join(map(str, cfg.widths))}, input {cfg.input_height} px high, cpu)"

    @classmethod
    def from_folder(cls, folder: str | Path, name: str | None = None) -> "ConvDepth":
        from safetensors import SafetensorError
        from safetensors.torch import load_file

        folder = Path(folder)
        cfg = read_config(folder)
        network = build_network(cfg)
        try:
            state = load_file(str(folder / "model.safetensors"))
            network.load_state_dict(state, strict=True)
        except (OSError, SafetensorError, RuntimeError) as exc:
            raise CerlpError(f"{folder / 'model.safetensors'}: not the weights of its config.json ({first_line(exc)})"
                             ) from None
        return cls(network, cfg, name or f"conv-depth:{folder.name}")

    def __call__(self, rgb: np.ndarray, *, depth_m: np.ndarray | None = None, camera: str | None = None) -> np.ndarray:
        return self.many([rgb])[0]

    def many(self, rgbs: list[np.ndarray]) -> list[np.ndarray]:
        """Relative inverse depth of several images at their own sizes; images of one size go
        through the network as one batch."""
        import torch

        out: list[np.ndarray | None] = [None] * len(rgbs)
        by_shape: dict[tuple, list[int]] = {}
        for k, rgb in enumerate(rgbs):
            if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
                raise CerlpError(f"depth model input must be (H, W, 3) uint8 RGB, got {rgb.shape} {rgb.dtype}")
            by_shape.setdefault(rgb.shape, []).append(k)
        for shape, idx in by_shape.items():
            x = torch.from_numpy(normalise(np.stack([rgbs[k] for k in idx]), self.cfg.input_shape(*shape[:2])))
            with torch.inference_mode():
                pred = torch.nn.functional.interpolate(self.network(x)[:, None], size=shape[:2], mode="bilinear",
                                                       align_corners=False)[:, 0]
            for k, p in zip(idx, pred.numpy().astype(np.float32, copy=False)):
                out[k] = p
        return out
