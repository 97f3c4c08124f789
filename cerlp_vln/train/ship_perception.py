"""Ship a trained perception model into the package's weight registry (``cerlp_vln/weights/``).

    python -m cerlp_vln.train.ship_perception scorer RUN_DIR --command "cerlp-vln train scorer ..."
    python -m cerlp_vln.train.ship_perception depth RUN_DIR --command "cerlp-vln train depth ..."

The weights are copied beside a card (``sim_clip.json``, ``sim_depth.json``) holding the label
every output carries, the SHA-256 of each file (``weights_registry`` checks them on load), the
training command, configuration and data seeds, and the held-out figures of the run.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shutil
from pathlib import Path

from cerlp_vln.fileio import atomic_write_json
from cerlp_vln.vln.clip_scorer import SIM_CLIP_MODEL
from cerlp_vln.weights_registry import WEIGHTS_DIR

LABELS = {"clip": "sim-trained CLIP (ours, trained on this simulator's renders; not OpenAI CLIP)",
          "depth": "sim-trained depth (ours)"}


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def ship(kind: str, run_dir: str | Path, command: str, dest: Path = WEIGHTS_DIR) -> Path:
    """Copy the run's weights into ``dest`` and write their card; returns the card's path."""
    run = Path(run_dir)
    held = json.loads((run / "held_out.json").read_text())
    dest.mkdir(parents=True, exist_ok=True)
    if kind == "scorer":
        shutil.copyfile(run / "sim_clip.safetensors", dest / "sim_clip.safetensors")
        card = {"file": "sim_clip.safetensors", "model": SIM_CLIP_MODEL, "label": LABELS["clip"],
                "sha256": {"sim_clip.safetensors": _sha256(dest / "sim_clip.safetensors")}}
        name = "sim_clip.json"
    elif kind == "depth":
        target = dest / "sim_depth"
        if target.exists():
            shutil.rmtree(target)
        shutil.copytree(run / "sim_depth", target)
        files = sorted(p.name for p in target.iterdir() if p.is_file())
        tc = held["training"]["config"]
        model = (f"U-Net {'-'.join(map(str, tc['widths']))} (ours)" if tc.get("arch", "depth-anything") == "conv"
                 else "depth-anything-v2 (small: 1.2 M parameters, ours)")
        card = {"file": "sim_depth", "model": model, "label": LABELS["depth"], "input_size": tc["input_size"],
                "sha256": {f: _sha256(target / f) for f in files}}
        name = "sim_depth.json"
    else:
        raise ValueError(f"kind must be scorer or depth, got {kind!r}")
    card.update(command=command, training=held.pop("training"), held_out=held)
    return atomic_write_json(dest / name, card)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("kind", choices=["scorer", "depth"])
    ap.add_argument("run_dir")
    ap.add_argument("--command", required=True, help="the training command, as run")
    a = ap.parse_args()
    print(ship(a.kind, a.run_dir, a.command))
