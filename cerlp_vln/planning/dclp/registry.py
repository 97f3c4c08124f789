"""Shipped DCLP weights by name, as openai/CLIP resolves its models: ``--planner-set weights=v2``.

Each name is a ``.pt`` in ``weights/`` with its ``.json`` beside it: the network's config, the
file's SHA-256 (checked on every load), how it was trained (command, counters) and its held-out
scores. ``weights=PATH`` still loads a user's own file. Torch-free, so names are checked before
any model loads.
"""

from __future__ import annotations

from pathlib import Path

from cerlp_vln.config import looks_like_path
from cerlp_vln.errors import ConfigError

WEIGHTS_DIR = Path(__file__).resolve().parent / "weights"

# name -> file in WEIGHTS_DIR, with what sets it apart.
REGISTRY: dict[str, tuple[str, str]] = {
    "v1": ("dclp.pt", "the first round: DAgger of the xy-field teacher on procedural worlds, iteration 92"),
    "v2": ("v2.pt", "DAgger of the pose-field teacher on procedural worlds, rooms and apartments, "
                    "lidar and camera scans, iteration 180"),
}
DEFAULT = "v1"


def list_weights() -> list[str]:
    return list(REGISTRY)


def weights_path(name_or_path: str | Path | None, where: str = "--planner-set") -> Path:
    """The file of a registered name (None: the default), or the path of a user's own weights
    (whose loading says if it is missing); a word that is neither is a ConfigError naming
    ``where`` and listing the names."""
    if name_or_path is None:
        name_or_path = DEFAULT
    text = str(name_or_path).strip()
    if text in REGISTRY:
        return WEIGHTS_DIR / REGISTRY[text][0]
    if isinstance(name_or_path, Path) or looks_like_path(text) or text.endswith(".pt") or Path(text).is_file():
        return Path(text)
    raise ConfigError(where, "weights", f"{text!r} is neither a shipped policy ({', '.join(REGISTRY)}) nor a "
                                        ".pt file")
