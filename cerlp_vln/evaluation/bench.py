"""Benchmarks behind ``cerlp-vln bench`` and ``benchmarks/*.py``: each prints a table and its
ratio against a reference implementation timed in the same run. Never used as a pass/fail test."""

from __future__ import annotations

import dataclasses
import math
import statistics
import time

import numpy as np

from cerlp_vln.timing import median_s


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
            fast_s = median_s(lambda: v2s(frames), repeats)
            row = {"case": f"{w}x{h} x{n_cams} cam", "pixels": w * h * n_cams, "tick_ms": fast_s * 1e3}
            if reference:
                t0 = time.perf_counter()
                for c in cams[:n_cams]:
                    visual_to_scan_reference(c, frames[c.name], v2s.grid, v2s.h_min, v2s.h_max)
                ref_s = time.perf_counter() - t0
                row.update(reference_ms=ref_s * 1e3, speedup=ref_s / fast_s)
            rows.append(row)
    return rows


def bench_tick(repeats: int = 30, planner: str = "dwa", width: int = 320, perception: str = "privileged"
               ) -> list[dict]:
    """Per-stage time of ``Navigator.tick`` in a generated room (render outside it): depth with its
    scale correction, visual-to-scan, the local planner towards a goal; one camera and the
    three-camera ring (DMR1). The navigator is the one ``app.assembly`` builds for ``run``.
    ``perception``: ``privileged`` (simulated depth; the oracle scores) or ``learned`` (the shipped
    sim-trained depth model and CLIP scorer). ``scorer_ms`` is one decision's scoring of every
    camera (once a second), ``decision_tick_ms`` a tick that takes one.

    The reference is the 100 ms budget of a 10 Hz tick (the goal: three cameras within 50 ms).
    """
    from cerlp_vln.app.assembly import build_depth, build_navigator
    from cerlp_vln.vln.instruction import Target
    from cerlp_vln.app.episode import render_frames, scaled_embodiment
    from cerlp_vln.app.navigator import TickInput
    from cerlp_vln.embodiment import load_embodiment
    from cerlp_vln.geometry import se2_to_world
    from cerlp_vln.sim.rooms import generate_room
    from cerlp_vln.sim.scene3d import Scene3D

    emb = scaled_embodiment(load_embodiment("dmr1"), width)
    room = generate_room(0, target_class="chair")
    depth = {"privileged": "simulated", "learned": "sim-trained"}[perception]
    corrections = build_depth(emb, depth).corrections   # calibrated once, for all three cameras
    scorer = _bench_scorer(perception, room)
    rows = []
    with Scene3D(room.scene, emb.cameras[0].intrinsics.width, emb.cameras[0].intrinsics.height) as scene:
        for n in (1, 3):
            emb_n = dataclasses.replace(emb, cameras=emb.cameras[:n])
            nav = build_navigator(emb_n, planner, build_depth(emb_n, depth, corrections=corrections))
            nav.set_goal_world(se2_to_world(np.asarray(room.start_pose), np.array([3.0, 0.5])))
            stages: dict[str, list[float]] = {k: [] for k in ("render", "depth", "visual_to_scan", "planner")}
            scoring: list[float] = []
            for k in range(repeats + 3):
                pose = np.array([room.start_pose[0], room.start_pose[1], room.start_pose[2] + 0.05 * k])
                t0 = time.perf_counter()
                # What the episode renders on a control tick: what the navigator reads (depth, here).
                inp = TickInput(0.1 * k, pose, (0.2, 0.0))
                render_frames(scene, tuple(pose), emb_n.cameras, nav.frame_needs(inp.time_s), inp)
                render_ms = (time.perf_counter() - t0) * 1e3
                out = nav.tick(inp)
                views = {c.name: scene.render(tuple(pose), c, segmentation=not scorer.reads_rgb,
                                              rgb=scorer.reads_rgb, depth=False) for c in emb_n.cameras}
                t1 = time.perf_counter()
                scorer.score_targets([v[0] for v in views.values()], (Target("chair", "chair"),),
                                     [v[2] for v in views.values()])
                score_ms = (time.perf_counter() - t1) * 1e3
                if k >= 3:   # warm-up: numba and the planner's first calls
                    stages["render"].append(render_ms)
                    for name in ("depth", "visual_to_scan", "planner"):
                        stages[name].append(out.timings_ms[name])
                    scoring.append(score_ms)
            row = {"case": f"{perception}: {width}x{emb.cameras[0].intrinsics.height} x{n} cam"}
            row.update({f"{k}_ms": statistics.median(v) for k, v in stages.items()})
            row["tick_ms"] = sum(statistics.median(v) for v in stages.values())
            row["scorer_ms"] = statistics.median(scoring)
            row["decision_tick_ms"] = row["tick_ms"] + row["scorer_ms"]
            row["budget_share"] = row["tick_ms"] / 100.0
            rows.append(row)
    return rows


def _bench_scorer(perception: str, room):
    """The scorer of ``perception``: the oracle on the room's segmentation, or the shipped sim-trained CLIP."""
    if perception == "privileged":
        from cerlp_vln.vln.oracle import OracleScorer

        return OracleScorer(dict(enumerate(room.world.labels)))
    from cerlp_vln.vln.clip_scorer import SIM_CLIP_MODEL, ClipScorer

    return ClipScorer(SIM_CLIP_MODEL, pretrained="sim", device="cpu")


def bench_safety(repeats: int = 300, barn_dir: str | None = None) -> list[dict]:
    """The safety layer per tick (smoother + collision monitor on 360 beams, default horizon) on the
    lidar scans of a BARN-like world along DWA's own drive, against the tick of the DWA planner that
    produced the command (the unchecked command costs the planner's tick alone), same run."""
    from cerlp_vln.embodiment import load_embodiment
    from cerlp_vln.geometry import se2_to_base
    from cerlp_vln.planning import PlannerInput, make_planner
    from cerlp_vln.planning.safety import SafetyLayer, load_safety_config
    from cerlp_vln.sim.world2d import procedural
    from cerlp_vln.sim.world2d.world import BatchedWorld

    emb = load_embodiment("jackal")
    spec = procedural.episode("barn_like", 3, 0.6)
    sim = BatchedWorld([spec.world], 1, emb.lidar)
    res = sim.reset([0], 0, spec.start[None], spec.goal[None], emb.body, emb.limits)
    planner = make_planner("dwa")
    layer = SafetyLayer(load_safety_config("default", emb.name, limits=emb.limits), emb.body, emb.limits)
    cases = []
    for _ in range(40):   # the first 4 s of the drive: scans and commands as the layer meets them
        pose = res.pose[0].copy()
        inp = PlannerInput(sim.scan(0), se2_to_base(pose, spec.goal), float(res.velocity[0, 0]),
                           float(res.velocity[0, 1]), emb.body, emb.limits, sim.dt_s, pose)
        cmd = planner.command(inp)
        cases.append((inp, cmd))
        res = sim.step(np.array([cmd[0]]), np.array([cmd[1]]))
    i = [0]

    def one_safety():
        inp, cmd = cases[i[0] % len(cases)]
        i[0] += 1
        layer.filter(cmd, inp.scan, (inp.v_mps, inp.w_radps), 0.0, inp.dt_s)

    def one_planner():
        inp, _ = cases[i[0] % len(cases)]
        i[0] += 1
        planner.command(inp)

    safety_ms = median_s(one_safety, repeats, warmup=5) * 1e3
    planner_ms = median_s(one_planner, max(20, repeats // 10), warmup=2) * 1e3
    return [{"case": "jackal, 360 beams, horizon 1.0 s", "safety_ms": safety_ms, "dwa_tick_ms": planner_ms,
             "share_of_planner": safety_ms / planner_ms}]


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
    if not which or "sim" in which:
        from cerlp_vln.sim.world2d.benchmark import bench_sim, format_result

        print(format_result(bench_sim(steps=50 if quick else 200)))
        print("  (goal: >= 30,000 env-steps/s for 128 envs x 360 beams in BARN worlds)")
    if not which or "tick" in which:
        rows = bench_tick(repeats=10 if quick else 30)
        rows += bench_tick(repeats=10 if quick else 30, perception="learned")
        print_table("one tick, per stage (render, then Navigator.tick: depth + correction, visual-to-scan, DWA "
                    "planner; privileged = simulated depth and the oracle, learned = the sim-trained depth model "
                    "and CLIP scorer; goals: privileged 3 cameras <= 50 ms, learned 3 cameras with a decision "
                    "<= 120 ms; budget_share = tick / 100 ms)", rows)
    if not which or "safety" in which:
        print_table("safety layer per tick (smoother + collision monitor, recovery idle; goal: <= 0.3 ms for 360 "
                    "beams); reference = the DWA tick whose command it checks, same run",
                    bench_safety(repeats=100 if quick else 300))
    if not which or "clip" in which:
        from cerlp_vln.vln.benchmark import bench_clip_decision

        r = bench_clip_decision(repeats=8 if quick else 20)
        print(f"CLIP high-level decision, {r['model']} ({r['label']}), 3 crops of {r['image']} as one batch, "
              f"{r['threads']} threads, load {r['load_1min']:.1f}: cached text {r['cached_ms']['median']:.0f} ms "
              f"(goal <= 150 ms), text recomputed {r['uncached_ms']['median']:.0f} ms "
              f"({r['ratio_uncached_over_cached']:.2f}x)")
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
