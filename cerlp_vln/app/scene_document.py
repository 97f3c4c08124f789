"""The scene an episode ran in, rebuilt from its log's ``scene`` document alone."""

from __future__ import annotations

from cerlp_vln.sim.world_spec import WorldSpec


def world_of_scene_document(doc: dict) -> WorldSpec | None:
    """The labelled world (walls, furniture, clutter) of a logged episode's scene document, or
    None where the document names no generated scene (a rosbag replay) or cannot be rebuilt
    (a damaged log: the picture then shows the path alone).

    The picture's one way to a log's scene: ``sim.scenes.scene_from_document`` (rooms and apartments).
    """
    from cerlp_vln.errors import InputError
    from cerlp_vln.sim.scenes import scene_from_document

    if not doc.get("target") or doc.get("room_seed") is None:
        return None
    try:
        return scene_from_document(doc).world
    except InputError:
        return None
