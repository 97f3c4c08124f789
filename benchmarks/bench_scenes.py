"""Apartments against rooms, timed in the same run: generation, rendering per camera, and (with
``--episodes``) one VLN episode of each; plus a table of apartments (no pictures).

Run: python benchmarks/bench_scenes.py [--apartments 10] [--episodes] [--vln-config look_around]
The reference of every ratio is the single room in the look it had before looks were varied
(``appearance: fixed``), measured in the same process.
"""

from __future__ import annotations

import argparse
import statistics
import time


def bench_generation(seeds: range) -> list[dict]:
    from cerlp_vln.sim.scenes import generate_scene

    generate_scene("apartment", 0, "chair")       # numba's grid search and the robot configs, loaded once
    rows = []
    for kind, appearance in (("room", "fixed"), ("room", "varied"), ("apartment", "varied")):
        times = []
        for s in seeds:
            t0 = time.perf_counter()
            generate_scene(kind, s, "chair", appearance=appearance)
            times.append(time.perf_counter() - t0)
        rows.append({"case": f"generate {kind} ({appearance})", "ms": 1e3 * statistics.median(times)})
    return rows


def bench_render(seeds: range, repeats: int = 10) -> list[dict]:
    from cerlp_vln.app.episode import scaled_embodiment
    from cerlp_vln.embodiment import load_embodiment
    from cerlp_vln.sim.scene3d import Scene3D
    from cerlp_vln.sim.scenes import generate_scene
    from cerlp_vln.timing import median_s

    emb = scaled_embodiment(load_embodiment("dmr1"), 320)
    rows = []
    for kind, appearance in (("room", "fixed"), ("room", "varied"), ("apartment", "varied")):
        per_cam = []
        for s in seeds:
            room = generate_scene(kind, s, "chair", appearance=appearance)
            with Scene3D(room.scene, 320, 240) as scene:
                per_cam.append(median_s(lambda: scene.render_cameras(room.start_pose, emb.cameras), repeats)
                               / len(emb.cameras))
        rows.append({"case": f"render {kind} ({appearance}), per DMR1 camera at 320 px",
                     "ms": 1e3 * statistics.median(per_cam)})
    return rows


def bench_episodes(vln_config: str, seed: int = 0, max_time_s: float = 90.0) -> list[dict]:
    from cerlp_vln.app.assembly import sim_navigator, sim_scorer
    from cerlp_vln.app.episode import EpisodeConfig, run_vln_episode, scaled_embodiment
    from cerlp_vln.embodiment import load_embodiment
    from cerlp_vln.sim.scenes import SceneConfig
    from cerlp_vln.vln.config import load_vln_config

    cfg = EpisodeConfig(max_time_s=max_time_s)
    emb = scaled_embodiment(load_embodiment("dmr1"), cfg.render_width)
    vln = load_vln_config(vln_config)
    scorer, _ = sim_scorer("oracle", vln, None)
    nav, _ = sim_navigator(emb, "dclp", "simulated", scorer, vln, safety="default")   # as `run` does
    rows = []
    # The room first and again last: the first episode of a process also pays for warm-up.
    for scene in (SceneConfig(kind="room", seed=seed), SceneConfig(kind="apartment", seed=seed),
                  SceneConfig(kind="room", seed=seed)):
        nav.reset()
        res = run_vln_episode("find a chair", scene, emb, nav, cfg, None, scorer.label)
        s = res.summary
        rows.append({"case": f"episode {scene.kind} {seed} ({vln_config}, dclp + safety, oracle): {s.outcome}",
                     "ms": 1e3 * res.wall_time_s / s.steps, "wall_s": res.wall_time_s, "sim_s": s.sim_time_s})
    return rows


def apartments_table(n: int) -> str:
    from cerlp_vln.evaluation.vln import TARGETS
    from cerlp_vln.sim.scenes import generate_scene

    lines = [f"{'seed':>4} {'target':<13} {'size m':>10} {'area m2':>8} {'rooms':>5} {'doors':>5} "
             f"{'door m':>6} {'objects':>7} {'start':>5} {'target in':>9} {'elsewhere':>9}"]
    for s in range(n):
        target = TARGETS[s % len(TARGETS)]           # what eval vln --scene-kind apartment asks for
        a = generate_scene("apartment", s, target)
        objects = sum(lab != "wall" for lab in a.world.labels)
        lines.append(f"{s:>4} {target:<13} {a.size_m[0]:>4.1f}x{a.size_m[1]:<4.1f} {a.size_m[0] * a.size_m[1]:>8.1f} "
                     f"{len(a.outlines):>5} {len(a.doorways):>5} {a.options['door_width_m']:>6.2f} {objects:>7} "
                     f"{a.start_room:>5} {','.join(map(str, a.target_rooms)):>9} "
                     f"{'yes' if a.start_room not in a.target_rooms else 'no':>9}")
    return "\n".join(lines)


def _print(rows: list[dict], title: str) -> None:
    ref = rows[0]["ms"]
    print(title)
    for r in rows:
        extra = f"  ({r['wall_s']:.1f} s wall for {r['sim_s']:.1f} s simulated)" if "wall_s" in r else ""
        print(f"  {r['case']:<72} {r['ms']:>8.2f} ms  x{r['ms'] / ref:.2f}{extra}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--apartments", type=int, default=10, help="apartments in the table (seeds 0..N-1)")
    p.add_argument("--episodes", action="store_true", help="also one VLN episode in a room and in an apartment")
    p.add_argument("--vln-config", default="look_around")
    p.add_argument("--max-time", type=float, default=90.0, help="simulated seconds per episode")
    args = p.parse_args()
    print(apartments_table(args.apartments))
    _print(bench_generation(range(10)), "\ngeneration, median of seeds 0-9 (ratio: against the fixed-look room)")
    _print(bench_render(range(4)), "\nrendering RGB + depth + ids, median of seeds 0-3 (ratio: against the fixed-look room)")
    if args.episodes:
        _print(bench_episodes(args.vln_config, max_time_s=args.max_time), "\none episode each, wall time per 0.1 s tick (ratio: against the room)")


if __name__ == "__main__":
    main()
