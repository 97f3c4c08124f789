"""Write ``episode_reference.json``: seeded VLN episodes (outcome, ticks, every pose) that a
speed-up must not move (tests/app/test_episode_reference.py); rewrite it only for a renderer change
that is meant to move them, measured and said.

    PYTHONPATH=. python tests/data/make_episode_reference.py   # on the commit to compare against
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

CASES = [  # (robot, room seed, target, planner): DMR1 has three cameras; seed 1 goes through recoveries
    ("dmr1", 0, "chair", "dwa"),
    ("dmr1", 1, "sofa", "dwa"),
]


def main() -> None:
    from cerlp_vln.app.assembly import sim_navigator, sim_scorer
    from cerlp_vln.app.episode import EpisodeConfig, run_vln_episode, scaled_embodiment
    from cerlp_vln.embodiment import load_embodiment
    from cerlp_vln.vln.config import load_vln_config

    out = Path(__file__).with_name("episode_reference.json")
    commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                            cwd=out.parent).stdout.strip()
    cfg = EpisodeConfig()
    episodes = []
    for robot, seed, target, planner in CASES:
        emb = scaled_embodiment(load_embodiment(robot), cfg.render_width)
        vln_cfg = load_vln_config("paper")   # the reference is the paper's high level
        scorer, _ = sim_scorer("oracle", vln_cfg, None)
        nav, _ = sim_navigator(emb, planner, "simulated", scorer, vln_cfg, safety="default")
        res = run_vln_episode(f"find a {target}", seed, emb, nav, cfg, None, scorer.label)
        episodes.append({"robot": robot, "room_seed": seed, "target": target, "planner": planner,
                         "depth": "simulated", "scorer": "oracle", "safety": "default",
                         "outcome": res.summary.outcome, "steps": res.summary.steps,
                         "poses": res.poses.tolist()})
        print(robot, seed, target, res.summary.outcome, res.summary.steps)
    out.write_text(json.dumps({"commit": commit, "episode_config": cfg.__dict__, "episodes": episodes}) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
