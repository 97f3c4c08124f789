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


@pytest.mark.parametrize("s1, s2", [(0.45, 0.05), (0.3, -0.02), (2.0, 1e-4)])
def test_metric_depth_equals_its_numpy_formulation_bit_for_bit(s1, s2):
    # The numpy code every earlier result was made with; the kernel must not move a bit.
    rng = np.random.default_rng(2)
    rel = np.concatenate([rng.uniform(-0.5, 4.0, 4998), [0.0, np.nan, np.inf, -np.inf, 3e38, -3e38, 1e-30]])
    rel = rel.astype(np.float32).reshape(-1, 7)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        den = np.float32(s1) * rel + np.float32(s2)
        want = np.where((den > 0) & np.isfinite(den), np.float32(1.0) / den, np.float32(np.nan)).astype(np.float32)
    got = ScaleCorrection(s1, s2).metric_depth(rel)
    assert got.shape == rel.shape and got.dtype == np.float32
    np.testing.assert_array_equal(got.view(np.uint32), want.view(np.uint32))


def test_calibration_file_round_trip(tmp_path):
    p = tmp_path / "cal.yaml"
    save_calibration(p, CalibrationFile(s1=0.3, s2=0.02, camera="front", n_images=4))
    back = load_calibration(p)
    assert back.correction == ScaleCorrection(0.3, 0.02) and back.n_images == 4
