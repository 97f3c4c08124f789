"""The scan-history option of the DCLP network: order, reset at episode start, the old layout kept."""

import math

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from cerlp_vln.embodiment import load_embodiment  # noqa: E402
from cerlp_vln.planning import PlannerInput  # noqa: E402
from cerlp_vln.planning.dclp.network import Actor  # noqa: E402
from cerlp_vln.planning.dclp.config import NetworkConfig  # noqa: E402
from cerlp_vln.planning.dclp.policy import DclpConfig, DclpPlanner  # noqa: E402
from cerlp_vln.planning.features import ScanHistory, point_features  # noqa: E402
from cerlp_vln.scan import Scan, ScanGrid  # noqa: E402


def test_history_is_newest_first_and_reset_fills_every_slot():
    h = ScanHistory(2, 3, 4)
    h.reset(np.array([0, 1]), np.array([[1.0] * 4, [5.0] * 4]))
    h.push(np.array([[2.0] * 4, [6.0] * 4]))
    out = h.push(np.array([[3.0] * 4, [7.0] * 4]))
    assert out[:, :, 0].tolist() == [[3, 2, 1], [7, 6, 5]]
    h.reset(np.array([1]), np.array([[9.0] * 4]))           # env 1 starts a new episode
    assert h.frames[1, :, 0].tolist() == [9, 9, 9] and h.frames[0, :, 0].tolist() == [3, 2, 1]
    out = h.push(np.array([[4.0] * 4]), ids=np.array([0]))
    assert out[0, :, 0].tolist() == [4, 3, 2] and h.frames[1, :, 0].tolist() == [9, 9, 9]


def test_point_features_with_history_append_the_older_ranges():
    hist = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])     # (H=3, n=2), newest first
    body = np.array([0.2, 0.1, 0.25])
    p = point_features(hist, body)
    assert p.shape == (2, 8)
    assert np.allclose(p[:, :6], point_features(hist[0], body))    # the one-frame columns unchanged
    assert np.allclose(p[:, 6:], [[3.0, 5.0], [4.0, 6.0]])


def test_one_frame_network_has_the_old_parameters():
    old = {k: v.shape for k, v in Actor(NetworkConfig()).state_dict().items()}
    assert old["encoder.layers.0.weight"] == (32, 6)
    new = {k: v.shape for k, v in Actor(NetworkConfig(history=3)).state_dict().items()}
    assert new["encoder.layers.0.weight"] == (32, 8) and set(new) == set(old)


def _inp(emb, ranges):
    grid = ScanGrid(len(ranges), 2 * math.pi, 0.05, 10.0)
    return PlannerInput(Scan(grid, np.asarray(ranges, np.float32)), np.array([2.0, 0.5]), 0.0, 0.0, emb.body,
                        emb.limits, 0.1)


def test_planner_history_depends_on_earlier_scans_and_resets_per_episode():
    torch.manual_seed(0)
    cfg = DclpConfig(network=NetworkConfig(history=3))
    actor = Actor(cfg.network).eval()
    emb = load_embodiment("jackal")
    rng = np.random.default_rng(0)
    a_scan, b_scan = rng.uniform(0.3, 5.0, 360), rng.uniform(0.3, 5.0, 360)
    p = DclpPlanner(actor, cfg)
    first = p.action(_inp(emb, b_scan))                  # the first scan fills every slot
    p.reset()
    p.action(_inp(emb, a_scan))
    after_a = p.action(_inp(emb, b_scan))                # b with a in memory
    assert not np.allclose(first, after_a)
    p.reset()                                            # a new episode forgets a
    assert np.allclose(p.action(_inp(emb, b_scan)), first)
