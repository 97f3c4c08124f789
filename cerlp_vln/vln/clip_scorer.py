"""``ClipScorer``: CLIP (open_clip) scores of the left, center and right thirds of an image.

The only module of ``cerlp_vln.vln`` that imports torch and open_clip, inside the constructor.

Per decision the three region crops go through the image tower as one batch; the text side
(target templates, CLIP's prompt ensembling, and the background prompts) is encoded once per
target and cached. A region's score is the probability of the target against the background
prompts: softmax(logit_scale * cos(image, [target, background...]))[target], so it lies in
[0, 1] and reads as "the probability that the target is in that region" (CeRLP Sec. IV-D).
SigLIP-style models (with a ``logit_bias``) use their own sigmoid instead.

Weights: ``pretrained`` is an open_clip tag (``laion2b_s34b_b79k``; downloaded from the model
hub, which needs network) or a local checkpoint file. ``random_weights=True`` builds the real
architecture with seeded random weights, for tests and timing only; its label says so.
"""

from __future__ import annotations

import logging
import pickle
import time
from collections import OrderedDict
from pathlib import Path
from typing import Any

import numpy as np

from cerlp_vln.errors import CerlpError, first_line, refused_pickle
from cerlp_vln.vln.instruction import Target
from cerlp_vln.vln.prompts import PromptSet, load_prompts
from cerlp_vln.vln.rules import region_columns
from cerlp_vln.vln.scorer import RegionScorer, RegionScores, check_rgb

MODEL_CONFIGS = Path(__file__).resolve().parent / "model_configs"   # open_clip model configs of ours
SIM_CLIP_MODEL = "cerlp-sim-clip"     # the sim-trained scorer's architecture (train/scorer.py)


def register_model_configs(open_clip: Any) -> None:
    """Make this package's open_clip model configs (``model_configs/*.json``) known to open_clip by
    their file names, as a user registers their own with ``open_clip.add_model_config``."""
    if SIM_CLIP_MODEL not in open_clip.list_models():
        open_clip.add_model_config(MODEL_CONFIGS)


_HOW_TO_WEIGHTS = (
    "supply weights with pretrained=<local checkpoint file> (an open_clip .bin/.pt/.safetensors "
    "state dict, e.g. open_clip_pytorch_model.bin downloaded elsewhere), or an open_clip tag "
    "(open_clip.list_pretrained_tags_by_model) on a machine that reaches the model hub or has it "
    "in its Hugging Face cache (HF_HOME)")


class ClipScorer(RegionScorer):
    """open_clip model -> region scores; text embeddings cached per target.

    Args:
        model_name: an open_clip model (``ViT-B-32``, ``MobileCLIP2-S0``; ``open_clip.list_models()``).
        pretrained: an open_clip pretrained tag or a local checkpoint path; None needs ``random_weights``.
        prompts: a ``PromptSet`` or the name/path of a prompt file.
        device: ``auto`` (CUDA when present, else CPU), ``cpu``, ``cuda``, ``cuda:1``...
        precision: ``auto`` (fp16 on CUDA, fp32 on CPU), ``fp32``, ``fp16``, ``bf16``.
        resize_mode: how a region crop becomes the model's square input: ``squash`` (all of the
            region, aspect changed), ``shortest`` (the model's own: resize + center crop, which
            drops the top and bottom of a tall region), ``longest`` (letterbox).
        random_weights: build the architecture with seeded random weights (tests, timing).
        seed: seed of the random weights.
        cache_size: how many targets' text embeddings to keep.
    """

    def __init__(self, model_name: str = "ViT-B-32", pretrained: str | None = None,
                 prompts: PromptSet | str = "default", device: str = "auto", precision: str = "auto",
                 resize_mode: str = "squash", random_weights: bool = False, seed: int = 0,
                 cache_size: int = 16):
        try:
            import open_clip
            import torch
        except ImportError as exc:
            raise CerlpError(f"the clip scorer needs torch and open_clip: "
                             f"pip install 'cerlp-vln[ml]' ({exc})") from None
        self._torch = torch
        register_model_configs(open_clip)
        self.shipped = _shipped_weights(pretrained, model_name)
        if self.shipped is not None:
            pretrained = str(self.shipped.path)
        if model_name not in open_clip.list_models():
            near = [m for m in open_clip.list_models() if model_name.lower()[:5] in m.lower()][:8]
            raise CerlpError(f"unknown open_clip model {model_name!r}"
                             + (f" (similar: {', '.join(near)})" if near else ""))
        if resize_mode not in ("squash", "shortest", "longest"):
            raise CerlpError(f"resize_mode must be squash, shortest or longest, got {resize_mode!r}")
        if pretrained is None and not random_weights:
            raise CerlpError(f"no weights for clip:{model_name}: {_HOW_TO_WEIGHTS}")
        if pretrained is not None and random_weights:
            raise CerlpError("pass either pretrained weights or random_weights=True, not both")
        if pretrained is not None and _looks_like_path(pretrained) and not Path(pretrained).is_file():
            raise CerlpError(f"CLIP checkpoint {pretrained!r} not found: {_HOW_TO_WEIGHTS}")
        self.device = ("cuda" if torch.cuda.is_available() else "cpu") if device == "auto" else device
        self.precision = ("fp16" if self.device.startswith("cuda") else "fp32") if precision == "auto" else precision
        self.model_name = model_name
        self.pretrained = pretrained
        self.random_weights = random_weights
        self.name = f"clip:{model_name}"
        self.prompts = prompts if isinstance(prompts, PromptSet) else load_prompts(prompts)
        self.model, self.preprocess = self._build(open_clip, pretrained, seed, resize_mode)
        self.tokenizer = open_clip.get_tokenizer(model_name)
        self._dtype = next(self.model.parameters()).dtype
        self._cache: OrderedDict[str, Any] = OrderedDict()
        self._cache_size = max(1, int(cache_size))
        self._background: Any = None
        self.last_timing_ms: dict[str, float] = {}

    def _build(self, open_clip: Any, pretrained: str | None, seed: int, resize_mode: str) -> tuple[Any, Any]:
        torch = self._torch
        # open_clip initialises from torch's global RNG: seed a forked copy so that the
        # caller's random state is left as it was.
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            level = logging.getLogger().level
            if pretrained is None:
                logging.getLogger().setLevel(logging.ERROR)  # "initialized randomly": we label it ourselves
            try:
                # weights_only: a checkpoint file is untrusted input; torch reads tensors and plain
                # values from it and refuses anything else (a pickle payload is never run).
                model, _, preprocess = open_clip.create_model_and_transforms(
                    self.model_name, pretrained=pretrained, precision=self.precision, device=self.device,
                    image_resize_mode=resize_mode, weights_only=True)
            except Exception as exc:  # noqa: BLE001 (a damaged or foreign file: torch and open_clip raise many types)
                raise _weights_error(pretrained, self.model_name, exc) from None
            finally:
                logging.getLogger().setLevel(level)
        return model.eval(), preprocess

    @property
    def label(self) -> str:
        if self.shipped is not None:
            return f"{self.shipped.label} [{self.name}, weights {self.shipped.name!r}]"
        return f"{self.name} (random weights)" if self.random_weights else f"{self.name} ({self.pretrained})"

    def clear_cache(self) -> None:
        """Forget the cached text embeddings (targets and background)."""
        self._cache.clear()
        self._background = None

    def _encode_text(self, texts: list[str]) -> Any:
        """(n, D) unit text embeddings."""
        tokens = self.tokenizer(texts).to(self.device)
        feats = self.model.encode_text(tokens).float()
        return feats / feats.norm(dim=-1, keepdim=True)

    def text_embeddings(self, target: Target) -> Any:
        """(1 + n_background, D) unit embeddings: the target (template ensemble) then the background."""
        torch = self._torch
        with torch.inference_mode():
            if self._background is None:
                self._background = self._encode_text(list(self.prompts.background))
            emb = self._cache.get(target.text)
            if emb is None:
                # Prompt ensembling (CLIP, Radford et al. 2021, Sec. 3.1.4): mean of the unit
                # embeddings of all templates, renormalised.
                emb = self._encode_text(self.prompts.target_prompts(target.text)).mean(dim=0)
                emb = emb / emb.norm()
                self._cache[target.text] = emb
                while len(self._cache) > self._cache_size:
                    self._cache.popitem(last=False)
            else:
                self._cache.move_to_end(target.text)
            return torch.cat([emb[None], self._background], dim=0)

    def crops_tensor(self, rgb: np.ndarray) -> Any:
        """(3, 3, S, S) model input of the left, center and right crops."""
        from PIL import Image  # torchvision's dependency; the model's own transform takes PIL images

        rgb = check_rgb(rgb)
        crops = [self.preprocess(Image.fromarray(np.ascontiguousarray(rgb[:, u0:u1])))
                 for u0, u1 in region_columns(rgb.shape[1])]
        return self._torch.stack(crops).to(self.device, self._dtype)

    def score(self, rgb: np.ndarray, target: Target, segmentation: np.ndarray | None = None) -> RegionScores:
        return self.score_batch([rgb], target)[0]

    def score_batch(self, rgbs: list[np.ndarray], target: Target,
                    segmentations: list[np.ndarray | None] | None = None) -> list[RegionScores]:
        """Every image's three crops through the image encoder as one batch (3 n crops)."""
        return self.score_targets(rgbs, (target,), segmentations)[0]

    def score_targets(self, rgbs: list[np.ndarray], targets: tuple[Target, ...],
                      segmentations: list[np.ndarray | None] | None = None) -> list[list[RegionScores]]:
        """The crops encoded once, then scored against each target's text embeddings."""
        torch = self._torch
        t0 = time.perf_counter()
        texts = [self.text_embeddings(t) for t in targets]
        t1 = time.perf_counter()
        out = []
        with torch.inference_mode():
            x = torch.cat([self.crops_tensor(rgb) for rgb in rgbs])
            t2 = time.perf_counter()
            img = self.model.encode_image(x).float()
            img = img / img.norm(dim=-1, keepdim=True)
            bias = getattr(self.model, "logit_bias", None)
            for text in texts:
                logits = self.model.logit_scale.exp().float() * img @ text.T   # (3 n, 1 + n_background)
                if bias is not None:
                    p = torch.sigmoid(logits[:, 0] + bias.float())
                else:
                    p = logits.softmax(dim=-1)[:, 0]
                scores = p.cpu().numpy().astype(np.float64).reshape(len(rgbs), 3)
                out.append([RegionScores(np.clip(s, 0.0, 1.0), self.label) for s in scores])
        t3 = time.perf_counter()
        self.last_timing_ms = {"text_ms": 1e3 * (t1 - t0), "preprocess_ms": 1e3 * (t2 - t1),
                               "image_ms": 1e3 * (t3 - t2), "total_ms": 1e3 * (t3 - t0)}
        return out


def _shipped_weights(pretrained: str | None, model_name: str):
    """The registered weights ``pretrained`` names (``--clip-weights sim``), checked; None otherwise."""
    from cerlp_vln.weights_registry import shipped

    reg = shipped(pretrained, "clip") if pretrained is not None else None
    if reg is None:
        return None
    if reg.model != model_name:
        raise CerlpError(f"CLIP weights {pretrained!r} are those of clip:{reg.model}, not clip:{model_name} "
                         f"(use the scorer clip:{reg.model} with them)")
    reg.check()
    return reg


def shipped_clip_model(pretrained: str | None) -> str | None:
    """The open_clip model of registered weights (``sim`` -> ``cerlp-sim-clip``), None for any other."""
    from cerlp_vln.weights_registry import shipped

    reg = shipped(pretrained, "clip") if pretrained is not None else None
    return None if reg is None else reg.model


def _weights_error(pretrained: str | None, model_name: str, exc: Exception) -> CerlpError:
    """One line for weights that did not load: a refused pickle, a file that is no checkpoint of
    this model, or a tag that could not be fetched."""
    if isinstance(exc, pickle.UnpicklingError):
        return refused_pickle(f"CLIP checkpoint {pretrained}", exc)
    return CerlpError(f"cannot load weights {pretrained!r} for clip:{model_name} ({first_line(exc, 300)}); "
                      f"{_HOW_TO_WEIGHTS}")


def _looks_like_path(value: str) -> bool:
    return any(sep in value for sep in ("/", "\\")) or value.endswith((".pt", ".bin", ".pth", ".safetensors"))
