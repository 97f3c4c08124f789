"""The scene an episode ran in, rebuilt from its log's ``scene`` document alone."""

from __future__ import annotations

from cerlp_vln.sim.world_spec import WorldSpec


def world_of_scene_document(doc: dict) -> WorldSpec | None:
    """The labelled world (walls, furniture, clutter) of a logged episode's scene document, or
    None where the document names no generated scene (a rosbag replay, a damaged log).

    The one place a log's scene is rebuilt (the picture, ``eval vln --logs``); the seed and the
    target class fix a room (``sim.rooms.generate_room``).
    """
    from cerlp_vln.sim.rooms import FURNITURE, generate_room

    seed, target = doc.get("room_seed"), doc.get("target")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0 or target not in FURNITURE:
        return None
    return generate_room(seed, target_class=target).world
