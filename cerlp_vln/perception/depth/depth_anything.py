"""Depth Anything V2 (Small / Base / Large) through ``transformers``: RGB -> relative disparity.

The model outputs relative inverse depth; its maintainers give the paper's affine model
``1/Z = s1 * out + s2`` (fitted by ``cerlp-vln calibrate``). Preprocessing follows the
Hugging Face processor (DPT): the shorter side scaled to ``input_size`` keeping the aspect
ratio, both sides rounded to a multiple of 14 (the ViT patch), bicubic, ImageNet mean/std.
The output is resized back to the image size. GPU and fp16 when CUDA is present.

torch and transformers are imported only in here.
"""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from cerlp_vln.errors import CerlpError, first_line, refused_pickle
from cerlp_vln.fileio import read_json_file

HUB_IDS = {"depth-anything-v2-small": "depth-anything/Depth-Anything-V2-Small-hf",
           "depth-anything-v2-base": "depth-anything/Depth-Anything-V2-Base-hf",
           "depth-anything-v2-large": "depth-anything/Depth-Anything-V2-Large-hf"}
IMAGENET_MEAN = np.array([0.485, 0.456, 0.406], np.float32)
IMAGENET_STD = np.array([0.229, 0.224, 0.225], np.float32)
PATCH = 14


def input_shape(height: int, width: int, input_size: int) -> tuple[int, int]:
    """(h, w) the network sees: shorter side -> input_size, aspect kept, multiples of 14.

    Example: 480x640 at 518 -> scale 518/480 = 1.079; 640 * 1.079 = 690.7 -> 49.3 patches -> 49 -> 686.
    """
    scale = input_size / min(height, width)
    h = max(PATCH, int(round(height * scale / PATCH)) * PATCH)
    w = max(PATCH, int(round(width * scale / PATCH)) * PATCH)
    return h, w


def _missing_weights(source: str, exc: Exception | None = None) -> CerlpError:
    is_hub_id = source.count("/") == 1 and not source.startswith(("/", ".", "~")) and not Path(source).exists()
    hub = HUB_IDS.get(source) or (source if is_hub_id else HUB_IDS["depth-anything-v2-small"])
    why = f" ({type(exc).__name__}: {str(exc).splitlines()[0][:200]})" if exc else ""
    return CerlpError(
        f"Depth Anything V2 weights not found for {source!r}{why}. No model hub is reachable from here: on a "
        f"connected machine run `huggingface-cli download {hub} --local-dir DIR` (or "
        f"`hf download {hub} --local-dir DIR`), copy DIR here and pass DIR as the model "
        f"(e.g. make_depth_model('DIR')); offline runs can use the 'simulated' depth instead")


def _unreadable_weights(source: str, exc: Exception) -> CerlpError:
    if isinstance(exc, pickle.UnpicklingError):
        return refused_pickle(f"Depth Anything V2 weights {source}", exc)
    return CerlpError(f"Depth Anything V2 weights {source!r} cannot be read ({first_line(exc)})")


def _pickle_refusal(exc: BaseException) -> pickle.UnpicklingError | None:
    """The refused pickle behind ``exc``, if any: transformers re-raises it as an OSError."""
    while exc is not None:
        if isinstance(exc, pickle.UnpicklingError):
            return exc
        exc = exc.__cause__ or exc.__context__
    return None


# A checkpoint folder's config.json sets the network's sizes, and transformers allocates what it
# says before any weight is read. The largest Depth Anything V2 (Giant) has a width of 1536 and 40
# layers: bounds well above it, far below what exhausts a machine.
MAX_CONFIG_BYTES = 1024 ** 2
MAX_WIDTH = 8192
MAX_COUNT = 128


def check_model_config(folder: Path) -> None:
    """Refuse a checkpoint folder whose ``config.json`` asks for a network no Depth Anything is:
    any ``*size*`` above MAX_WIDTH or ``num_*`` above MAX_COUNT (nested configs included)."""

    path = folder / "config.json"
    if not path.is_file():
        return                       # transformers says what is missing
    config = read_json_file(path, MAX_CONFIG_BYTES, "model config", CerlpError)
    stack = [("", config)]
    while stack:
        key, value = stack.pop()
        if isinstance(value, dict):
            stack += [(f"{key}.{k}" if key else str(k), v) for k, v in value.items()]
        elif isinstance(value, list):
            stack += [(key, v) for v in value]
        elif isinstance(value, int) and not isinstance(value, bool):
            name = key.rsplit(".", 1)[-1]
            limit = MAX_COUNT if name.startswith("num_") else MAX_WIDTH if "size" in name else None
            if limit is not None and not 0 <= value <= limit:
                raise CerlpError(f"{path}: key '{key}': {value} is no Depth Anything's (0 to {limit})")


class DepthAnythingV2:
    """A loaded ``DepthAnythingForDepthEstimation`` behind the ``DepthModel`` interface.

    Args:
        model: the torch module. input_size: the shorter side fed to the network (px; 518
            as trained; smaller is faster and coarser). device: "cuda", "cpu" or None (CUDA
            when present). fp16: half precision (default: on CUDA only).
    """

    def __init__(self, model: Any, name: str = "depth-anything-v2", input_size: int = 518,
                 device: str | None = None, fp16: bool | None = None):
        import torch

        if input_size < PATCH:
            raise CerlpError(f"depth input_size must be >= {PATCH} px, got {input_size}")
        self.device = torch.device(device or ("cuda" if torch.cuda.is_available() else "cpu"))
        self.fp16 = (self.device.type == "cuda") if fp16 is None else bool(fp16)
        self.model = model.to(self.device).eval()
        if self.fp16:
            self.model = self.model.half()
        self.input_size = int(input_size)
        self.name = name
        self.label = f"{name} (transformers Depth Anything V2, input {input_size} px, {self.device.type}" + (
            ", fp16)" if self.fp16 else ")")

    @classmethod
    def from_pretrained(cls, source: str, input_size: int = 518, device: str | None = None,
                        fp16: bool | None = None, local_files_only: bool = True) -> "DepthAnythingV2":
        """Load from a local folder (``huggingface-cli download ... --local-dir``), a registry name
        (``depth-anything-v2-small``) or a hub id. Only the local cache is read unless
        ``local_files_only`` is False. A missing weight raises ``CerlpError`` saying how to supply it."""
        from transformers import DepthAnythingForDepthEstimation

        path = Path(source).expanduser()
        looks_local = path.exists() or source.startswith((".", "/", "~")) or source.count("/") > 1
        if looks_local and not path.is_dir():
            raise _missing_weights(source)
        target = str(path) if looks_local else HUB_IDS.get(source, source)
        if looks_local:
            check_model_config(path)
        try:
            # weights_only: a checkpoint folder is untrusted input; a pytorch_model.bin is read as
            # tensors and plain values only (a pickle payload is refused, never run).
            model = DepthAnythingForDepthEstimation.from_pretrained(target, local_files_only=local_files_only,
                                                                    weights_only=True)
        except (OSError, ValueError) as exc:
            refused = _pickle_refusal(exc)
            raise (_unreadable_weights(source, refused) if refused else _missing_weights(source, exc)) from None
        except Exception as exc:  # noqa: BLE001 (a damaged or foreign checkpoint: torch raises many types)
            raise _unreadable_weights(source, exc) from None
        name = source if source in HUB_IDS else f"depth-anything-v2:{path.name if looks_local else source}"
        return cls(model, name, input_size, device, fp16)

    @classmethod
    def from_config(cls, config: Any, **kw: Any) -> "DepthAnythingV2":
        """The architecture of ``config`` with random weights (tests; weights cannot be downloaded here)."""
        from transformers import DepthAnythingForDepthEstimation

        kw.setdefault("name", "depth-anything-v2 (random weights)")
        return cls(DepthAnythingForDepthEstimation(config), **kw)

    def preprocess(self, rgb: np.ndarray) -> np.ndarray:
        """(H, W, 3) uint8 RGB -> (1, 3, h, w) float32 normalised network input."""
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise CerlpError(f"depth model input must be (H, W, 3) uint8 RGB, got {rgb.shape} {rgb.dtype}")
        h, w = input_shape(rgb.shape[0], rgb.shape[1], self.input_size)
        x = cv2.resize(rgb, (w, h), interpolation=cv2.INTER_CUBIC).astype(np.float32) / 255.0
        x = (x - IMAGENET_MEAN) / IMAGENET_STD
        return np.ascontiguousarray(x.transpose(2, 0, 1)[None])

    def __call__(self, rgb: np.ndarray, *, depth_m: np.ndarray | None = None, camera: str | None = None) -> np.ndarray:
        return self.many([rgb])[0]

    def many(self, rgbs: list[np.ndarray]) -> list[np.ndarray]:
        """Relative disparity of several images; those of one size go through the network as one
        batch (a robot's cameras are often alike: one forward pass instead of one per camera)."""
        import torch

        out: list[np.ndarray | None] = [None] * len(rgbs)
        by_shape: dict[tuple, list[int]] = {}
        for k, rgb in enumerate(rgbs):
            by_shape.setdefault(tuple(np.shape(rgb)), []).append(k)
        for idx in by_shape.values():
            x = torch.from_numpy(np.concatenate([self.preprocess(rgbs[k]) for k in idx])).to(self.device)
            if self.fp16:
                x = x.half()
            with torch.inference_mode():
                pred = self.model(pixel_values=x).predicted_depth  # (n, h, w) relative disparity
                pred = torch.nn.functional.interpolate(pred[:, None].float(), size=rgbs[idx[0]].shape[:2],
                                                       mode="bilinear", align_corners=False)[:, 0]
            for k, p in zip(idx, pred.cpu().numpy().astype(np.float32, copy=False)):
                out[k] = p
        return out


def small_config(**overrides: Any) -> Any:
    """``DepthAnythingConfig`` of Depth Anything V2 Small (24.8 M parameters), as the hub's config.json."""
    from transformers import DepthAnythingConfig, Dinov2Config

    backbone = Dinov2Config(hidden_size=384, num_hidden_layers=12, num_attention_heads=6, patch_size=14,
                            image_size=518, out_indices=[3, 6, 9, 12], reshape_hidden_states=False,
                            out_features=["stage3", "stage6", "stage9", "stage12"])
    kw = dict(backbone_config=backbone, neck_hidden_sizes=[48, 96, 192, 384], fusion_hidden_size=64,
              depth_estimation_type="relative")
    kw.update(overrides)
    return DepthAnythingConfig(**kw)
