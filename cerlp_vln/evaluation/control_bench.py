"""``cerlp-vln bench control``: the control loop's period with the high level in it (lockstep)
and beside it (async, ``app/decision_worker.py``), in real time on the simulator's frames.

The navigator ``run`` builds drives DMR1 through room 72 at 10 Hz of wall time: each period the
cameras render what the tick reads, the tick runs, and the robot moves by its command (a unicycle
step; no collision). The period is the wall time from one command to the next; a tick that takes
longer than 100 ms stretches it, which is what a robot's base sees. The two modes run one after
the other on the same frames source, so their figures compare on this machine and its load.
"""

from __future__ import annotations

import math
import time

import numpy as np

PERIOD_S = 0.1


def _percentiles(values_ms: list[float]) -> dict[str, float]:
    if not values_ms:
        return {"p50": math.nan, "p99": math.nan, "max": math.nan, "n": 0}
    a = np.asarray(values_ms, dtype=float)
    return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)), "max": float(a.max()),
            "n": int(a.size)}


def _drive(nav, scene, emb, start_pose, seconds: float) -> dict:
    """``seconds`` of the 10 Hz loop; the periods between commands and the decisions' latencies (ms)."""
    from cerlp_vln.app.episode import render_frames
    from cerlp_vln.app.navigator import TickInput

    pose, vel = np.asarray(start_pose, dtype=float).copy(), (0.0, 0.0)
    periods, latencies = [], []
    t0 = time.monotonic()
    last = None
    k = 0
    while (now := time.monotonic()) - t0 < seconds:
        wait = t0 + k * PERIOD_S - now
        if wait > 0:
            time.sleep(wait)
        t = time.monotonic() - t0
        inp = TickInput(t, pose.copy(), vel)
        render_frames(scene, tuple(pose), emb.cameras, nav.frame_needs(t), inp)
        out = nav.tick(inp)
        done = time.monotonic()
        if last is not None:
            periods.append(1e3 * (done - last))
        last = done
        if out.decision_age_s is not None:                  # async: from its frames to its effect
            latencies.append(1e3 * out.decision_age_s)
        elif out.high_level is not None and nav.worker is None:   # lockstep: inside the tick
            latencies.append(out.timings_ms.get("high_level", math.nan))
        v, w = out.cmd
        pose = pose + np.array([v * math.cos(pose[2]), v * math.sin(pose[2]), w]) * PERIOD_S
        vel = (v, w)
        k = max(k + 1, int((time.monotonic() - t0) / PERIOD_S))   # late: the next period starts now
    return {"period_ms": _percentiles(periods), "decision_latency_ms": _percentiles(latencies)}


def bench_control(scorer_name: str = "oracle", clip_weights: str | None = None, seconds: float = 20.0,
                  robot: str = "dmr1") -> dict:
    """The loop in both modes; ``period_*`` and ``decision_latency_*`` keys are the async mode's."""
    from cerlp_vln.app.assembly import sim_navigator, sim_scorer
    from cerlp_vln.app.decision_worker import DecisionWorker
    from cerlp_vln.app.episode import EpisodeConfig, scaled_embodiment
    from cerlp_vln.app.navigator import DecisionTiming
    from cerlp_vln.embodiment import load_embodiment
    from cerlp_vln.sim.rooms import generate_room
    from cerlp_vln.sim.scene3d import Scene3D
    from cerlp_vln.vln.config import load_vln_config

    emb = scaled_embodiment(load_embodiment(robot), EpisodeConfig().render_width)
    vln_cfg = load_vln_config("default")
    scorer, note = sim_scorer(scorer_name, vln_cfg, clip_weights)
    room = generate_room(72, "chair")
    out: dict = {"robot": emb.name, "scorer": scorer.label, "note": note, "seconds": seconds}
    with Scene3D(room.scene, max(c.intrinsics.width for c in emb.cameras),
                 max(c.intrinsics.height for c in emb.cameras)) as scene:
        for mode in ("lockstep", "async"):
            nav, _ = sim_navigator(emb, "dclp", "simulated", scorer, vln_cfg, safety="default",
                                   decisions=DecisionTiming(mode))
            if mode == "async":      # the worker needs the high level sim_navigator built
                nav.worker = DecisionWorker(nav.high_level)
            if hasattr(scorer, "set_scene"):
                scorer.set_scene(dict(enumerate(room.world.labels)))
            nav.set_instruction("find a chair")
            try:
                out[mode] = _drive(nav, scene, emb, room.start_pose, seconds)
            finally:
                if nav.worker is not None:
                    nav.worker.close()
    a = out["async"]
    out.update(period_p50_ms=a["period_ms"]["p50"], period_p99_ms=a["period_ms"]["p99"],
               period_max_ms=a["period_ms"]["max"], decision_latency_p50_ms=a["decision_latency_ms"]["p50"],
               decision_latency_p99_ms=a["decision_latency_ms"]["p99"])
    return out


def format_control(r: dict) -> str:
    lines = [f"control loop at 10 Hz, {r['robot']}, scorer {r['scorer']}, {r['seconds']:g} s per mode"
             + (f" [{r['note']}]" if r["note"] else ""),
             f"  {'mode':<10} {'period p50':>11} {'p99':>8} {'max':>8}   {'decision p50':>13} {'p99':>8}  (ms)"]
    for mode in ("lockstep", "async"):
        p, d = r[mode]["period_ms"], r[mode]["decision_latency_ms"]
        lines.append(f"  {mode:<10} {p['p50']:>11.1f} {p['p99']:>8.1f} {p['max']:>8.1f}   {d['p50']:>13.1f} "
                     f"{d['p99']:>8.1f}")
    lines.append("  (goals with async: period p99 <= 120 ms and max <= 200 ms with ViT-B-32, p99 <= 110 ms "
                 "with the oracle)")
    return "\n".join(lines)
