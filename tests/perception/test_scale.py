"""Online scale correction: metric = 1 / (s1 * rel + s2), invalid where that is not positive."""

from __future__ import annotations

import numpy as np
import pytest

from cerlp_vln.perception.scale import CalibrationFile, ScaleCorrection, load_calibration, save_calibration


def test_metric_depth_formula():
    c = ScaleCorrection(s1=0.5, s2=0.1)
    # rel 1.8 -> 1 / (0.9 + 0.1) = 1 m; rel 0.3 -> 1 / (0.15 + 0.1) = 4 m.
    np.testing.assert_allclose(c.metric_depth(np.array([1.8, 0.3])), [1.0, 4.0], rtol=1e-6)


def test_non_positive_or_non_finite_denominators_become_invalid():
    c = ScaleCorrection(s1=0.5, s2=-0.1)
    z = c.metric_depth(np.array([0.2, 0.1, np.nan, np.inf, -np.inf, 1.0], np.float32))
    # 0.5*0.2-0.1 = 0 and 0.5*0.1-0.1 < 0: invalid, never infinite or negative; rel +inf -> invalid too
    assert np.isnan(z[:5]).all()
    assert z[5] == pytest.approx(1 / 0.4)
    assert z.dtype == np.float32


def test_calibration_file_round_trip(tmp_path):
    p = tmp_path / "cal.yaml"
    save_calibration(p, CalibrationFile(s1=0.3, s2=0.02, camera="front", n_images=4))
    back = load_calibration(p)
    assert back.correction == ScaleCorrection(0.3, 0.02) and back.n_images == 4
