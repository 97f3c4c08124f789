"""Shipped weights by name (``--planner-set weights=v2``): every name resolves to a file of the
package whose SHA-256 matches its JSON, an unknown name is one line listing the names, and a
path still loads a user's own file."""

from __future__ import annotations

import hashlib
import json
import math

import numpy as np
import pytest

pytest.importorskip("torch")

from cerlp_vln.errors import ConfigError  # noqa: E402
from cerlp_vln.planning.dclp.registry import DEFAULT, REGISTRY, WEIGHTS_DIR, list_weights, weights_path  # noqa: E402


@pytest.mark.parametrize("name", list_weights())
def test_every_name_is_a_file_of_the_package_whose_checksum_matches(name):
    from cerlp_vln.planning.dclp.policy import load_actor

    path = weights_path(name)
    assert path.parent == WEIGHTS_DIR and path.is_file()
    meta = json.loads(path.with_suffix(".json").read_text())
    assert hashlib.sha256(path.read_bytes()).hexdigest() == meta["sha256"]
    _, _, trained = load_actor(path)              # load_actor checks the checksum and the shapes too
    assert trained["heldout"]["success"] > 0 and trained["updates"] > 0


def test_the_default_is_registered_and_is_what_no_name_gives():
    from cerlp_vln.planning.dclp.policy import SHIPPED_WEIGHTS

    assert DEFAULT in REGISTRY and weights_path(None) == SHIPPED_WEIGHTS == weights_path(DEFAULT)


def test_unknown_names_and_missing_paths_are_one_line_naming_the_choices(tmp_path):
    with pytest.raises(ConfigError, match=r"key 'weights': 'v9' is neither a shipped policy \(v1, v2\)"):
        weights_path("v9")
    own = tmp_path / "mine.pt"
    assert weights_path(str(own)) == own       # a user's own file: loading it says if it is missing


def test_a_named_policy_drives_a_robot():
    from cerlp_vln.embodiment import load_embodiment
    from cerlp_vln.planning import make_planner
    from cerlp_vln.planning.base import PlannerInput
    from cerlp_vln.scan import Scan, ScanGrid

    emb = load_embodiment("dmr1")
    s = emb.scan
    grid = ScanGrid(s.bins, math.radians(s.fov_deg), s.range_min, s.range_max)
    ranges = np.random.default_rng(0).uniform(0.5, s.range_max, s.bins).astype(np.float32)
    for name in list_weights():
        planner = make_planner("dclp", overrides=[f"weights={name}"])
        assert planner.source == str(weights_path(name))
        v, w = planner.command(PlannerInput(Scan(grid, ranges), np.array([3.0, 0.5]), 0.0, 0.0, emb.body, emb.limits,
                                            0.1))
        assert math.isfinite(v) and math.isfinite(w)
