"""Timing of one VLN high-level decision (3 region crops through CLIP as one batch + the rules).

Used by ``benchmarks/bench_clip.py`` (and meant for ``cerlp-vln bench``). The reference timed
in the same run is the same decision with the text embeddings recomputed every time (cache
cleared): the ratio is what caching the text side buys. Random weights of the real
architecture (no weights can be downloaded here): the timing is the architecture's; the
scores mean nothing and are not reported. torch's thread count is left at its default.
"""

from __future__ import annotations

import os
import statistics
import time

import numpy as np

from cerlp_vln.embodiment import load_embodiment
from cerlp_vln.vln.config import VlnConfig
from cerlp_vln.vln.high_level import HighLevelPlanner
from cerlp_vln.vln.scorer import make_scorer

GOAL_MS = 150.0


def _time(planner: HighLevelPlanner, rgb: np.ndarray, pose: np.ndarray, repeats: int, clear: bool) -> list[float]:
    out = []
    for _ in range(repeats):
        if clear:
            planner.scorer.clear_cache()
        t0 = time.perf_counter()
        planner.step(rgb, pose)
        out.append(1e3 * (time.perf_counter() - t0))
    return out


def bench_clip_decision(model_name: str = "ViT-B-32", repeats: int = 20, robot: str = "jackal",
                        seed: int = 0, device: str = "auto", threads: int | None = None) -> dict:
    """Median / p90 ms of one decision, cached vs recomputed text, and the cached breakdown.

    The two cases are interleaved (one recomputed decision after every four cached ones), so a
    change of machine load during the run shifts both and the ratio stays fair. ``threads``
    None leaves torch's thread count at its default.
    """
    import torch  # only for the thread count (the scorer imports it anyway)

    if threads is not None:
        torch.set_num_threads(threads)

    cam = load_embodiment(robot).cameras[0]
    scorer = make_scorer(f"clip:{model_name}", random_weights=True, seed=seed, device=device)
    planner = HighLevelPlanner(VlnConfig(scorer=f"clip:{model_name}"), cam, scorer)
    planner.set_instruction("find a chair")
    rgb = np.random.default_rng(seed).integers(0, 256, (cam.intrinsics.height, cam.intrinsics.width, 3), np.uint8)
    pose = np.zeros(3)
    _time(planner, rgb, pose, 2, clear=False)                      # warm-up (allocator, first-call paths)
    cached: list[float] = []
    uncached: list[float] = []
    parts: dict[str, list[float]] = {}
    for i in range(max(4, repeats)):
        cached += _time(planner, rgb, pose, 1, clear=False)
        for k, v in scorer.last_timing_ms.items():
            parts.setdefault(k, []).append(v)
        if i % 4 == 3:
            uncached += _time(planner, rgb, pose, 1, clear=True)
    return {"model": model_name, "label": scorer.label, "device": scorer.device, "precision": scorer.precision,
            "threads": torch.get_num_threads(), "cpus": os.cpu_count(),
            "load_1min": os.getloadavg()[0],   # other processes inflate the figures: say so
            "image": f"{rgb.shape[1]}x{rgb.shape[0]} ({robot} {cam.name})",
            "cached_ms": _stats(cached), "uncached_ms": _stats(uncached),
            "cached_parts_ms": {k: statistics.median(v) for k, v in parts.items()},
            "ratio_uncached_over_cached": statistics.median(uncached) / statistics.median(cached)}


def _stats(ms: list[float]) -> dict:
    s = sorted(ms)
    return {"median": statistics.median(s), "p90": s[min(len(s) - 1, int(0.9 * len(s)))], "n": len(s)}
