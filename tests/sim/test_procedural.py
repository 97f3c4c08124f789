"""Procedural worlds: reproducible from the seed, start and goal free, difficulty bites."""

from __future__ import annotations

import numpy as np
import pytest

from cerlp_vln.embodiment import Body
from cerlp_vln.sim.world2d import procedural
from cerlp_vln.sim.world2d.reference import footprint_collides_reference

BODY = Body(0.21, 0.21, 0.5, 0.4)


@pytest.mark.parametrize("kind", procedural.KINDS)
def test_seeded_and_start_free(kind):
    a = procedural.episode(kind, seed=5, difficulty=0.7, body=BODY)
    b = procedural.episode(kind, seed=5, difficulty=0.7, body=BODY)
    np.testing.assert_array_equal(a.world.circles, b.world.circles)
    np.testing.assert_array_equal(a.world.boxes, b.world.boxes)
    assert not footprint_collides_reference(a.world, a.start, np.array([0.21, 0.21, 0.5]))


def test_gaps_are_sized_from_the_body():
    # Hard gaps: width + 0.04 m; the wall's cylinder spacing elsewhere (0.02 m) blocks the robot.
    ep = procedural.gaps(seed=1, difficulty=1.0, body=BODY)
    xs = np.sort(ep.world.circles[:, 0])
    free = np.diff(xs) - 2 * 0.1
    assert np.allclose(free[free > 0.1], 0.5 + 0.04)


def test_difficulty_adds_clutter():
    easy = procedural.clutter(seed=2, difficulty=0.0).world.n_objects
    hard = procedural.clutter(seed=2, difficulty=1.0).world.n_objects
    assert hard > easy
