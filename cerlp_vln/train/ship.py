"""Ship a trained policy into the package: ``planning/dclp/weights/dclp.pt`` + ``dclp.json``.

The JSON beside the weights records how they were made: the exact command, the resolved
training config, updates, environment steps, wall time and the held-out procedural scores
of the run (``imitation_summary.json``, ``expert_heldout.json``, ``command_dagger.json``).

    python -m cerlp_vln.train.ship RUN_DIR [--policy policy.pt]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from cerlp_vln.planning.dclp.policy import SHIPPED_WEIGHTS, load_actor, save_policy


def ship(run_dir: str | Path, policy: str = "policy.pt", dest: Path = SHIPPED_WEIGHTS) -> Path:
    run = Path(run_dir)
    actor, cfg, trained = load_actor(run / policy)
    info = dict(trained)
    for name in ("command_dagger.json", "config_dagger.json", "imitation_summary.json", "expert_heldout.json"):
        p = run / name
        if p.is_file():
            info[name.removesuffix(".json")] = json.loads(p.read_text())
    info["source"] = f"{run.name}/{policy}"
    return save_policy(actor, cfg, dest, info)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("run_dir")
    ap.add_argument("--policy", default="policy.pt")
    a = ap.parse_args()
    print(ship(a.run_dir, a.policy))
