"""OracleScorer: target pixel fraction per region -> score; privileged and labelled so."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cerlp_vln.errors import CerlpError, InputError
from cerlp_vln.vln.instruction import Target
from cerlp_vln.vln.oracle import OracleScorer
from cerlp_vln.vln.scorer import make_scorer

CHAIR = Target("chair", "chair")
SCENE = {5: "chair", 6: "Chair", 7: "sofa"}


def seg30() -> np.ndarray:
    """30x30 ids; thirds are columns 0-9, 10-19, 20-29 (300 px each)."""
    seg = np.zeros((30, 30), dtype=np.int32)
    seg[0:3, 0:10] = 5      # left: 30 chair px -> f = 30/300 = 0.1
    seg[0:3, 20:25] = 6     # right: 15 chair px (another chair) -> f = 0.05
    seg[10:15, 20:30] = 7   # right: 50 sofa px, not the target
    return seg


def test_scores_from_pixel_fractions():
    o = OracleScorer(SCENE, fraction_scale=0.05)
    rgb = np.zeros((30, 30, 3), dtype=np.uint8)
    r = o.score(rgb, CHAIR, seg30())
    np.testing.assert_allclose(o.fractions(seg30(), CHAIR), [0.1, 0.0, 0.05])
    # s = 1 - exp(-f / 0.05): left 1 - e^-2 = 0.864665, center 0, right 1 - e^-1 = 0.632121.
    np.testing.assert_allclose(r.scores, [1 - math.exp(-2), 0.0, 1 - math.exp(-1)], atol=1e-12)
    assert r.privileged is True
    assert "PRIVILEGED" in r.label and r.label.startswith("oracle")
    assert r.as_dict()["privileged"] is True and r.as_dict()["left"] == pytest.approx(0.864665, abs=1e-6)


def test_sofa_and_absent_class():
    o = OracleScorer(SCENE)
    # Sofa: 50 px of the right third: f = 1/6, s = 1 - exp(-(1/6)/0.05) = 1 - e^-3.333 = 0.964326.
    np.testing.assert_allclose(o.score(None, Target("couch", "sofa"), seg30()).scores,
                               [0.0, 0.0, 0.964326], atol=1e-6)
    # A known class that is not in the scene scores zero everywhere.
    assert o.score(None, Target("box", "box"), seg30()).scores.tolist() == [0.0, 0.0, 0.0]


def test_free_text_target_is_a_clear_error():
    with pytest.raises(CerlpError, match="known target class.*clip"):
        OracleScorer(SCENE).score(None, Target("unicorn", None), seg30())


def test_input_errors():
    o = OracleScorer(SCENE)
    with pytest.raises(InputError, match="segmentation"):
        o.score(np.zeros((30, 30, 3), np.uint8), CHAIR, None)
    with pytest.raises(InputError, match="differ"):
        o.score(np.zeros((20, 30, 3), np.uint8), CHAIR, seg30())
    with pytest.raises(InputError, match="integer"):
        o.score(None, CHAIR, seg30().astype(float))
    with pytest.raises(InputError, match="not known classes"):
        OracleScorer({1: "chiar"}, known_classes=["chair", "sofa"])


def test_registry_builds_the_oracle():
    o = make_scorer("oracle", segment_classes=SCENE)
    assert isinstance(o, OracleScorer) and o.privileged
