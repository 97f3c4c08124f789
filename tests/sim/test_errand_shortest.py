"""The shortest path of an errand: through each goal region in order, worked by hand in an empty room."""

import math

import numpy as np
import pytest

from cerlp_vln.sim.shortest_path import errand_shortest_m, shortest_path_m
from cerlp_vln.sim.world_spec import WorldSpec

# An empty 10 m x 2 m room (its walls as four thin boxes).
ROOM = WorldSpec(boxes=np.array([[5.0, -0.05, 5.0, 0.05, 0.0], [5.0, 2.05, 5.0, 0.05, 0.0],
                                 [-0.05, 1.0, 0.05, 1.0, 0.0], [10.05, 1.0, 0.05, 1.0, 0.0]]))
START = np.array([5.0, 1.0])


def near(x: float):
    return lambda p: np.abs(p[:, 0] - x) <= 0.05


def test_one_region_is_the_shortest_path():
    one = errand_shortest_m(ROOM, START, [near(8.0)], 0.2)
    assert one == pytest.approx(shortest_path_m(ROOM, START, near(8.0), 0.2))
    assert one == pytest.approx(2.95, abs=0.06)


def test_the_order_of_the_errand_counts():
    # 5 -> 8 -> 2: 3 m then 6 m; 5 -> 2 -> 8: 3 m then 6 m; 5 -> 8 -> 9: 3 + 1 m.
    assert errand_shortest_m(ROOM, START, [near(8.0), near(2.0)], 0.2) == pytest.approx(9.0, abs=0.15)
    assert errand_shortest_m(ROOM, START, [near(8.0), near(9.0)], 0.2) == pytest.approx(4.0, abs=0.15)
    assert errand_shortest_m(ROOM, START, [near(9.0), near(8.0)], 0.2) == pytest.approx(5.0, abs=0.15)


def test_an_unreachable_region_makes_the_errand_unreachable():
    assert math.isinf(errand_shortest_m(ROOM, START, [near(8.0), near(20.0)], 0.2))
