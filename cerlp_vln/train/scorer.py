"""The sim-trained CLIP scorer: a small open_clip model trained contrastively on region crops.

Ours, trained on this simulator's renders (``train/render_data.py``), not OpenAI CLIP: no
pretrained weights can be downloaded where this project is built. The architecture is an open_clip
model config (``vln/model_configs/cerlp-sim-clip.json``: a 4-layer ViT on 64 px crops and a 3-layer
text transformer with CLIP's tokenizer); the loss is open_clip's own ``ClipLoss`` (symmetric
InfoNCE). Each training crop is the left, center or right region of a frame, as the scorer cuts
them, captioned from what fills it: "a photo of a chair and a table." from the prompt file's
templates and a few more, "a photo of a wall." / "a photo of an empty floor." when no furniture
is in it. Identical captions in one batch would be false negatives, so a batch holds at most one
crop per set of classes (balanced batches).

The region score is the scorer's: softmax(logit_scale * cos(crop, [target prompts, background
prompts]))[target]. After training the logit scale is set so that this reads as a probability on
held-out frames (the minimum of the binary cross-entropy against "the class fills at least
``present_fraction`` of the region"), so the paper's 0.65 / 0.80 keep their sense; the saved
checkpoint carries it and loads through ``ClipScorer(model_name, pretrained=FILE)`` as a user's
weights do.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cerlp_vln.errors import InputError
from cerlp_vln.fileio import umask
from cerlp_vln.sim.rooms import FURNITURE
from cerlp_vln.train.render_data import LABELS, RenderShard
from cerlp_vln.vln.clip_scorer import SIM_CLIP_MODEL, register_model_configs
from cerlp_vln.vln.prompts import PromptSet, load_prompts
from cerlp_vln.vln.rules import REGIONS, region_columns

EXTRA_TEMPLATES = ("a {} in a room.", "a rendering of a {}.", "a {}.", "there is a {} here.")
_WALL = LABELS.index("wall")


@dataclass(frozen=True)
class ScorerTrainConfig:
    """How ``cerlp-vln train scorer`` trains (defaults: the shipped weights')."""

    model: str = SIM_CLIP_MODEL
    steps: int = field(default=8000, metadata={"min": 1})
    batch: int = field(default=48, metadata={"min": 2})       # at most one crop per class set
    lr: float = 5e-4
    weight_decay: float = 0.1
    warmup_steps: int = 300
    present_fraction: float = 0.02   # a class is in a region when it fills this much of it
    prompts: str = "default"
    seed: int = 0
    checkpoint_every: int = 500


@dataclass
class RegionCrops:
    """Region crops as the scorer's model sees them, with what is in them."""

    x: Any                    # (n, 3, S, S) float16 model input (the open_clip preprocess)
    fractions: np.ndarray     # (n, len(LABELS)) fraction of the region per class
    region: np.ndarray        # (n,) 0 left, 1 center, 2 right
    scene: np.ndarray         # (n,) the scene seed of its frame

    def subset(self, keep: np.ndarray) -> "RegionCrops":
        import torch

        return RegionCrops(self.x[torch.from_numpy(np.flatnonzero(keep))], self.fractions[keep], self.region[keep],
                           self.scene[keep])

    def present(self, threshold: float) -> np.ndarray:
        """(n, len(FURNITURE)) whether each furniture class fills at least ``threshold``."""
        return self.fractions[:, :len(FURNITURE)] >= threshold

    def class_sets(self, threshold: float) -> np.ndarray:
        """(n,) bit mask over FURNITURE of the classes present."""
        return self.present(threshold).astype(np.int64) @ (1 << np.arange(len(FURNITURE)))


def region_crops(shards: list[RenderShard], preprocess: Callable, progress: Callable[[int], None] | None = None
                 ) -> RegionCrops:
    """Every frame's three regions through the model's preprocess (the scorer's crops)."""
    import torch
    from PIL import Image

    xs, fr, reg, scene = [], [], [], []
    for sh in shards:
        cols = region_columns(sh.rgb.shape[2])
        for k in range(len(sh.rgb)):
            for r, (u0, u1) in enumerate(cols):
                xs.append(preprocess(Image.fromarray(np.ascontiguousarray(sh.rgb[k, :, u0:u1]))).half())
                fr.append(sh.fractions[k, r].astype(np.float32))
                reg.append(r)
                scene.append(int(sh.scene_seed[k]))
            if progress:
                progress(1)
    return RegionCrops(torch.stack(xs), np.stack(fr), np.array(reg), np.array(scene))


def caption(mask: int, wall_fraction: float, rng: np.random.Generator, templates: tuple[str, ...]) -> str:
    """A caption of a crop holding the FURNITURE classes of ``mask`` (their order drawn)."""
    names = [c for k, c in enumerate(FURNITURE) if mask >> k & 1]
    if not names:
        return "a photo of a wall." if wall_fraction > 0.4 else "a photo of an empty floor."
    rng.shuffle(names)
    text = " and ".join(("an " if n[0] in "aeiou" else "a ") + n for n in names)
    t = templates[int(rng.integers(len(templates)))]
    return t.replace("a {}", "{}").replace("the {}", "{}").format(text)


def balanced_batch(sets: np.ndarray, batch: int, rng: np.random.Generator) -> np.ndarray:
    """Crop indices, at most one per class set, the sets drawn uniformly (no false negatives)."""
    uniq = np.unique(sets)
    chosen = rng.choice(uniq, size=min(batch, len(uniq)), replace=False)
    return np.array([rng.choice(np.flatnonzero(sets == s)) for s in chosen])


def _augment(x: Any, rng: np.random.Generator) -> Any:
    """Horizontal flips and brightness / contrast jitter (the looks vary; a flip keeps the class)."""
    import torch

    n = x.shape[0]
    flip = torch.from_numpy(rng.random(n) < 0.5)
    x = torch.where(flip[:, None, None, None], x.flip(-1), x)
    gain = torch.from_numpy(rng.uniform(0.8, 1.2, (n, 1, 1, 1)).astype(np.float32))
    bias = torch.from_numpy(rng.uniform(-0.2, 0.2, (n, 1, 1, 1)).astype(np.float32))
    return x * gain + bias


def text_features(model: Any, tokenizer: Any, prompts: PromptSet, classes: tuple[str, ...]) -> tuple[Any, Any]:
    """(classes (C, D), background (B, D)) unit text embeddings, as ``ClipScorer`` builds them."""
    import torch

    def enc(texts: list[str]) -> Any:
        f = model.encode_text(tokenizer(texts)).float()
        return f / f.norm(dim=-1, keepdim=True)

    with torch.inference_mode():
        cls = torch.stack([enc(prompts.target_prompts(c)).mean(0) for c in classes])
        return cls / cls.norm(dim=-1, keepdim=True), enc(list(prompts.background))


def image_features(model: Any, x: Any, chunk: int = 512) -> Any:
    import torch

    with torch.inference_mode():
        f = torch.cat([model.encode_image(x[i:i + chunk].float()).float() for i in range(0, len(x), chunk)])
    return f / f.norm(dim=-1, keepdim=True)


def region_scores(img: Any, cls: Any, bg: Any, logit_scale: float) -> np.ndarray:
    """(n, C) score of each class in each crop: softmax over [class, background...] (``ClipScorer``)."""
    import torch

    t = img @ cls.T                                         # (n, C)
    b = img @ bg.T                                          # (n, B)
    logits = torch.cat([t[..., None], b[:, None, :].expand(-1, t.shape[1], -1)], dim=-1) * logit_scale
    return logits.softmax(-1)[..., 0].numpy().astype(np.float64)


def fit_logit_scale(cos_scores: Callable[[float], np.ndarray], present: np.ndarray) -> float:
    """The logit scale in [1, 100] whose scores have the least binary cross-entropy on ``present``."""
    grid = np.exp(np.linspace(0.0, math.log(100.0), 60))

    def bce(s: float) -> float:
        p = np.clip(cos_scores(s), 1e-6, 1 - 1e-6)
        return float(-np.mean(present * np.log(p) + (1 - present) * np.log(1 - p)))

    return float(min(grid, key=bce))


def auroc(scores: np.ndarray, labels: np.ndarray) -> float | None:
    """Area under the ROC curve (the Mann-Whitney statistic; ties count half); None with one class."""
    pos, neg = scores[labels], scores[~labels]
    if not len(pos) or not len(neg):
        return None
    order = np.argsort(np.concatenate([pos, neg]), kind="mergesort")
    ranks = np.empty(len(order))
    allv = np.concatenate([pos, neg])[order]
    # average ranks over ties
    _, start, counts = np.unique(allv, return_index=True, return_counts=True)
    avg = start + (counts - 1) / 2.0
    ranks[order] = np.repeat(avg, counts) + 1
    return float((ranks[:len(pos)].sum() - len(pos) * (len(pos) + 1) / 2) / (len(pos) * len(neg)))


def held_out_report(scores: np.ndarray, present: np.ndarray, region: np.ndarray, threshold: float,
                    bins: int = 10) -> dict:
    """AUROC per region and per class, the reliability curve and the per-class confusion table of
    ``scores`` (n, C) against ``present`` (n, C) for crops of ``region`` (n,)."""
    out: dict = {"present_fraction": threshold, "crops": len(scores),
                 "auroc_by_region": {REGIONS[r]: auroc(scores[region == r].ravel(), present[region == r].ravel())
                                     for r in range(3)},
                 "auroc_by_class": {c: auroc(scores[:, k], present[:, k]) for k, c in enumerate(FURNITURE)}}
    edges = np.linspace(0.0, 1.0, bins + 1)
    s, y = scores.ravel(), present.ravel()
    k = np.clip(np.digitize(s, edges) - 1, 0, bins - 1)
    out["reliability"] = [{"bin": [float(edges[i]), float(edges[i + 1])], "n": int((k == i).sum()),
                           "mean_score": float(s[k == i].mean()) if (k == i).any() else None,
                           "fraction_present": float(y[k == i].mean()) if (k == i).any() else None}
                          for i in range(bins)]
    single = present.sum(1) == 1                            # crops holding exactly one class
    truth = present[single].argmax(1)
    pred = scores[single].argmax(1)
    conf = np.zeros((len(FURNITURE), len(FURNITURE)), dtype=int)
    np.add.at(conf, (truth, pred), 1)
    out["confusion"] = {"classes": list(FURNITURE), "rows_true_cols_predicted": conf.tolist()}
    for thr in (0.65, 0.80):                                # what the paper's thresholds mean here
        over = s > thr
        out[f"precision_above_{thr:g}"] = float(y[over].mean()) if over.any() else None
        out[f"recall_above_{thr:g}"] = float(over[y].mean()) if y.any() else None
    return out


def build_model(cfg: ScorerTrainConfig) -> tuple[Any, Any, Any]:
    """(model, preprocess, tokenizer) of ``cfg.model`` with random weights, seeded."""
    import logging

    import open_clip
    import torch

    register_model_configs(open_clip)
    if cfg.model not in open_clip.list_models():
        raise InputError(f"--model {cfg.model}: not an open_clip model (known here: {SIM_CLIP_MODEL}, ...)")
    torch.manual_seed(cfg.seed)
    level = logging.getLogger().level
    logging.getLogger().setLevel(logging.ERROR)      # "initialized randomly": that is what training starts from
    try:
        model, _, preprocess = open_clip.create_model_and_transforms(cfg.model, pretrained=None,
                                                                     image_resize_mode="squash")
    finally:
        logging.getLogger().setLevel(level)
    return model, preprocess, open_clip.get_tokenizer(cfg.model)


def train_scorer(cfg: ScorerTrainConfig, train: RegionCrops, calib: RegionCrops, out: Path,
                 resume: bool = False, minutes: float | None = None, progress: Callable[[dict], None] | None = None
                 ) -> dict:
    """Train, checkpointing to ``out/checkpoint.pt``; then fit the logit scale on ``calib`` and save
    ``out/sim_clip.safetensors`` (fp16). Returns the step reached, whether it finished, the scale."""
    import open_clip
    import torch

    from cerlp_vln.train.supervised import Schedule, run_steps

    model, _, tokenizer = build_model(cfg)
    prompts = load_prompts(cfg.prompts)
    templates = tuple(prompts.templates) + EXTRA_TEMPLATES
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    loss_fn = open_clip.ClipLoss()
    sets = train.class_sets(cfg.present_fraction)
    wall = train.fractions[:, _WALL]

    def loss_of(rng: np.random.Generator) -> Any:
        idx = balanced_batch(sets, cfg.batch, rng)
        x = _augment(train.x[torch.from_numpy(idx)].float(), rng)
        tokens = tokenizer([caption(int(sets[i]), float(wall[i]), rng, templates) for i in idx])
        img = model.encode_image(x, normalize=True)
        txt = model.encode_text(tokens, normalize=True)
        return loss_fn(img, txt, model.logit_scale.exp())

    def clamp_scale() -> None:       # as CLIP: the learned temperature stays below 100
        with torch.no_grad():
            model.logit_scale.clamp_(0.0, math.log(100.0))

    sched = Schedule(cfg.steps, cfg.lr, cfg.warmup_steps, cfg.seed, cfg.checkpoint_every)
    step = run_steps(model, opt, loss_of, sched, out, asdict(cfg), resume, minutes, progress, clamp_scale)
    if step < cfg.steps:
        return {"step": step, "finished": False}
    scale = calibrate_logit_scale(model, tokenizer, prompts, calib, cfg.present_fraction)
    with torch.no_grad():
        model.logit_scale.fill_(math.log(scale))
    save_weights(model, out / "sim_clip.safetensors")
    return {"step": step, "finished": True, "logit_scale": scale}


def calibrate_logit_scale(model: Any, tokenizer: Any, prompts: PromptSet, crops: RegionCrops, threshold: float) -> float:
    """The logit scale at which the region scores read as probabilities on ``crops``."""
    cls, bg = text_features(model, tokenizer, prompts, FURNITURE)
    img = image_features(model, crops.x)
    present = crops.present(threshold).astype(np.float64)
    return fit_logit_scale(lambda s: region_scores(img, cls, bg, s), present)


def save_weights(model: Any, path: Path) -> None:
    """The model's state dict in fp16 as safetensors (what ``ClipScorer(pretrained=FILE)`` loads)."""
    from safetensors.torch import save_file

    tmp = path.with_name(path.name + ".tmp")
    save_file({k: v.detach().half().contiguous() for k, v in model.state_dict().items()}, str(tmp))
    os.chmod(tmp, 0o666 & ~umask())     # safetensors writes it private; it is an ordinary output
    tmp.replace(path)


def evaluate_weights(weights: Path, cfg: ScorerTrainConfig, shards: list[RenderShard], keep_scene: Callable,
                     frames_per_call: int = 64) -> dict:
    """The held-out report of saved weights, scored through ``ClipScorer`` as a user's weights are:
    every frame of the scenes ``keep_scene(seed)`` accepts, every furniture class as the target."""
    from cerlp_vln.vln.clip_scorer import ClipScorer
    from cerlp_vln.vln.instruction import Target

    scorer = ClipScorer(cfg.model, pretrained=str(weights), prompts=cfg.prompts, device="cpu")
    targets = tuple(Target(c, c) for c in FURNITURE)
    scores, fractions = [], []
    for sh in shards:
        for k0 in range(0, len(sh.rgb), frames_per_call):
            ks = [k for k in range(k0, min(k0 + frames_per_call, len(sh.rgb))) if keep_scene(int(sh.scene_seed[k]))]
            if not ks:
                continue
            per_target = scorer.score_targets([sh.rgb[k] for k in ks], targets)     # [target][frame] RegionScores
            scores.append(np.stack([[rs.scores for rs in frames] for frames in per_target], axis=-1))  # (f, 3, C)
            fractions.append(sh.fractions[ks].astype(np.float32))
    s = np.concatenate(scores).reshape(-1, len(FURNITURE))
    f = np.concatenate(fractions).reshape(-1, len(LABELS))
    region = np.tile(np.arange(3), len(s) // 3)
    report = held_out_report(s, f[:, :len(FURNITURE)] >= cfg.present_fraction, region, cfg.present_fraction)
    report["scorer"] = f"{scorer.name} ({weights.name})"   # the file's name: no path of this machine
    return report
