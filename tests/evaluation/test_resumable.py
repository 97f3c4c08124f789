"""Evaluations that are interrupted keep their rows and go on with --resume: a run killed half-way
(SIGKILL, as a crash or a lost machine) and one stopped by Ctrl-C (SIGINT) finish with no trial
run twice and the rows of an uninterrupted run; a rows file of other options is refused."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cerlp_vln.cli import main
from tests.conftest import BARN_DIR, REPO
from tests.test_bad_inputs import assert_one_line, run_cli

WORLDS = "1-6"


def _barn_cmd(barn_dir: Path, out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "cerlp_vln.cli", "eval", "barn", "--barn-dir", str(barn_dir), "--worlds", WORLDS,
            "--planner", "dwa", "--seed", "5", "--json", str(out), *extra]


def _rows(path: Path) -> list[str]:
    return path.read_text().splitlines()[1:]


def _start_and_stop_after(cmd: list[str], rows_path: Path, n_rows: int, sig: int) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    # SIGINT back to its default in the child: a test run started in the background (`nohup make test &`)
    # ignores it, the child would inherit that, and Python installs no KeyboardInterrupt handler then.
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and proc.poll() is None:
        if rows_path.is_file() and len(_rows(rows_path)) >= n_rows:
            proc.send_signal(sig)
            break
        time.sleep(0.05)
    proc.wait(timeout=120)
    return proc


@pytest.fixture(scope="module")
def reference_rows(tmp_path_factory) -> list[dict]:
    if not (BARN_DIR / "cylinder_files").is_dir():
        pytest.skip(f"BARN dataset not found at {BARN_DIR}")
    out = tmp_path_factory.mktemp("ref") / "full.json"
    assert main(_barn_cmd(BARN_DIR, out)[3:]) == 0
    return json.loads(out.read_text())["trials"]


def test_killed_half_way_then_resumed_runs_each_trial_once(barn_dir, tmp_path, capsys, reference_rows):
    out = tmp_path / "barn.json"
    rows_path = out.with_suffix(".rows.jsonl")
    proc = _start_and_stop_after(_barn_cmd(barn_dir, out), rows_path, 2, signal.SIGKILL)
    assert proc.returncode == -signal.SIGKILL
    before = _rows(rows_path)
    n = len(reference_rows)
    assert 2 <= len(before) < n and not out.exists()
    assert main(_barn_cmd(barn_dir, out, "--resume")[3:]) == 0
    assert "resumed" in capsys.readouterr().out
    after = _rows(rows_path)
    # The rows written before the kill are kept as they were; each missing trial was added once.
    assert after[:len(before)] == before and len(after) == n
    assert sorted((r["world"], r["run"]) for r in map(json.loads, after)) == sorted(
        (r["world"], r["run"]) for r in reference_rows)
    assert json.loads(out.read_text())["trials"] == reference_rows


def test_ctrl_c_keeps_the_rows_and_writes_no_summary(barn_dir, tmp_path, capsys, reference_rows):
    out = tmp_path / "barn.json"
    rows_path = out.with_suffix(".rows.jsonl")
    proc = _start_and_stop_after(_barn_cmd(barn_dir, out, "--workers", "2"), rows_path, 1, signal.SIGINT)
    err = proc.stderr.read()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "--resume" in err
    assert not out.exists()                       # no summary of a run that did not finish
    kept = _rows(rows_path)
    assert 1 <= len(kept) < len(reference_rows)
    assert main(_barn_cmd(barn_dir, out, "--resume")[3:]) == 0
    assert json.loads(out.read_text())["trials"] == reference_rows


def test_resume_refuses_other_options_and_drops_a_half_written_line(barn_dir, tmp_path, capsys, reference_rows):
    out = tmp_path / "barn.json"
    rows_path = out.with_suffix(".rows.jsonl")
    header = {"rows_of": "eval barn", "config": {}}
    first = json.dumps(reference_rows[0])
    # A crash mid-write leaves the last line cut short: it is dropped and its trial run again.
    rows_path.write_text(json.dumps(header) + "\n" + first + "\n" + first[:20])
    rc, err = run_cli(_barn_cmd(barn_dir, out, "--resume")[3:], capsys)
    assert rc == 2
    assert_one_line(err, str(rows_path), "another config")
    cfg = json.loads(subprocess.run([sys.executable, "-c", "import json; from cerlp_vln.evaluation import barn; "
                                     f"print(json.dumps(barn.resume_config(barn.prepare({str(barn_dir)!r}, "
                                     f"{WORLDS!r}, 1, 'dwa', 'jackal', 0.5, 5))))"],
                                    capture_output=True, text=True, check=True,
                                    env=dict(os.environ, PYTHONPATH=str(REPO))).stdout)
    rows_path.write_text(json.dumps({"rows_of": "eval barn", "config": cfg}) + "\n" + first + "\n" + first[:20])
    assert main(_barn_cmd(barn_dir, out, "--resume")[3:]) == 0
    assert len(_rows(rows_path)) == len(reference_rows) and json.loads(out.read_text())["trials"] == reference_rows
    # Other seeds: the rows held are not this run's trials.
    argv = _barn_cmd(barn_dir, out, "--resume")[3:]
    argv[argv.index("--seed") + 1] = "6"
    rc, err = run_cli(argv, capsys)
    assert rc == 2
    assert_one_line(err, "another config")
    rc, err = run_cli(["eval", "vln", "--json", str(out), "--resume", "--episodes", "1"], capsys)
    assert rc == 2
    assert_one_line(err, "eval barn")             # a barn rows file is not a vln one


def test_resume_needs_a_rows_file(barn_dir, tmp_path, capsys):
    rc, err = run_cli(["eval", "barn", "--barn-dir", str(barn_dir), "--worlds", "1", "--resume"], capsys)
    assert rc == 2
    assert_one_line(err, "--resume needs --json")
    rc, err = run_cli(_barn_cmd(barn_dir, tmp_path / "none.json", "--resume")[3:], capsys)
    assert rc == 2
    assert_one_line(err, "no such file")
    rc, err = run_cli(["eval", "barn", "--barn-dir", str(barn_dir), "--ray-address", "auto"], capsys)
    assert rc == 2
    assert_one_line(err, "--ray-address needs --backend ray")
