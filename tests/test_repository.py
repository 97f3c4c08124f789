"""What is committed: the results page is what its summaries render to, results stay small, no
weights outside the package's registry, and no file records a path of the machine it was made on."""

from __future__ import annotations

import importlib.util
import json
import re
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
MAX_RESULTS_BYTES = 2 * 2**20
# Home and scratch folders of whoever ran something: a committed file that names one was written
# with an absolute path (``/usr/bin/chromium``, ``/dev/shm`` and the like are the system's, allowed).
MACHINE_PATH = re.compile(r"(?<![\w.~-])/(?:work|home|root|Users|tmp|mnt|scratch)/[\w.-]+")


def _tracked() -> list[Path]:
    res = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True, check=False)
    if res.returncode != 0:
        pytest.skip("not a git checkout")
    return [REPO / name for name in res.stdout.decode().split("\0") if name]


def _results_page():
    spec = importlib.util.spec_from_file_location("results_page", REPO / "benchmarks" / "results_page.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_results_page_is_what_its_summaries_render():
    page = _results_page()
    summaries = page.load_summaries()
    assert summaries, "no summary files"
    assert (REPO / "docs" / "results.md").read_text() == page.render(summaries), \
        "docs/results.md is stale: python benchmarks/results_page.py render"
    readme = (REPO / "README.md").read_text()
    assert readme == page.readme_with(summaries, readme), \
        "README.md's headline table is stale: python benchmarks/results_page.py render"
    for s in summaries:
        assert s["command"] and re.fullmatch(r"[0-9a-f]{7,40}", s["commit"]), s["name"]
        assert not {"trials", "episodes_rows"} & set(s) and "trials" not in s.get("summary", {}), s["name"]


def test_a_summary_keeps_aggregates_and_drops_trials():
    page = _results_page()
    barn = {"summary": {"sr": 1.0}, "config": {"worlds": [1, 2], "planner": "dwa", "barn_dir": "/x/y"},
            "trials": [{"world": 1}, {"world": 2}]}
    s = page.summarize(barn, "n", "cmd", {}, "abc1234")
    assert s["worlds"] == 2 and "trials" not in json.dumps(s) and "barn_dir" not in s["config"]
    bodies = {"config": {"worlds": "rooms", "episodes": 2}, "results": [{"robot": "dmr1", "success": 1.0, "episodes": [{}]}]}
    assert page.summarize(bodies, "n", "cmd", {}, "abc1234")["results"] == [{"robot": "dmr1", "success": 1.0}]


def test_committed_results_are_small_and_weights_live_in_the_registry():
    files = _tracked()
    results = [p for p in files if "benchmarks" in p.relative_to(REPO).parts and p.suffix in (".json", ".jsonl", ".csv")]
    assert sum(p.stat().st_size for p in results if p.exists()) <= MAX_RESULTS_BYTES
    # The registries: the planner's (planning/dclp/weights) and the perception models' (weights/).
    dclp_dir, perception_dir = REPO / "cerlp_vln" / "planning" / "dclp" / "weights", REPO / "cerlp_vln" / "weights"
    stray = [str(p.relative_to(REPO)) for p in files if p.suffix in (".pt", ".pth", ".ckpt", ".safetensors")
             and p.parent != dclp_dir and perception_dir not in p.parents]
    assert not stray, f"weights outside the registry: {stray}"


def test_no_committed_file_names_a_machine_path():
    hits = []
    for p in _tracked():
        if not p.is_file() or p.stat().st_size > 4 * 2**20 or p.suffix in (".pt", ".png", ".npy", ".npz", ".rrd"):
            continue
        try:
            text = p.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue
        hits += [f"{p.relative_to(REPO)}: {m.group(0)}" for m in MACHINE_PATH.finditer(text)]
    assert not hits, "\n".join(hits[:20])


def test_no_function_in_the_package_is_over_80_lines():
    import ast

    long = []
    for p in sorted((REPO / "cerlp_vln").rglob("*.py")):
        for node in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.end_lineno - node.lineno >= 80:
                long.append(f"{p.relative_to(REPO)}:{node.lineno} {node.name} ({node.end_lineno - node.lineno + 1} lines)")
    assert not long, "\n".join(long)
