"""Hostile input to the evaluations, their rows files and reports, replay, calibrate and bag
replay: outputs that would overwrite each other, a report folder that is
not ours, two runs on one rows file, forged rows under --resume, a rerun file of someone else,
impossible calibration distances, damaged bag metadata. The CLI-visible one-liners are also in
``test_cli_contract.py``'s table; here are the cases that need real state (a held lock, an
earlier rows file, a real run).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cerlp_vln.errors import CerlpError, ConfigError, InputError
from cerlp_vln.fileio import Output, check_outputs_apart, exclusive_use

REPO = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", "")}


def _cli(*argv: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cerlp_vln", *argv], capture_output=True, text=True, env=ENV,
                          cwd=REPO, timeout=timeout)


def _one_line(res: subprocess.CompletedProcess) -> str:
    lines = [line for line in res.stderr.splitlines() if line.strip()]
    assert res.returncode == 2 and len(lines) == 1 and "Traceback" not in res.stderr, res.stderr
    return lines[0]


# -- outputs checked against each other --------------------------------------------------------

def test_outputs_that_overwrite_each_other_are_named_together(tmp_path):
    report = Output("--report", tmp_path / "rep", True, ("index.html", "results.json"))
    cases = [
        (Output("--json", tmp_path / "x"), Output("--report", tmp_path / "x", True), "same path"),
        (Output("--json", tmp_path / "f.png"), Output("--plot", tmp_path / "sub/../f.png"), "same path"),
        (Output("--json", tmp_path / "rep" / "results.json"), report, "writes results.json"),
        (Output("--json", tmp_path / "a"), Output("--log-dir", tmp_path / "a" / "logs", True), "inside the file"),
    ]
    for a, b, why in cases:
        with pytest.raises(InputError, match=why) as err:
            check_outputs_apart([a, b])
        assert a.option in str(err.value) and b.option in str(err.value)
    # apart: a file beside the report's own names, and in a folder whose names are not known
    check_outputs_apart([Output("--json", tmp_path / "rep" / "mine.json"), report,
                         Output("--plot", tmp_path / "rep" / "trials", True)])


def test_a_report_folder_that_is_not_ours_is_refused_unless_forced(tmp_path):
    from cerlp_vln.evaluation import report

    user = tmp_path / "site"
    user.mkdir()
    (user / "index.html").write_text("<html>my own page</html>")
    with pytest.raises(InputError, match="--report .*site.*--force"):
        report.check_report_dir(user, "--report", force=False)
    assert report.check_report_dir(user, "--report", force=True) == user
    assert (user / "index.html").read_text() == "<html>my own page</html>"
    # an earlier report of ours (its page carries the generator mark) is replaced without --force
    ours = tmp_path / "ours"
    page = report.write(report.Report("t", report.VLN_COLUMNS, [("all", "all", {"episodes": 1})]), ours)
    assert report.GENERATOR_META in page.read_text()
    (ours / "results.json").write_text("{}")
    assert report.check_report_dir(ours, "--report", force=False) == ours
    empty = tmp_path / "empty"
    empty.mkdir()
    assert report.check_report_dir(empty, "--report", force=False) == empty


def test_eval_refuses_a_user_folder_for_report_before_work(tmp_path):
    user = tmp_path / "site"
    user.mkdir()
    (user / "index.html").write_text("mine")
    line = _one_line(_cli("eval", "vln", "--episodes", "1", "--report", str(user)))
    assert "--report" in line and "--force" in line
    assert sorted(p.name for p in user.iterdir()) == ["index.html"] and (user / "index.html").read_text() == "mine"


# -- one run per rows file ---------------------------------------------------------------------

HOLD = """
import sys
from pathlib import Path
from cerlp_vln.fileio import exclusive_use
with exclusive_use(Path(sys.argv[1]), "--json (its rows file)"):
    print("held", flush=True)
    sys.stdin.read()
"""


def test_a_second_process_on_a_held_rows_file_is_refused_at_once(tmp_path):
    rows = tmp_path / "x.rows.jsonl"
    holder = subprocess.Popen([sys.executable, "-c", HOLD, str(rows)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                              text=True, env=ENV, cwd=REPO)
    try:
        assert holder.stdout.readline().strip() == "held"
        # (a second run that waited for the lock would never return: the holder keeps it until the end)
        line = _one_line(_cli("eval", "vln", "--episodes", "1", "--planner", "dwa", "--json", str(tmp_path / "x.json")))
        assert "in use by another run" in line and "x.rows.jsonl" in line and "--json" in line
        assert not rows.exists() and not (tmp_path / "x.json").exists()   # nothing created or truncated
        with pytest.raises(InputError, match="in use"):   # in this process too
            with exclusive_use(rows, "--json"):
                pass
    finally:
        holder.communicate("", timeout=30)
    assert holder.returncode == 0
    assert not (tmp_path / ".x.rows.jsonl.lock").exists()   # the holder removes its lock file
    with exclusive_use(rows, "--json"):                     # and the next run gets the file
        assert (tmp_path / ".x.rows.jsonl.lock").exists()
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_two_evaluations_on_one_rows_file_never_interleave(tmp_path, barn_dir):
    """Two real `eval barn` runs on the same --json: the second is refused before its first
    trial while the first runs on; the rows file holds the first's header and rows only."""
    out = str(tmp_path / "x.json")
    argv = ["eval", "barn", "--barn-dir", str(barn_dir), "--worlds", "1", "--runs", "1000", "--json", out]
    first = subprocess.Popen([sys.executable, "-m", "cerlp_vln", *argv], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, env=ENV, cwd=REPO)
    rows = tmp_path / "x.rows.jsonl"
    try:
        deadline = time.monotonic() + 90
        while not (rows.is_file() and rows.read_text().count("\n") >= 2) and time.monotonic() < deadline:
            assert first.poll() is None, first.communicate()
            time.sleep(0.2)
        line = _one_line(_cli(*argv))
        assert "in use by another run" in line
    finally:
        first.send_signal(signal.SIGINT)
        first.communicate(timeout=60)
    assert first.returncode == 130
    lines = rows.read_text().splitlines()
    assert json.loads(lines[0])["rows_of"] == "eval barn"
    assert [json.loads(x)["run"] for x in lines[1:]] == list(range(len(lines) - 1))
    assert not (tmp_path / ".x.rows.jsonl.lock").exists()


# -- counts and workers ------------------------------------------------------------------------

def test_trial_counts_are_bounded_before_the_table_is_built():
    from cerlp_vln.evaluation import vln
    from cerlp_vln.evaluation.resumable import MAX_TRIALS

    with pytest.raises(InputError, match="--episodes 60000 x 2 robots: 120000 trials"):
        vln.episode_specs(60_000, 0, ["dmr1", "dmr2"])
    line = _one_line(_cli("eval", "vln", "--episodes", str(10 ** 9)))
    assert "--episodes" in line and str(MAX_TRIALS) in line


@pytest.mark.slow
def test_workers_beyond_the_cpus_are_capped_and_said_once(tmp_path, barn_dir):
    res = _cli("eval", "barn", "--barn-dir", str(barn_dir), "--worlds", "1", "--workers", "100000",
               "--json", str(tmp_path / "x.json"))
    assert res.returncode == 0, res.stderr
    notes = [line for line in res.stderr.splitlines() if "--workers 100000" in line]
    assert len(notes) == 1 and f"{os.cpu_count()} CPUs" in notes[0]
    assert f"{os.cpu_count()} worker" in res.stdout


# -- --resume reads every row ------------------------------------------------------------------

def _vln_rows_file(tmp_path: Path, rows: list[dict]):
    from cerlp_vln.evaluation import vln

    specs = vln.episode_specs(2, 0, ["dmr1"], planner="dwa", depth="ground-truth")
    path = tmp_path / "x.rows.jsonl"
    head = {"rows_of": "eval vln", "config": json.loads(json.dumps(vln.config_of(specs), default=str))}
    path.write_text("\n".join(json.dumps(x) for x in [head, *rows]) + "\n")
    return specs, path


GOOD_ROW = {"robot": "dmr1", "room_seed": 0, "target": "chair", "planner": "dwa", "policy": "default",
            "outcome": "reached", "steps": 100, "sim_time_s": 10.0, "path_length_m": 3.0, "shortest_m": 2.5,
            "spl": 0.83, "wall_s": 1.0, "scorer": "oracle", "depth": "ground-truth", "log": "",
            "scene_kind": "room", "target_elsewhere": None}


@pytest.mark.parametrize("forged, key", [
    ({"spl": 1e308}, "spl"),                  # printed an SPL of 5e307
    ({"outcome": "won"}, "outcome"),
    ({"room_seed": "0"}, "room_seed"),
    ({"steps": -3}, "steps"),
    ({"recoveries": 1.5}, "recoveries"),
    (None, "target"),                         # a row lacking a key: a KeyError traceback before
])
def test_resume_refuses_a_forged_or_damaged_row_naming_file_line_and_key(tmp_path, forged, key):
    from cerlp_vln.evaluation import vln

    second = {**GOOD_ROW, "room_seed": 1, **(forged or {})}
    if forged is None:
        del second["target"]
    specs, path = _vln_rows_file(tmp_path, [GOOD_ROW, second])
    before = path.read_bytes()
    with pytest.raises(ConfigError) as err:
        vln.run_all(specs, 1, path, progress=False, resume=True)
    assert f"{path}:3: key '{key}'" in str(err.value)
    assert path.read_bytes() == before    # nothing truncated or appended


def test_resume_keeps_valid_rows_and_their_extra_keys(tmp_path):
    from cerlp_vln.evaluation.resumable import read_rows
    from cerlp_vln.evaluation.vln import VlnRow

    extra = {**GOOD_ROW, "cause": "reached", "min_clearance_m": 0.4}
    specs, path = _vln_rows_file(tmp_path, [extra])
    from cerlp_vln.evaluation import vln

    rows, _ = read_rows(path, "eval vln", vln.config_of(specs), VlnRow)
    assert rows == [extra]


@pytest.mark.slow
def test_cli_resume_of_a_forged_barn_row_is_one_line(tmp_path, barn_dir):
    out = str(tmp_path / "x.json")
    res = _cli("eval", "barn", "--barn-dir", str(barn_dir), "--worlds", "1", "--runs", "2", "--json", out)
    assert res.returncode == 0, res.stderr
    rows = tmp_path / "x.rows.jsonl"
    lines = rows.read_text().splitlines()
    row = json.loads(lines[2])
    row["metric_paper"] = 1e308
    lines[2] = json.dumps(row)
    lines.append(json.dumps({k: v for k, v in row.items() if k != "status"}))
    rows.write_text("\n".join(lines) + "\n")
    line = _one_line(_cli("eval", "barn", "--barn-dir", str(barn_dir), "--worlds", "1", "--runs", "2", "--json", out,
                          "--resume"))
    assert f"{rows}:3: key 'metric_paper'" in line


# -- replay and calibrate ----------------------------------------------------------------------

def _foreign_rrd(path: Path) -> Path:
    import rerun as rr

    rec = rr.RecordingStream("someone-else")
    rec.save(str(path))
    rec.log("points", rr.Points3D([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]))
    rec.flush()   # written through before the file is read
    del rec
    return path


def test_a_rerun_file_that_is_no_episode_of_ours_is_said_so(tmp_path):
    from cerlp_vln.app.replay_log import read_episode, require_episode

    rrd = _foreign_rrd(tmp_path / "other.rrd")
    with pytest.raises(InputError, match="other.rrd: a rerun recording, but not an episode log of cerlp-vln"):
        require_episode(read_episode(rrd))
    for extra in ([], ["--rescore"]):
        assert "not an episode log" in _one_line(_cli("replay", str(rrd), *extra))
    logs = tmp_path / "logs"
    logs.mkdir()
    rrd.rename(logs / "other.rrd")
    assert "not an episode log" in _one_line(_cli("eval", "vln", "--logs", str(logs)))


def test_impossible_board_distances_are_refused_naming_the_option():
    for argv, option in ((["--near", "1e6", "--far", "2e6"], "argument --near"), (["--near", "50", "--far", "90"], "--far"),
                         (["--near", "0.01"], "--near"), (["--far", "40"], "--far"),
                         (["--depth-model", "nosuch"], "--depth-model")):
        line = _one_line(_cli("calibrate", "--sim", *argv))
        assert line.split(": error: ")[1].startswith(option), line


def test_a_failed_fit_is_an_error_never_a_nan_calibration(tmp_path):
    """Boards the detector cannot read (a marker of 2 cm at the default distances): no finite fit,
    so calibrate --sim stops with one line before its evaluation and writes nothing."""
    from cerlp_vln.app.assembly import SimCalibrationConfig
    from cerlp_vln.embodiment import load_embodiment
    from cerlp_vln.evaluation.sim_calibration import run_sim_calibration
    from cerlp_vln.perception.depth.simulated import SimulatedRelativeDepth

    cfg = SimCalibrationConfig(marker_size_m=0.02, views_per_distance=1, supersample=1, test_rooms=1)
    with pytest.raises(CerlpError, match="camera front: no calibration from boards at --near 1 / --far 3 m"):
        run_sim_calibration(load_embodiment("jackal"), SimulatedRelativeDepth(seed=0), cfg)


# -- bag replay --------------------------------------------------------------------------------

@pytest.mark.parametrize("damage", ["truncate", "yaml", "version", "type", "alias"])
def test_damaged_bag_metadata_is_one_line_and_leaves_no_log(tmp_path, damage):
    pytest.importorskip("rosbags", reason="rosbags not installed (the ROS extra)")
    from tests.ros.test_bag_replay import write_bag

    bag = tmp_path / "bag"
    write_bag(bag, "mcap")
    meta = bag / "metadata.yaml"
    text = meta.read_text()
    meta.write_text({"truncate": text[:len(text) // 2], "yaml": "rosbag2_bagfile_information: [1\n",
                     "version": text.replace("version: 9", "version: 99"),
                     "type": text.replace("nanoseconds_since_epoch: 100000000000", "nanoseconds_since_epoch: x"),
                     "alias": "a: &a [1, 2]\nb: [*a, *a]\n" + text,
                     }[damage])
    logs = tmp_path / "logs"
    line = _one_line(_cli("replay", str(bag), "--depth", "ground-truth", "--planner", "dwa", "--robot", "jackal",
                          "--scorer", "none", "--out", str(logs)))
    assert f"{bag}: its rosbag2 metadata cannot be read" in line
    assert not logs.exists()


def test_a_refused_bag_leaves_no_log(tmp_path):
    pytest.importorskip("rosbags", reason="rosbags not installed (the ROS extra)")
    from tests.ros.test_bag_replay import write_bag

    bag = tmp_path / "bag"
    write_bag(bag, "mcap")
    params = tmp_path / "params.yaml"
    params.write_text("cerlp_vln:\n  ros__parameters:\n    odom_topic: robot/odom\n    use_lidar: false\n")
    logs = tmp_path / "logs"
    line = _one_line(_cli("replay", str(bag), "--params-file", str(params), "--depth", "ground-truth", "--planner",
                          "dwa", "--robot", "jackal", "--scorer", "none", "--out", str(logs)))
    assert "no odometry topic 'robot/odom'" in line
    assert not logs.exists()


def test_barn_worlds_of_impossible_size_are_refused_before_they_are_read(tmp_path, barn_dir):
    """A world of more cylinders than any BARN world (the kernels test each one every tick) and a
    path file whose header claims millions of cells: refused naming the file."""
    import numpy as np

    from cerlp_vln.sim.barn import MAX_CYLINDERS, load_world
    from tests.hostile_files import forged_npy

    (tmp_path / "cylinder_files").mkdir()
    (tmp_path / "path_files").mkdir()
    good = (barn_dir / "cylinder_files" / "cylinders_1.csv").read_text().splitlines()
    rows = good[1:] * (MAX_CYLINDERS // (len(good) - 1) + 1)
    (tmp_path / "cylinder_files" / "cylinders_1.csv").write_text("\n".join([good[0], *rows]) + "\n")
    np.save(tmp_path / "path_files" / "path_1.npy", np.zeros((3, 2)))
    with pytest.raises(InputError, match=r"cylinders_1\.csv: more than 10,000 cylinders"):
        load_world(tmp_path, 1)
    (tmp_path / "cylinder_files" / "cylinders_2.csv").write_text("\n".join(good) + "\n")
    (tmp_path / "path_files" / "path_2.npy").write_bytes(forged_npy((10 ** 7, 2)))
    with pytest.raises(InputError, match=r"path_2\.npy: 10,000,000 cells"):
        load_world(tmp_path, 2)
