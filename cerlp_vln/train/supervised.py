"""The step loop of the perception models' supervised training (``train scorer``, ``train depth``).

One loop for both: a cosine learning rate after a linear warm-up, a batch drawn from a generator
seeded by (seed, step) so that a resumed run draws what the uninterrupted one would have, a
checkpoint every ``checkpoint_every`` steps and at the end of a ``--minutes`` budget, and the
curves in ``metrics.csv``. A checkpoint given to ``--resume`` is untrusted: it is read by
``train.checkpoint.read_checkpoint`` (tensors and plain values only) and must have been written by
the same configuration.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cerlp_vln.errors import InputError
from cerlp_vln.train.metrics import CsvMetrics

CHECKPOINT = "checkpoint.pt"
_KEYS = ("model", "optimizer", "step", "config")


@dataclass(frozen=True)
class Schedule:
    steps: int
    lr: float
    warmup_steps: int
    seed: int
    checkpoint_every: int
    clip_grad_norm: float | None = None     # None: the gradients as they come

    def lr_at(self, step: int) -> float:
        warm = min(1.0, (step + 1) / max(1, self.warmup_steps))
        return self.lr * warm * 0.5 * (1.0 + math.cos(math.pi * step / self.steps))


def resume_step(out: Path, model: Any, opt: Any, config: dict) -> int:
    """Restore ``out/checkpoint.pt`` into ``model`` and ``opt``; its step. Refused (one line, before
    anything is written) when it is no checkpoint of ours or was trained with another config."""
    from cerlp_vln.train.checkpoint import load_module, load_optimizer, read_checkpoint, restore

    path = out / CHECKPOINT
    ck = read_checkpoint(path, _KEYS)
    if ck["config"] != config:
        diff = sorted(k for k in set(config) | set(ck["config"]) if config.get(k) != ck["config"].get(k))
        raise InputError(f"--resume {path}: trained with another configuration ({', '.join(diff)} differ); "
                         "give the same options, or start afresh in another --out")
    where = f"checkpoint {path}"
    restore(where, "model", load_module(model), ck["model"])
    restore(where, "optimizer", load_optimizer(opt), ck["optimizer"])
    step = ck["step"]
    if not isinstance(step, int) or step < 0:
        raise InputError(f"{where}: entry 'step' is not a step count")
    return step


def run_steps(model: Any, opt: Any, loss_of: Callable[[np.random.Generator], Any], sched: Schedule, out: Path,
              config: dict, resume: bool = False, minutes: float | None = None,
              progress: Callable[[dict], None] | None = None, after_step: Callable[[], None] | None = None) -> int:
    """Optimise ``loss_of(rng)`` until ``sched.steps`` (or ``minutes``); returns the step reached."""
    import torch

    step = resume_step(out, model, opt, config) if resume else 0
    metrics = CsvMetrics(out / "metrics.csv", ["loss", "lr", "elapsed_s"], step if resume else None,
                         step_column="step")
    t0 = time.perf_counter()
    model.train()
    try:
        while step < sched.steps:
            if minutes is not None and time.perf_counter() - t0 > 60.0 * minutes:
                break
            lr = sched.lr_at(step)
            for g in opt.param_groups:
                g["lr"] = lr
            loss = loss_of(np.random.default_rng([sched.seed, step]))
            opt.zero_grad(set_to_none=True)
            loss.backward()
            if sched.clip_grad_norm is not None:
                torch.nn.utils.clip_grad_norm_(model.parameters(), sched.clip_grad_norm)
            opt.step()
            if after_step is not None:
                after_step()
            step += 1
            row = {"step": step, "loss": float(loss.detach()), "lr": lr, "elapsed_s": time.perf_counter() - t0}
            metrics.log(step, {k: v for k, v in row.items() if k != "step"})
            if progress:
                progress(row)
            if step % sched.checkpoint_every == 0:
                save_checkpoint(out, model, opt, step, config)
    finally:
        metrics.close()
    save_checkpoint(out, model, opt, step, config)
    model.eval()
    return step


def save_checkpoint(out: Path, model: Any, opt: Any, step: int, config: dict) -> None:
    """``out/checkpoint.pt``, replaced whole (written beside, then renamed)."""
    import torch

    path = out / CHECKPOINT
    tmp = path.with_name(path.name + ".tmp")
    torch.save({"model": model.state_dict(), "optimizer": opt.state_dict(), "step": step, "config": config}, tmp)
    tmp.replace(path)


def plot_loss(metrics_csv: Path, picture: Path, title: str, ylabel: str) -> None:
    """The training loss over steps, with its running mean."""
    import csv

    from cerlp_vln.plots import _pyplot

    with metrics_csv.open(newline="") as f:
        rows = [r for r in csv.DictReader(f) if r.get("loss")]
    step = np.array([float(r["step"]) for r in rows])
    loss = np.array([float(r["loss"]) for r in rows])
    k = max(1, len(loss) // 100)
    smooth = np.convolve(loss, np.ones(k) / k, mode="valid")
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(step, loss, lw=0.5, alpha=0.4, label="loss")
    ax.plot(step[k - 1:], smooth, lw=1.5, label=f"mean of {k}")
    ax.set_xlabel("step")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend()
    fig.tight_layout()
    fig.savefig(picture, dpi=120)
    plt.close(fig)
