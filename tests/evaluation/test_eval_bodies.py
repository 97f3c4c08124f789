"""``cerlp-vln eval bodies``: the cross-embodiment table as a subcommand. Its rows are those of the
script it replaced (``benchmarks/eval_cross_embodiment.py``, rows stored in
``tests/data/bodies_reference.json``) for the same options, and bad input is one line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cerlp_vln.cli import main
from cerlp_vln.commands import eval_bodies
from cerlp_vln.evaluation import cross_embodiment

REFERENCE = json.loads((Path(__file__).resolve().parents[1] / "data" / "bodies_reference.json").read_text())


def exit_code(argv: list[str]) -> int:
    """``main``'s exit code, also where argparse exits (a bad option value)."""
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code)


def test_its_choices_are_the_evaluations_and_it_starts_without_the_simulator():
    assert set(eval_bodies.WORLD_CHOICES) == set(cross_embodiment.WORLDS)
    assert eval_bodies.SUCCESS_M == cross_embodiment.SUCCESS_M
    import subprocess
    import sys

    code = ("import sys, cerlp_vln.commands.eval_bodies; "
            "print(sorted(m for m in ('numba', 'cerlp_vln.evaluation.cross_embodiment') if m in sys.modules))")
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip() == "[]"


@pytest.mark.parametrize("run", REFERENCE["runs"], ids=lambda r: " ".join(r["argv"]))
def test_rows_equal_the_replaced_scripts(run, tmp_path, capsys):
    out = tmp_path / "bodies.json"
    assert main(["eval", "bodies", *run["argv"], "--json", str(out)]) == 0
    assert "succ/coll/to" in capsys.readouterr().out                 # the table
    assert json.loads(out.read_text())["results"] == run["results"]


@pytest.mark.parametrize("argv, culprit", [
    (["--robots", "nosuch"], "--robots nosuch"),
    (["--robots", "dmr1,"], "an empty name"),
    (["--planners", "dwa,teleport"], "unknown ['teleport']"),
    (["--planners", "dwa,dwa"], "named twice"),
    (["--weights", "v9"], "v9"),
    (["--episodes", "0"], "--episodes"),
    (["--worlds", "moon"], "--worlds"),
    (["--difficulty", "2"], "--difficulty"),
])
def test_bad_input_is_one_line_before_any_episode(argv, culprit, tmp_path, capsys):
    out = tmp_path / "bodies.json"
    assert exit_code(["eval", "bodies", "--robots", "dmr1", *argv, "--json", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and culprit in err[0], err
    assert not out.exists()


def test_an_output_it_cannot_write_is_refused_first(tmp_path, capsys):
    (tmp_path / "x.json").mkdir()                        # a folder where the file would go
    assert main(["eval", "bodies", "--robots", "dmr1", "--episodes", "1", "--json", str(tmp_path / "x.json")]) == 2
    assert "--json" in capsys.readouterr().err
