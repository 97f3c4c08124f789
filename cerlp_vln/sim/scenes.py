"""The one entry point for generated scenes: a kind (room | apartment), a seed, options.

``generate_scene(kind, seed, target_class, **options)`` makes a ``Room`` (one room or an
apartment; ``sim/rooms.py``, ``sim/apartments.py``); ``SceneConfig`` is the same as a frozen
dataclass, read from a scene YAML by ``load_scene_config``; ``scene_document`` is what an
episode logs (the "scene" document of its recording) and ``scene_from_document`` rebuilds the
scene from it alone, for replay, pictures and ``eval vln --logs``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from cerlp_vln.errors import ConfigError, InputError
from cerlp_vln.sim.looks import APPEARANCES
from cerlp_vln.sim.rooms import Room

SCENE_KINDS = ("room", "apartment")
DOOR_WIDTH_RANGE_M = (0.3, 2.0)   # narrower than any body; wider than a 3 m room keeps with its jambs
_APARTMENT_ONLY = ("rooms", "door_width_m")


@dataclass(frozen=True)
class SceneConfig:
    """A scene file (``--scene FILE``): what to generate. The seed fixes the whole scene."""

    kind: str = "room"                        # room | apartment
    seed: int = field(default=0, metadata={"min": 0})
    appearance: str = "varied"                # varied (colours, textures, lights from the seed) | fixed
    rooms: int | None = field(default=None, metadata={"min": 2, "max": 4})   # apartment: None = from the seed
    door_width_m: float | None = None         # apartment: None = the widest shipped robot + margins

    def options(self) -> dict:
        """The keyword arguments of ``generate_scene`` beyond (kind, seed, target)."""
        out: dict = {"appearance": self.appearance}
        if self.kind == "apartment":
            out.update(rooms=self.rooms, door_width_m=self.door_width_m)
        return out


def generate_scene(kind: str, seed: int, target_class: str | None = None, *, appearance: str = "varied",
                   rooms: int | None = None, door_width_m: float | None = None,
                   body_width_m: float | None = None) -> Room:
    """A generated scene of ``kind`` holding ``target_class`` (None: any furniture).

    ``body_width_m`` (apartments, when ``door_width_m`` is None): a robot wider than every
    shipped one gets doors sized for itself. Rooms take only ``appearance``.
    """
    if kind not in SCENE_KINDS:
        raise InputError(f"scene kind {kind!r}: not one of {', '.join(SCENE_KINDS)}")
    if appearance not in APPEARANCES:
        raise InputError(f"scene appearance {appearance!r}: not one of {', '.join(APPEARANCES)}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError(f"scene seed {seed!r}: must be an integer >= 0")
    if kind == "room":
        if rooms is not None or door_width_m is not None:
            raise InputError("a scene of kind 'room' takes no rooms or door_width_m (those are kind: apartment's)")
        from cerlp_vln.sim.rooms import generate_room

        return generate_room(seed, target_class, appearance=appearance)
    from cerlp_vln.sim.apartments import generate_apartment

    if door_width_m is not None and not (isinstance(door_width_m, (int, float)) and not isinstance(door_width_m, bool)
                                         and DOOR_WIDTH_RANGE_M[0] <= door_width_m <= DOOR_WIDTH_RANGE_M[1]):
        raise InputError(f"apartment door_width_m {door_width_m!r}: must be a number within "
                         f"{DOOR_WIDTH_RANGE_M[0]}-{DOOR_WIDTH_RANGE_M[1]} m")
    return generate_apartment(seed, target_class, rooms, door_width_m, body_width_m, appearance)


def generate(cfg: SceneConfig, target_class: str | None = None, body_width_m: float | None = None) -> Room:
    """``generate_scene`` of a ``SceneConfig``."""
    kw = cfg.options()
    if cfg.kind == "apartment":
        kw["body_width_m"] = body_width_m
    return generate_scene(cfg.kind, cfg.seed, target_class, **kw)


def check_scene_config(cfg: SceneConfig, source: str) -> SceneConfig:
    """Refuse what the dataclass cannot say about itself, naming ``source`` and the key."""
    if cfg.kind not in SCENE_KINDS:
        raise ConfigError(source, "kind", f"must be one of {', '.join(SCENE_KINDS)}, got {cfg.kind!r}")
    if cfg.appearance not in APPEARANCES:
        raise ConfigError(source, "appearance", f"must be one of {', '.join(APPEARANCES)}, got {cfg.appearance!r}")
    if cfg.kind == "room":
        for key in _APARTMENT_ONLY:
            if getattr(cfg, key) is not None:
                raise ConfigError(source, key, "only a scene of kind: apartment takes it")
    w = cfg.door_width_m
    if w is not None and not (math.isfinite(w) and DOOR_WIDTH_RANGE_M[0] <= w <= DOOR_WIDTH_RANGE_M[1]):
        raise ConfigError(source, "door_width_m", f"must be within {DOOR_WIDTH_RANGE_M[0]}-{DOOR_WIDTH_RANGE_M[1]} m, "
                                                  f"got {w}")
    return cfg


def check_body_fits(cfg: SceneConfig, body_width_m: float, robot: str, source: str) -> None:
    """A set ``door_width_m`` must let the robot leave its room (a ConfigError naming ``source``)."""
    if cfg.door_width_m is not None and cfg.door_width_m < body_width_m:
        raise ConfigError(source, "door_width_m", f"{cfg.door_width_m:g} m is narrower than robot {robot} "
                                                  f"({body_width_m:g} m wide), which could not leave its room")


def load_scene_config(path: str | Path) -> SceneConfig:
    """A scene YAML (``kind``, ``seed``, ``appearance``, ``rooms``, ``door_width_m``), strictly."""
    from cerlp_vln.config import from_dict, load_yaml

    return check_scene_config(from_dict(SceneConfig, load_yaml(path), str(path)), str(path))


def scene_document(room: Room, target_class: str | None) -> dict:
    """What an episode logs about its scene: enough for ``scene_from_document`` to rebuild it."""
    return {"kind": room.kind, "room_seed": room.seed, "target": target_class, **room.options,
            "start_room": room.start_room, "target_rooms": list(room.target_rooms),
            "segment_classes": dict(enumerate(room.world.labels)), "start_pose": list(room.start_pose)}


def scene_from_document(doc: dict, source: str = "scene document") -> Room:
    """The scene an episode ran in, from its logged "scene" document (logs from before scene
    kinds existed are rooms in the fixed look). A damaged document is an InputError naming ``source``."""
    if not isinstance(doc, dict):
        raise InputError(f"{source}: the scene document is not a mapping")
    kind = doc.get("kind", "room")
    seed, target = doc.get("room_seed"), doc.get("target")
    if kind not in SCENE_KINDS:
        raise InputError(f"{source}: its scene document names kind {kind!r} (known: {', '.join(SCENE_KINDS)})")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0 or not (target is None or isinstance(target, str)):
        raise InputError(f"{source}: its scene document is damaged (room_seed {seed!r}, target {target!r})")
    opts = {"appearance": doc.get("appearance", "fixed")}
    if kind == "apartment":
        opts.update(rooms=doc.get("rooms"), door_width_m=doc.get("door_width_m"))
    try:
        room = generate_scene(kind, seed, target, **opts)
    except InputError as exc:
        raise InputError(f"{source}: its scene document cannot be rebuilt: {exc}") from None
    start = doc.get("start_pose")
    if start is not None and [round(float(v), 6) for v in start] != [round(v, 6) for v in room.start_pose]:
        raise InputError(f"{source}: the scene rebuilt from its document starts at {room.start_pose}, the log at "
                         f"{tuple(start)} (logged by another version of the scene generator?)")
    return room
