"""The privileged expert's success on a fixed held-out seeded set, per world family.

The expert (``train.expert``) is the student's ceiling under DAgger. Each family is run as its own
set of ``--episodes`` seeded episodes (seed 7,000,000, the imitation's held-out seed; furnished
rooms from seeds 10000+, never the evaluations' 0-299) in the last curriculum stage (full bodies,
limits and difficulty) unless ``--stage`` says otherwise. BARN-like worlds come from the procedural
generator, never from BARN itself.

    python benchmarks/eval_expert.py --field xy --margin 0.03                       # the shipped teacher
    python benchmarks/eval_expert.py --field pose --margin 0.08 --holds 3,6,10      # the fixed one
    python benchmarks/eval_expert.py --field dwa --sensors v2                         # DWA on the student's scans
"""

from __future__ import annotations

import argparse
import json
import time

from cerlp_vln.train.curriculum import load_curriculum
from cerlp_vln.train.rollout import evaluate


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kinds", default="barn_like,clutter,corridor,gaps,rooms")
    ap.add_argument("--episodes", type=int, default=64)
    ap.add_argument("--field", choices=["xy", "pose", "dwa"], default="pose")
    ap.add_argument("--margin", type=float, default=0.08)
    ap.add_argument("--holds", default="3,6,10", help="shorter holds (steps), comma-separated; '' for none")
    ap.add_argument("--stage", type=int, default=-1, help="curriculum stage index (default: the last)")
    ap.add_argument("--seed", type=int, default=7_000_000)
    ap.add_argument("--filter", choices=["xy", "pose"], default=None,
                    help="the field that decides which episodes are feasible (default: the expert's own); "
                         "xy with --field pose: the pose expert on the shipped teacher's very episodes")
    ap.add_argument("--sensors", choices=["lidar", "v2"], default="lidar",
                    help="the scans the episodes give: the lidar, or the v2 recipe's camera mix (the DWA teacher sees them)")
    ap.add_argument("--json", default=None, help="append one JSON line per family here")
    a = ap.parse_args()
    stage = load_curriculum().stages[a.stage]
    holds = tuple(int(x) for x in a.holds.split(",") if x)
    sensors = {}
    if a.sensors == "v2":
        from cerlp_vln.train.config import load_train_config

        sensors = {"sensors": load_train_config("configs/train/dclp_v2.yaml").imitation.sensors}
    for kind in a.kinds.split(","):
        t0 = time.perf_counter()
        r = evaluate(lambda env, _obs: env.expert_actions(), stage, a.episodes, a.seed, kinds={kind: 1.0},
                     margin_m=a.margin, expert_field=a.field, expert_holds=holds, episode_filter=a.filter, **sensors)
        row = {"kind": kind, "field": a.field, "sensors": a.sensors, "filter": a.filter or a.field, "margin_m": a.margin, "holds": list(holds), "stage": stage.name,
               "episodes": a.episodes, "seed": a.seed, **r, "wall_s": round(time.perf_counter() - t0, 1)}
        print(f"{kind:10s} field={a.field} filter={a.filter or a.field} margin={a.margin} holds={list(holds)}  SR {r['success']:.1%}  "
              f"CR {r['collision']:.1%}  TO {r['timeout']:.1%}  mean length {r['length']:.0f} steps  "
              f"({row['wall_s']:.0f} s)", flush=True)
        if a.json:
            with open(a.json, "a") as f:
                f.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    main()
