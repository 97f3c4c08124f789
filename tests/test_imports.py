"""`import cerlp_vln` (and the core modules) must not pull in the heavy libraries."""

from __future__ import annotations

import subprocess
import sys

HEAVY = ["torch", "open_clip", "transformers", "mujoco", "rclpy", "rerun"]
CORE = ["cerlp_vln", "cerlp_vln.cli", "cerlp_vln.embodiment", "cerlp_vln.scan", "cerlp_vln.grid_search",
        "cerlp_vln.planning", "cerlp_vln.perception.visual_to_scan", "cerlp_vln.perception.calibration",
        "cerlp_vln.ros.convert", "cerlp_vln.ros.params", "cerlp_vln.ros.pipeline"]


def test_core_imports_no_heavy_library():
    code = ("import sys\n" + "".join(f"import {m}\n" for m in CORE)
            + "import cerlp_vln.cli as c; c.build_parser()\n"
            + f"print([m for m in {HEAVY!r} if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
