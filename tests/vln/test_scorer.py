"""Scorer registry, the RegionScores type, and import hygiene of cerlp_vln.vln."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from cerlp_vln.errors import ConfigError, InputError
from cerlp_vln.vln.scorer import RegionScores, check_rgb, make_scorer

VLN_MODULES = ["cerlp_vln.vln", "cerlp_vln.vln.scorer", "cerlp_vln.vln.oracle", "cerlp_vln.vln.rules",
               "cerlp_vln.vln.instruction", "cerlp_vln.vln.prompts", "cerlp_vln.vln.config",
               "cerlp_vln.vln.high_level", "cerlp_vln.vln.benchmark"]


def test_vln_imports_no_torch_or_open_clip():
    code = ("import sys\n" + "".join(f"import {m}\n" for m in VLN_MODULES)
            + "from cerlp_vln.vln import make_scorer\nmake_scorer('oracle')\n"
            + "print([m for m in ('torch', 'open_clip', 'PIL', 'transformers') if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


@pytest.mark.parametrize("bad", ["clip", "clip:", "oracle:x", "dino:ViT", ""])
def test_unknown_keys_list_the_known(bad):
    with pytest.raises(ConfigError, match="clip:ViT-B-32"):
        make_scorer(bad)


def test_region_scores_are_checked():
    with pytest.raises(InputError):
        RegionScores(np.array([0.1, 0.2]), "x")
    r = RegionScores([0.1, 0.2, 0.3], "x")
    assert r.as_dict() == {"left": 0.1, "center": 0.2, "right": 0.3, "label": "x", "privileged": False}


@pytest.mark.parametrize("bad", [np.zeros((4, 4)), np.zeros((4, 4, 3)), np.zeros((4, 2, 3), np.uint8)])
def test_check_rgb(bad):
    with pytest.raises(InputError):
        check_rgb(bad)
