"""The scan's depth rendered only as wide as the scan needs (``--scan-width auto``, the default)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from cerlp_vln.app.episode import EpisodeConfig, _scan_shapes, scaled_embodiment
from cerlp_vln.embodiment import load_embodiment
from cerlp_vln.perception.visual_to_scan import VisualToScan


class _Nav:
    """What ``_scan_shapes`` reads of a navigator: whether its depth model reads the image, and its scan."""

    def __init__(self, emb, reads_rgb: bool = False):
        self.depth_reads_rgb = reads_rgb
        self.v2s = VisualToScan(emb)


def _empty_bins(emb, shape) -> int:
    # A wall 2 m in front of every pixel of the front camera: each bin in its view should see it.
    v2s = VisualToScan(emb)
    scan = v2s.camera_scan(emb.camera("front"), np.full(shape, 2.0, np.float32))
    in_view = np.abs(np.degrees(scan.grid.angles())) < 55.0   # DMR1's front camera spans +-62.5 deg
    return int((scan.ranges[in_view] >= scan.grid.range_max).sum())


def test_auto_is_the_least_width_that_leaves_no_scan_bin_without_a_pixel():
    emb = scaled_embodiment(load_embodiment("dmr1"), 320)
    shapes = _scan_shapes(emb, EpisodeConfig(), _Nav(emb))
    assert set(shapes) == {"front", "left", "right"}
    h, w = shapes["front"]
    assert 160 < w < 320 and h == round(240 * w / 320)       # the aspect ratio kept
    assert _empty_bins(emb, (h, w)) == 0 and _empty_bins(emb, (240, 320)) == 0
    # Narrower, the widest pixel (at the centre) spans more than a bin: bins go empty, seen as free.
    assert _empty_bins(emb, (round(240 * (w - 20) / 320), w - 20)) > 0
    assert _empty_bins(emb, (120, 160)) > 5


def test_auto_never_renders_below_half_the_camera_width():
    # DMR6's 80 deg camera would need only 97 px for its bins; thin things fall between such pixels.
    emb = scaled_embodiment(load_embodiment("dmr6"), 320)
    assert _scan_shapes(emb, EpisodeConfig(), _Nav(emb)) == {"front": (90, 160)}   # its 16:9 kept


def test_full_width_a_depth_model_and_narrow_cameras_render_at_their_own_size():
    emb = scaled_embodiment(load_embodiment("dmr1"), 320)
    assert _scan_shapes(emb, EpisodeConfig(scan_width=None), _Nav(emb)) == {}
    assert _scan_shapes(emb, EpisodeConfig(), _Nav(emb, reads_rgb=True)) == {}   # its depth has the image's size
    assert _scan_shapes(emb, EpisodeConfig(scan_width=400), _Nav(emb)) == {}      # wider than the camera
    assert _scan_shapes(emb, EpisodeConfig(scan_width=160), _Nav(emb))["left"] == (120, 160)


def test_a_scan_width_with_a_depth_model_is_refused_naming_both_options():
    out = subprocess.run([sys.executable, "-m", "cerlp_vln.cli", "eval", "vln", "--episodes", "1", "--scan-width", "160",
                          "--depth", "depth-anything-v2-small"], capture_output=True, text=True)
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1
    assert "--scan-width" in out.stderr and "--depth depth-anything-v2-small" in out.stderr


@pytest.mark.parametrize("value", ["0", "wide", "-3"])
def test_a_bad_scan_width_is_one_line_and_exit_2(value):
    out = subprocess.run([sys.executable, "-m", "cerlp_vln.cli", "eval", "vln", "--episodes", "1", "--scan-width", value],
                         capture_output=True, text=True)
    assert out.returncode == 2
    assert "--scan-width" in out.stderr and "auto or full" in out.stderr
