"""Benchmarks behind ``cerlp-vln bench`` and ``benchmarks/*.py``: each prints a table and its
ratio against a reference implementation timed in the same run. Never used as a pass/fail test."""

from __future__ import annotations

import dataclasses
import math
import statistics
import time
from typing import Callable

import numpy as np


def _median_s(fn: Callable[[], object], repeats: int, warmup: int = 3) -> float:
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def bench_visual_to_scan(repeats: int = 200, reference: bool = True) -> list[dict]:
    """Visual-to-scan per tick at 320x240 and 640x480, one camera and the three-camera ring (DMR1).

    The reference is Alg. 2 written literally (a Python loop over pixels), timed once per case.
    """
    from cerlp_vln.embodiment import load_embodiment
    from cerlp_vln.perception.synthetic_scenes import Box, render_depth
    from cerlp_vln.perception.visual_to_scan import VisualToScan, visual_to_scan_reference

    emb = load_embodiment("dmr1")
    room = [Box(2.0, 2.2, -5, 5, 0, 2), Box(-2.6, -2.4, -5, 5, 0, 2), Box(-5, 5, 1.8, 2.0, 0, 2),
            Box(-5, 5, -2.3, -2.1, 0, 2), Box(0.8, 1.2, -0.5, 0.1, 0, 0.7), Box(-1.5, -1.0, 0.6, 1.2, 0.0, 0.4)]
    rows = []
    for w, h in [(320, 240), (640, 480)]:
        cams = [dataclasses.replace(c, intrinsics=c.intrinsics.scaled(w, h)) for c in emb.cameras]
        depths = {c.name: render_depth(c, room) for c in cams}
        emb_wh = dataclasses.replace(emb, cameras=tuple(cams))
        v2s = VisualToScan(emb_wh)
        for n_cams in (1, 3):
            frames = {c.name: depths[c.name] for c in cams[:n_cams]}
            fast_s = _median_s(lambda: v2s(frames), repeats)
            row = {"case": f"{w}x{h} x{n_cams} cam", "pixels": w * h * n_cams, "tick_ms": fast_s * 1e3}
            if reference:
                t0 = time.perf_counter()
                for c in cams[:n_cams]:
                    visual_to_scan_reference(c, frames[c.name], v2s.grid, v2s.h_min, v2s.h_max)
                ref_s = time.perf_counter() - t0
                row.update(reference_ms=ref_s * 1e3, speedup=ref_s / fast_s)
            rows.append(row)
    return rows


def print_table(title: str, rows: list[dict]) -> None:
    print(title)
    if not rows:
        return
    keys = list(rows[0])
    print("  " + "  ".join(f"{k:>14}" for k in keys))
    for r in rows:
        cells = []
        for k in keys:
            v = r.get(k, "")
            cells.append(f"{v:>14.3f}" if isinstance(v, float) else f"{v!s:>14}")
        print("  " + "  ".join(cells))


def run_all(which: list[str] | None = None, quick: bool = False) -> None:
    import os

    print(f"cerlp-vln bench on {os.cpu_count()} CPU(s); numba kernels run single-threaded")
    if not which or "render" in which:
        from cerlp_vln.sim.render_bench import bench_render

        print_table("render per camera, RGB + metric depth + object ids (DMR1 cameras, a generated room); "
                    "reference = mujoco.Renderer, three passes", bench_render(repeats=10 if quick else 30))
    if not which or "visual_to_scan" in which:
        rows = bench_visual_to_scan(repeats=50 if quick else 200)
        print_table("visual-to-scan, one tick (goal: <= 0.5 ms per 320x240 frame, one core); "
                    "reference = Alg. 2 as a per-pixel Python loop", rows)
        one = next(r for r in rows if r["case"] == "320x240 x1 cam")
        print(f"  -> 320x240, one camera: {one['tick_ms']:.3f} ms per frame "
              f"({'meets' if one['tick_ms'] <= 0.5 else 'misses'} the 0.5 ms goal), "
              f"{one.get('speedup', math.nan):.0f}x the literal loop")
