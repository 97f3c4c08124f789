"""Shipped perception weights by name, as openai/CLIP resolves its models: ``--clip-weights sim``,
``--depth sim-trained``.

Each name is a file (CLIP: an open_clip safetensors checkpoint) or folder (depth: a transformers
checkpoint folder) in ``cerlp_vln/weights/``, with a ``<name>.json`` card beside it: the
architecture, the SHA-256 of every file (checked before it loads), the label every output carries,
how it was trained (command, data seeds) and its held-out figures. Torch-free, so a name is
resolved and checked before any model loads. The planner's weights have their own registry
(``planning/dclp/registry.py``).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

from cerlp_vln.errors import CerlpError

WEIGHTS_DIR = Path(__file__).resolve().parent / "weights"
MAX_CARD_BYTES = 1024 ** 2


@dataclass(frozen=True)
class ShippedWeights:
    """A registered name: what it is, where its files are, what to call it."""

    name: str
    kind: str            # "clip" | "depth"
    path: Path           # the checkpoint file (clip) or folder (depth)
    model: str           # clip: the open_clip model; depth: the architecture's name
    label: str           # printed with every figure and written in every JSON made with it
    card: dict           # the whole card (training command, data seeds, held-out figures)

    def check(self) -> None:
        """The files are the ones the card names, byte for byte (a damaged copy fails here)."""
        for rel, digest in self.card.get("sha256", {}).items():
            f = self.path / rel if self.path.is_dir() else self.path.parent / rel
            if not f.is_file():
                raise CerlpError(f"shipped weights {self.name!r}: {f} is missing (a broken install?)")
            h = hashlib.sha256()
            with f.open("rb") as fh:
                for block in iter(lambda: fh.read(1 << 20), b""):
                    h.update(block)
            if h.hexdigest() != digest:
                raise CerlpError(f"shipped weights {self.name!r}: {f} does not match its checksum "
                                 f"in {WEIGHTS_DIR / (self.name + '.json')} (damaged or replaced)")


# name -> (kind, card file) of what is shipped
REGISTRY = {"sim": ("clip", "sim_clip.json"), "sim-trained": ("depth", "sim_depth.json")}


def registered(kind: str) -> list[str]:
    return [n for n, (k, _) in REGISTRY.items() if k == kind]


def shipped(name: str, kind: str) -> ShippedWeights | None:
    """The registered weights ``name`` of ``kind`` (None: not a registered name of that kind).
    A registered name whose card or files are missing is an error saying so."""
    entry = REGISTRY.get(name)
    if entry is None or entry[0] != kind:
        return None
    card_path = WEIGHTS_DIR / entry[1]
    if not card_path.is_file():
        raise CerlpError(f"shipped weights {name!r} are not in this install ({card_path} is missing)")
    if card_path.stat().st_size > MAX_CARD_BYTES:
        raise CerlpError(f"{card_path}: {card_path.stat().st_size:,} bytes, not a weights card")
    try:
        card = json.loads(card_path.read_bytes())
        w = ShippedWeights(name, kind, WEIGHTS_DIR / card["file"], str(card["model"]), str(card["label"]), card)
    except (ValueError, KeyError, TypeError) as exc:
        raise CerlpError(f"{card_path}: not a weights card ({exc})") from None
    if Path(card["file"]).name != card["file"]:
        raise CerlpError(f"{card_path}: key 'file' must name a file in {WEIGHTS_DIR}")
    return w
