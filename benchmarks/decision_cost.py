"""What one high-level decision's scoring costs per CLIP model (random weights of the real
architecture: the cost of trained ones) for a robot's cameras and the default stop's two crops.

    python benchmarks/decision_cost.py ViT-B-32 MobileCLIP2-S0 [--robot dmr1] [--repeats 5] [--json OUT]

Prints the median wall time of ``ClipScorer.score_targets`` on every camera's image plus the two
crops, as one batch (what ``HighLevelPlanner.step_views`` sends with the default config), after a
warm-up call; torch's threads at their default. Compare it with the decision period (1 s).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from cerlp_vln.app.episode import EpisodeConfig, scaled_embodiment
from cerlp_vln.embodiment import load_embodiment
from cerlp_vln.vln.instruction import Target
from cerlp_vln.vln.scorer import make_scorer


def decision_cost_s(model: str, robot: str = "dmr1", repeats: int = 5) -> dict:
    emb = scaled_embodiment(load_embodiment(robot), EpisodeConfig().render_width)
    k = emb.cameras[0].intrinsics
    images = [np.zeros((k.height, k.width, 3), np.uint8)] * (len(emb.cameras) + 2)
    scorer = make_scorer(f"clip:{model}", random_weights=True)
    target = (Target("chair", "chair"),)
    scorer.score_targets(images, target)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        scorer.score_targets(images, target)
        times.append(time.perf_counter() - t0)
    return {"model": model, "robot": emb.name, "images": len(images), "crops": 3 * len(images),
            "median_s": float(np.median(times)), "label": scorer.label}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("models", nargs="+", help="open_clip model names")
    ap.add_argument("--robot", default="dmr1")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json", help="also write the rows here")
    args = ap.parse_args()
    rows = [decision_cost_s(m, args.robot, args.repeats) for m in args.models]
    for r in rows:
        print(f"{r['label']}: {r['robot']}, {r['images']} images ({r['crops']} crops) per decision: "
              f"{r['median_s']:.2f} s (median of {args.repeats})")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
