"""How people who yield behave, in numbers (``sim.pedestrians`` moves them; kept apart so that the
CLI can name them in its help without importing numba).

A yielding person waits while its next step would bring it within ``YIELD_GAP_M`` of a robot;
after ``PATIENCE_S`` of waiting it gives way, walking back the way it came for ``BACK_OFF_S``.
"""

from __future__ import annotations

from cerlp_vln.errors import InputError

BEHAVIOURS = ("blind", "yielding")   # Pedestrian.yields False / True
YIELD_GAP_M = 0.25         # a yielding person keeps this far from a robot's footprint
PATIENCE_S = 3.0           # ... waits this long for it in a row ...
BACK_OFF_S = 2.0           # ... then walks back the way it came this long, making room


def check_behaviour(behaviour: str, where: str = "--pedestrian-behaviour") -> str:
    """``behaviour`` if it is one of ``BEHAVIOURS``, else an ``InputError`` naming ``where``."""
    if behaviour not in BEHAVIOURS:
        raise InputError(f"{where} {behaviour!r}: not one of {', '.join(BEHAVIOURS)}")
    return behaviour
