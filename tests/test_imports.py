"""`import cerlp_vln` (and the core modules) must not pull in the heavy libraries."""

from __future__ import annotations

import ast
import subprocess
import sys

import pytest

HEAVY = ["torch", "open_clip", "transformers", "mujoco", "rclpy", "rerun", "ray"]
CORE = ["cerlp_vln", "cerlp_vln.cli", "cerlp_vln.embodiment", "cerlp_vln.scan", "cerlp_vln.grid_search",
        "cerlp_vln.planning", "cerlp_vln.perception.visual_to_scan", "cerlp_vln.perception.calibration",
        "cerlp_vln.app.assembly",
        "cerlp_vln.ros.convert", "cerlp_vln.ros.params", "cerlp_vln.ros.pipeline"]
# numba compiles on first use and costs ~0.5 s to import: only the modules with kernels load it.
NO_NUMBA = ["cerlp_vln", "cerlp_vln.cli", "cerlp_vln.config", "cerlp_vln.embodiment", "cerlp_vln.geometry",
            "cerlp_vln.scan", "cerlp_vln.planning", "cerlp_vln.ros.params", "cerlp_vln.ros.convert"]


def _loaded(modules: list[str], libraries: list[str]) -> list[str]:
    code = ("import sys\n" + "".join(f"import {m}\n" for m in modules)
            + "import cerlp_vln.cli as c; c.build_parser()\n"
            + f"print([m for m in {libraries!r} if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return ast.literal_eval(out.stdout.strip())


def test_core_imports_no_heavy_library():
    assert _loaded(CORE, HEAVY) == []


@pytest.mark.parametrize("module", NO_NUMBA)
def test_package_and_cli_import_no_numba(module):
    assert _loaded([module], ["numba"]) == []
