"""The sim-trained depth model, trained on renders: a small U-Net, or Depth Anything V2's architecture.

Ours, trained on this simulator's renders (``train/render_data.py``), not the published Depth
Anything V2 weights (none can be downloaded where this project is built). Two architectures
(``DepthTrainConfig.arch``):

- ``conv``: a U-Net of ``perception/depth/conv_depth.py``, saved as its folder (``config.json`` +
  ``model.safetensors``), loaded by ``ConvDepth.from_folder``;
- ``depth-anything``: ``transformers``' ``DepthAnythingForDepthEstimation`` (a DINOv2 backbone and
  the DPT head, relative depth) at 1.2 M parameters (``small_sim_config``), saved as a transformers
  checkpoint folder, which ``DepthAnythingV2.from_pretrained`` loads as it loads a user's download.

Loss: the scale-and-shift-invariant loss of MiDaS (Ranftl et al. 2020), on inverse depth, as Depth
Anything trains its relative models: the prediction is aligned to the true inverse depth by the
least-squares scale and shift over valid pixels, and the loss is the mean absolute residual. Per
image (``batch_affine`` 0) each frame has its own map; the shipped model fits one map per batch
(``batch_affine`` 1), so its output is relative inverse depth up to one affine map across frames,
which the paper's Alg. 1 (``1/Z = s1 * rel + s2``) recovers per camera from ArUco boards.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cerlp_vln.perception.depth import conv_depth
from cerlp_vln.perception.depth.depth_anything import IMAGENET_MEAN, IMAGENET_STD, input_shape
from cerlp_vln.train.render_data import RenderShard

MIN_DEPTH_M = 0.1      # nearer than this (or no return) is no training target
MAX_DEPTH_M = 10.0
ARCHS = ("conv", "depth-anything")
GRAD_SCALES = 4     # MiDaS's gradient matching term: scales of the residual (every 1st, 2nd, 4th, 8th pixel)


@dataclass(frozen=True)
class DepthTrainConfig:
    """How ``cerlp-vln train depth`` trains (defaults: the shipped weights')."""

    arch: str = field(default="conv", metadata={"choices": ARCHS})
    input_size: int = field(default=128, metadata={"min": 14})    # the shorter side the network sees (px)
    widths: tuple[int, ...] = (16, 32, 64, 128)                   # conv: channels per scale
    steps: int = field(default=6000, metadata={"min": 1})
    batch: int = field(default=8, metadata={"min": 1})
    lr: float = 5e-4
    weight_decay: float = 1e-4
    warmup_steps: int = 200
    seed: int = 0
    checkpoint_every: int = 250
    # Share of the loss whose scale and shift are fitted once per batch (frames of one camera shape,
    # different scenes) instead of per frame. Alg. 1 calibrates one affine map per camera, which holds
    # only if the network's affine does not wander from frame to frame; per-frame SSI alone lets it.
    batch_affine: float = field(default=1.0, metadata={"min": 0.0, "max": 1.0})
    # Weight of MiDaS's multi-scale gradient matching term (their 0.5); 0: the SSI loss alone.
    grad_weight: float = field(default=0.0, metadata={"min": 0.0})


def small_sim_config() -> Any:
    """The shipped architecture: Depth Anything V2's (DINOv2 + DPT, relative) at 1.2 M parameters."""
    from transformers import DepthAnythingConfig, Dinov2Config

    backbone = Dinov2Config(hidden_size=96, num_hidden_layers=4, num_attention_heads=3, intermediate_size=384,
                            patch_size=14, image_size=518, out_features=["stage1", "stage2", "stage3", "stage4"],
                            reshape_hidden_states=False)
    return DepthAnythingConfig(backbone_config=backbone, reassemble_hidden_size=96, neck_hidden_sizes=[24, 48, 96, 192],
                               fusion_hidden_size=32, head_hidden_size=16, depth_estimation_type="relative")


def aligned_residual(pred: Any, target: Any, valid: Any) -> Any:
    """(B, H, W) signed residual of the prediction aligned to the target (inverse depth) by the
    least-squares scale and shift over each image's valid pixels; 0 where not valid."""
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
    return (s[:, None, None] * p + y_mean[:, None, None] - target) * v


def ssi_loss(pred: Any, target: Any, valid: Any) -> Any:
    """Scale-and-shift-invariant loss per image, averaged: pred, target (inverse depth), valid (B, H, W)."""
    n = valid.float().sum((1, 2)).clamp(min=1.0)
    return (aligned_residual(pred, target, valid).abs().sum((1, 2)) / n).mean()


def gradient_loss(resid: Any, valid: Any, scales: int = GRAD_SCALES) -> Any:
    """MiDaS's multi-scale gradient matching term on an aligned residual (B, H, W): the mean
    absolute x and y differences of the residual between valid neighbours, at every 2**k-th pixel
    for k < ``scales``. It asks the prediction's edges to sit where the truth's are, which the
    per-pixel term blurs (an object's silhouette read part way to the wall behind it)."""
    total = resid.new_zeros(())
    for k in range(scales):
        r, v = resid[:, ::2 ** k, ::2 ** k], valid[:, ::2 ** k, ::2 ** k].float()
        mx, my = v[:, :, 1:] * v[:, :, :-1], v[:, 1:, :] * v[:, :-1, :]
        gx = ((r[:, :, 1:] - r[:, :, :-1]).abs() * mx).sum()
        gy = ((r[:, 1:, :] - r[:, :-1, :]).abs() * my).sum()
        total = total + (gx + gy) / v.sum().clamp(min=1.0)
    return total


def depth_loss(pred: Any, target: Any, valid: Any, batch_affine: float = 0.0, grad_weight: float = 0.0) -> Any:
    """The SSI loss per frame, and with weight ``batch_affine`` the same loss with one scale and
    shift fitted over the whole batch (``DepthTrainConfig.batch_affine``); plus ``grad_weight``
    times the gradient matching term of the residual the loss aligns with."""
    n = valid.float().sum((1, 2)).clamp(min=1.0)
    loss, resid = pred.new_zeros(()), None
    if batch_affine < 1.0:
        resid = aligned_residual(pred, target, valid)
        loss = (1.0 - batch_affine) * (resid.abs().sum((1, 2)) / n).mean()
    if batch_affine > 0:
        resid = aligned_residual(*(a.reshape(1, -1, pred.shape[-1]) for a in (pred, target, valid))).reshape(pred.shape)
        loss = loss + batch_affine * resid.abs().sum() / n.sum()
    if grad_weight > 0:       # on the residual of the alignment the loss asks for (the batch's, if any)
        loss = loss + grad_weight * gradient_loss(resid, valid)
    return loss


def conv_config(cfg: DepthTrainConfig) -> conv_depth.ConvDepthConfig:
    return conv_depth.ConvDepthConfig(tuple(cfg.widths), cfg.input_size)


def network_input(rgb: np.ndarray, cfg: DepthTrainConfig) -> np.ndarray:
    """(n, H, W, 3) uint8 -> (n, 3, h, w) float32, as the architecture's run-time adapter prepares it."""
    import cv2

    if cfg.arch == "conv":
        return conv_depth.normalise(rgb, conv_config(cfg).input_shape(*rgb.shape[1:3]))
    h, w = input_shape(*rgb.shape[1:3], cfg.input_size)       # as ``DepthAnythingV2.preprocess``
    x = np.stack([cv2.resize(im, (w, h), interpolation=cv2.INTER_CUBIC) for im in rgb]).astype(np.float32) / 255.0
    return np.ascontiguousarray(((x - IMAGENET_MEAN) / IMAGENET_STD).transpose(0, 3, 1, 2))


def targets(depth_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(inverse depth, valid) of a float16 depth batch (inf: nothing hit)."""
    d = depth_m.astype(np.float32)
    valid = np.isfinite(d) & (d >= MIN_DEPTH_M) & (d <= MAX_DEPTH_M)
    return np.where(valid, 1.0 / np.where(valid, d, 1.0), 0.0).astype(np.float32), valid


def forward(model: Any, x: Any, out_hw: tuple[int, int], arch: str) -> Any:
    """The network's relative inverse depth at the frame's size (bilinear, as the adapter resizes)."""
    import torch

    out = model(x) if arch == "conv" else model(pixel_values=x).predicted_depth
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

    torch.manual_seed(cfg.seed)
    if cfg.arch == "conv":
        return conv_depth.build_network(conv_config(cfg))
    from transformers import DepthAnythingForDepthEstimation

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
        x = torch.from_numpy(network_input(rgb, cfg))
        inv, valid = (torch.from_numpy(a) for a in targets(depth))
        return depth_loss(forward(model, x, rgb.shape[1:3], cfg.arch), inv, valid, cfg.batch_affine,
                          cfg.grad_weight)

    sched = Schedule(cfg.steps, cfg.lr, cfg.warmup_steps, cfg.seed, cfg.checkpoint_every, clip_grad_norm=1.0)
    step = run_steps(model, opt, loss_of, sched, out, asdict(cfg), resume, minutes, progress)
    if step < cfg.steps:
        return {"step": step, "finished": False}
    if cfg.arch == "conv":
        model.eval()
        _nearer_is_larger(model, cfg, shards)
        conv_depth.save_folder(model, conv_config(cfg), out / "sim_depth")
    else:
        model.save_pretrained(out / "sim_depth", safe_serialization=True)
    return {"step": step, "finished": True}


def _nearer_is_larger(model: Any, cfg: DepthTrainConfig, shards: list[RenderShard], frames: int = 32) -> None:
    """The SSI loss is blind to the output's sign; the ``DepthModel`` interface says larger is
    nearer. If the fitted scale is negative on most of a few training frames, negate the (linear)
    head, which flips the output exactly."""
    import torch

    rng = np.random.default_rng(cfg.seed)
    signs = []
    for _ in range(frames):
        sh = shards[int(rng.integers(len(shards)))]
        k = int(rng.integers(len(sh.rgb)))
        inv, valid = targets(sh.depth_m[k:k + 1])
        with torch.inference_mode():
            x = torch.from_numpy(network_input(sh.rgb[k:k + 1], cfg))
            rel = forward(model, x, sh.rgb.shape[1:3], cfg.arch)[0].numpy()
        if valid.sum() > 100:
            signs.append(np.sign(np.cov(rel[valid[0]], inv[0][valid[0]])[0, 1]))
    if np.mean(signs) < 0:
        with torch.no_grad():
            model.head.weight.neg_()
            model.head.bias.neg_()


def held_out_errors(model_dir: Path, cfg: DepthTrainConfig, shards: list[RenderShard], max_frames: int = 400) -> dict:
    """Through the user's path (``DepthAnythingV2.from_pretrained``): per frame, the SSI residual and
    the depth error after the per-frame least-squares affine fit in inverse depth (the best any
    calibration could do), over 0.5-6 m."""
    from cerlp_vln.perception.depth import load_depth_folder

    model = load_depth_folder(model_dir, input_size=cfg.input_size)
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
