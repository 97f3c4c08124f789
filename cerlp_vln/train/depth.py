"""The sim-trained depth model: Depth Anything V2's architecture at a small size, trained on renders.

Ours, trained on this simulator's renders (``train/render_data.py``), not the published Depth
Anything V2 weights (none can be downloaded where this project is built). The network is
``transformers``' ``DepthAnythingForDepthEstimation`` (a DINOv2 backbone and the DPT head, relative
depth), small enough for a CPU robot (``small_sim_config``); it is saved as a transformers checkpoint
folder (``config.json`` + ``model.safetensors``), which ``DepthAnythingV2.from_pretrained`` loads
as it loads a user's download, and the adapter's own preprocessing feeds it.

Loss: the scale-and-shift-invariant loss of MiDaS (Ranftl et al. 2020), on inverse depth, as Depth
Anything trains its relative models: per image, the prediction is aligned to the true inverse
depth by the least-squares scale and shift over valid pixels, and the loss is the mean absolute
residual. So the output is relative inverse depth, up to the affine map the paper's Alg. 1
(``1/Z = s1 * rel + s2``) recovers from ArUco boards.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cerlp_vln.perception.depth.depth_anything import IMAGENET_MEAN, IMAGENET_STD, input_shape
from cerlp_vln.train.render_data import RenderShard

MIN_DEPTH_M = 0.1      # nearer than this (or no return) is no training target
MAX_DEPTH_M = 10.0


@dataclass(frozen=True)
class DepthTrainConfig:
    """How ``cerlp-vln train depth`` trains (defaults: the shipped weights')."""

    input_size: int = field(default=182, metadata={"min": 14})    # the shorter side the network sees (px)
    steps: int = field(default=6000, metadata={"min": 1})
    batch: int = field(default=8, metadata={"min": 1})
    lr: float = 5e-4
    weight_decay: float = 1e-4
    warmup_steps: int = 200
    seed: int = 0
    checkpoint_every: int = 250


def small_sim_config() -> Any:
    """The shipped architecture: Depth Anything V2's (DINOv2 + DPT, relative) at 1.2 M parameters."""
    from transformers import DepthAnythingConfig, Dinov2Config

    backbone = Dinov2Config(hidden_size=96, num_hidden_layers=4, num_attention_heads=3, intermediate_size=384,
                            patch_size=14, image_size=518, out_features=["stage1", "stage2", "stage3", "stage4"],
                            reshape_hidden_states=False)
    return DepthAnythingConfig(backbone_config=backbone, reassemble_hidden_size=96, neck_hidden_sizes=[24, 48, 96, 192],
                               fusion_hidden_size=32, head_hidden_size=16, depth_estimation_type="relative")


def ssi_loss(pred: Any, target: Any, valid: Any) -> Any:
    """Scale-and-shift-invariant loss per image, averaged: pred, target (inverse depth), valid (B, H, W)."""
    import torch

    v = valid.float()
    n = v.sum((1, 2)).clamp(min=1.0)

    def mean(a: Any) -> Any:
        return (v * a).sum((1, 2)) / n

    # The prediction standardised over the valid pixels first: an untrained network's output varies
    # by 1e-6 around its mean, and the 2x2 normal equations of the raw values lose it in float32.
    p = pred - mean(pred)[:, None, None]
    p = p / mean(p * p).clamp(min=1e-20).sqrt()[:, None, None]
    y_mean = mean(target)
    # min_(s, t) sum v (s p + t - y)^2 with p centred: t = mean(y), s = <p, y> / <p, p>.
    s = mean(p * (target - y_mean[:, None, None])) / mean(p * p).clamp(min=1e-12)
    resid = (s[:, None, None] * p + y_mean[:, None, None] - target).abs() * v
    return (resid.sum((1, 2)) / n).mean()


def normalise(rgb: np.ndarray, shape_hw: tuple[int, int]) -> np.ndarray:
    """(n, H, W, 3) uint8 -> (n, 3, h, w) float32 network input, as ``DepthAnythingV2.preprocess``."""
    import cv2

    h, w = shape_hw
    x = np.stack([cv2.resize(im, (w, h), interpolation=cv2.INTER_CUBIC) for im in rgb]).astype(np.float32) / 255.0
    return np.ascontiguousarray(((x - IMAGENET_MEAN) / IMAGENET_STD).transpose(0, 3, 1, 2))


def targets(depth_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(inverse depth, valid) of a float16 depth batch (inf: nothing hit)."""
    d = depth_m.astype(np.float32)
    valid = np.isfinite(d) & (d >= MIN_DEPTH_M) & (d <= MAX_DEPTH_M)
    return np.where(valid, 1.0 / np.where(valid, d, 1.0), 0.0).astype(np.float32), valid


def forward(model: Any, x: Any, out_hw: tuple[int, int]) -> Any:
    """The network's relative inverse depth at the frame's size (bilinear, as the adapter resizes)."""
    import torch

    out = model(pixel_values=x).predicted_depth
    return torch.nn.functional.interpolate(out[:, None], size=out_hw, mode="bilinear", align_corners=False)[:, 0]


def _batch(shards: list[RenderShard], weights: np.ndarray, cfg: DepthTrainConfig, rng: np.random.Generator):
    """One batch from one shard (frames of one shape), flipped at random."""
    sh = shards[int(rng.choice(len(shards), p=weights))]
    idx = np.sort(rng.choice(len(sh.rgb), size=min(cfg.batch, len(sh.rgb)), replace=False))
    rgb, depth = sh.rgb[idx], sh.depth_m[idx]
    flip = rng.random(len(idx)) < 0.5
    rgb = np.where(flip[:, None, None, None], rgb[:, :, ::-1], rgb)
    depth = np.where(flip[:, None, None], depth[:, :, ::-1], depth)
    gain = rng.uniform(0.8, 1.2, (len(idx), 1, 1, 1))
    rgb = np.clip(rgb.astype(np.float32) * gain, 0, 255).astype(np.uint8)
    return rgb, depth


def build_model(cfg: DepthTrainConfig) -> Any:
    import torch
    from transformers import DepthAnythingForDepthEstimation

    torch.manual_seed(cfg.seed)
    model = DepthAnythingForDepthEstimation(small_sim_config())
    # The relative head ends in a ReLU. From random weights its output scatters around 0, so the ReLU
    # would zero half the pixels (and their gradients), and the SSI loss never asks for a larger
    # output: start the last layer's bias at 1, where the ReLU is open.
    with torch.no_grad():
        model.head.conv3.bias.fill_(1.0)
    return model


def train_depth(cfg: DepthTrainConfig, shards: list[RenderShard], out: Path, resume: bool = False,
                minutes: float | None = None, progress: Callable[[dict], None] | None = None) -> dict:
    """Train with the SSI loss, checkpointing to ``out/checkpoint.pt``; at the end save the
    transformers folder ``out/sim_depth/``. Returns the step reached and whether it finished."""
    import torch

    from cerlp_vln.train.supervised import Schedule, run_steps

    model = build_model(cfg)
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    weights = np.array([len(s.rgb) for s in shards], dtype=float)
    weights /= weights.sum()

    def loss_of(rng: np.random.Generator) -> Any:
        rgb, depth = _batch(shards, weights, cfg, rng)
        x = torch.from_numpy(normalise(rgb, input_shape(*rgb.shape[1:3], cfg.input_size)))
        inv, valid = (torch.from_numpy(a) for a in targets(depth))
        return ssi_loss(forward(model, x, rgb.shape[1:3]), inv, valid)

    sched = Schedule(cfg.steps, cfg.lr, cfg.warmup_steps, cfg.seed, cfg.checkpoint_every, clip_grad_norm=1.0)
    step = run_steps(model, opt, loss_of, sched, out, asdict(cfg), resume, minutes, progress)
    if step < cfg.steps:
        return {"step": step, "finished": False}
    model.save_pretrained(out / "sim_depth", safe_serialization=True)
    return {"step": step, "finished": True}


def held_out_errors(model_dir: Path, cfg: DepthTrainConfig, shards: list[RenderShard], max_frames: int = 400) -> dict:
    """Through the user's path (``DepthAnythingV2.from_pretrained``): per frame, the SSI residual and
    the depth error after the per-frame least-squares affine fit in inverse depth (the best any
    calibration could do), over 0.5-6 m."""
    from cerlp_vln.perception.depth.depth_anything import DepthAnythingV2

    model = DepthAnythingV2.from_pretrained(str(model_dir), input_size=cfg.input_size, device="cpu")
    abs_err, rel_err = [], []
    n = 0
    for sh in shards:
        for k in range(len(sh.rgb)):
            if n >= max_frames:
                break
            rel = model(sh.rgb[k]).astype(np.float64)
            d = sh.depth_m[k].astype(np.float64)
            ok = np.isfinite(d) & (d >= 0.5) & (d <= 6.0)
            if ok.sum() < 100:
                continue
            A = np.stack([rel[ok], np.ones(ok.sum())], 1)
            s, t = np.linalg.lstsq(A, 1.0 / d[ok], rcond=None)[0]
            inv = s * rel[ok] + t
            z = np.where(inv > 1e-3, 1.0 / np.maximum(inv, 1e-3), 1e3)
            abs_err.append(np.abs(z - d[ok]))
            rel_err.append(np.abs(z - d[ok]) / d[ok])
            n += 1
    e, r = np.concatenate(abs_err), np.concatenate(rel_err)
    return {"frames": n, "range_m": [0.5, 6.0], "mae_m_per_frame_fit": float(e.mean()),
            "median_abs_m_per_frame_fit": float(np.median(e)), "abs_rel_per_frame_fit": float(r.mean()),
            "model": f"{model.name} (input {cfg.input_size} px)"}
