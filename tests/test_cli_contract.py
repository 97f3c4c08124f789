"""The README's contract, end to end: "Bad input exits with code 2 and one line that names the
file, key or option at fault." Every subcommand on a table of bad inputs, each in its own
process (`python -m cerlp_vln`): exit 2, one line on stderr naming the culprit, no traceback,
and no output file left behind. The cases fail before any real work, so each costs the
interpreter's start (~0.3 s); they run two at a time.
"""

from __future__ import annotations

import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
import yaml

from cerlp_vln.config import CONFIG_ROOT
from tests.hostile_files import billion_laughs

REPO = Path(__file__).resolve().parents[1]
CAMERA = CONFIG_ROOT / "cameras" / "orbbec_femto_bolt_rgb.yaml"

# (argv, culprits that the one line must name). Placeholders: {d} the inputs folder, {out} a
# fresh folder of the case's own (which must stay empty), {ro} an unwritable folder, {barn}
# the BARN dataset.
CASES = [
    # run
    (["run", "find a chair", "--scene", "-1"], ["--scene"]),
    (["run", "find a chair", "--scene", "{d}/scene.yaml"], ["scene.yaml", "n_furniture"]),
    (["run", "find a chair", "--scene", "{d}/apartment.yaml"], ["apartment.yaml", "door_width_m"]),
    (["run", "find a chair", "--scene", "{d}/narrow.yaml", "--robot", "dmr4", "--out", "{out}"],
     ["door_width_m", "dmr4"]),
    (["run", "find a chair", "--max-time", "-5"], ["--max-time"]),
    (["run", "find a chair", "--no-log", "--planner-set", "weights={d}/none.pt"], ["--planner-set", "weights", "none.pt"]),
    (["run", "find a chair", "--out", "{d}/afile"], ["--out", "afile"]),
    (["run", "find a chair", "--out", "{ro}/logs"], ["--out"]),
    (["run", "find a chair", "--robot", "some/dir/jackal.yaml", "--out", "{out}"], ["some/dir/jackal.yaml"]),
    (["run", "find a chair", "--set", "stop.k=abc", "--out", "{out}"], ["--set stop.k=abc"]),
    (["run", "find a chair", "--vln-config", "{d}/bad.yaml", "--out", "{out}"], ["bad.yaml:3"]),
    (["run", "find a chair", "--decision-latency-s", "0.5", "--out", "{out}"], ["--decision-latency-s", "async"]),
    (["run", "find a chair", "--decisions", "async", "--decision-latency-s", "5", "--out", "{out}"],
     ["--decision-latency-s 5"]),
    (["run", "find a chair, not the sofa", "--out", "{out}"], ["negation"]),
    (["eval", "vln", "--targets", "7", "--json", "{out}/e.json"], ["--targets"]),
    # replay
    (["replay", "{d}/garbage.rrd"], ["garbage.rrd"]),
    (["replay", "{d}/text.rrd"], ["text.rrd", "RRF2"]),
    (["replay", "{d}/missing.rrd"], ["missing.rrd"]),
    (["replay", "{d}/garbage.rrd", "--plot", "{out}/x.txt"], ["--plot", "x.txt"]),
    (["run", "find a chair", "--log", "huge"], ["--log"]),
    # eval barn
    (["eval", "barn", "--barn-dir", "{barn}", "--seed", "-1"], ["--seed"]),
    (["eval", "barn", "--barn-dir", "{barn}", "--v-max", "inf"], ["--v-max"]),
    (["eval", "barn", "--barn-dir", "{barn}", "--worlds", ""], ["--worlds"]),
    (["eval", "barn", "--barn-dir", "{barn}", "--worlds", "1", "--json", "{ro}/x.json"], ["--json"]),
    (["eval", "barn", "--barn-dir", "{barn}", "--worlds", "1", "--json", "{d}/adir"], ["--json", "adir"]),
    (["eval", "barn", "--barn-dir", "{barn}", "--worlds", "1", "--planner-set", "foo=1"], ["--planner-set foo=1"]),
    (["eval", "barn", "--barn-dir", "{d}/nobarn"], ["--barn-dir", "nobarn"]),
    (["eval", "barn", "--barn-dir", "{d}/emptybarn"], ["emptybarn", "no world"]),
    # eval vln
    (["eval", "vln", "--seed", "-1"], ["--seed"]),
    (["eval", "vln", "--episodes", "0"], ["--episodes"]),
    (["eval", "vln", "--json", "{d}/adir"], ["--json", "adir"]),
    (["eval", "vln", "--json", "{d}/afile/x.json"], ["--json", "afile"]),
    (["eval", "vln", "--plot", "{out}/x.txt"], ["--plot", "x.txt"]),
    (["eval", "vln", "--planner", "nosuch", "--json", "{out}/x.json"], ["--planner", "nosuch"]),
    (["eval", "vln", "--logs", "{d}/nologs"], ["--logs", "nologs"]),
    (["eval", "vln", "--planner", "dwa", "--planner-set", "foo=1"], ["--planner-set foo=1"]),
    (["eval", "vln", "--planner-set", "weights={d}/none.pt"], ["--planner-set", "weights", "none.pt"]),
    (["eval", "vln", "--report", "{d}/afile"], ["--report", "afile"]),
    (["eval", "vln", "--report", "{ro}/rep"], ["--report"]),
    (["eval", "barn", "--barn-dir", "{barn}", "--worlds", "1", "--report", "{d}/afile"], ["--report", "afile"]),
    (["eval", "vln", "--scene-kind", "house"], ["--scene-kind"]),
    # calibrate
    (["calibrate", "--min-spread", "-5"], ["--min-spread"]),
    (["calibrate", "--ridge", "nan"], ["--ridge"]),
    (["calibrate", "--camera", "{d}/bad.yaml", "--images", "{d}", "--marker-size", "0.3", "--rel-depth", "{d}"],
     ["bad.yaml:3"]),
    (["calibrate", "--camera", "{d}/camstr.yaml", "--images", "{d}", "--marker-size", "0.3", "--rel-depth", "{d}"],
     ["camstr.yaml", "camera_matrix.data[0]"]),
    (["calibrate", "--camera", str(CAMERA), "--images", "{d}", "--marker-size", "0.3", "--rel-depth", "{d}",
      "--out", "{d}/adir"], ["--out", "adir"]),
    (["calibrate", "--camera", str(CAMERA), "--images", "{d}", "--marker-size", "0.3", "--rel-depth", "{d}",
      "--out", "{ro}/cal.yaml"], ["--out"]),
    (["calibrate", "--sim", "--out", "{ro}/sim.json"], ["--out"]),
    # scan
    (["scan", "--robot", "dmr6", "--example", "--bins", "0"], ["--bins"]),
    (["scan", "--robot", "dmr6", "--example", "--bins", "-5"], ["--bins"]),
    (["scan", "--robot", "dmr6", "--example", "--plot", "{ro}/x.png"], ["--plot"]),
    (["scan", "--robot", "dmr6", "--example", "--plot", "{out}/x.txt"], ["--plot"]),
    (["scan", "--robot", "my/jackal.yaml", "--example"], ["my/jackal.yaml"]),
    (["scan", "--robot", "dmr6", "--depth", "{d}/zero.npy"], ["zero.npy", "empty"]),
    (["scan", "--robot", "dmr6", "--depth", "{d}/npz.npy"], ["npz.npy", ".npz"]),
    (["scan", "--robot", "dmr6", "--depth", "{d}/complex.npy"], ["complex.npy", "complex"]),
    (["scan", "--robot", "dmr6", "--depth", "{d}/empty.npy"], ["empty.npy"]),
    (["scan", "--robot", "dmr6", "--depth", "{d}/text.npy"], ["text.npy", "NumPy header"]),
    (["scan", "--robot", "dmr6", "--rel-depth", "{d}/rel.npy", "--calibration", "{d}/nan_cal.yaml"],
     ["nan_cal.yaml", "s1"]),
    # train
    (["train", "--minutes", "0"], ["--minutes"]),
    (["train", "--seed", "-1"], ["--seed"]),
    (["train", "--config", "{d}/bad.yaml"], ["bad.yaml:3"]),
    # bench, ros, sim-ros
    (["bench", "nosuch"], ["nosuch"]),
    (["ros", "--params-file", "{d}/missing.yaml"], ["missing.yaml"]),
    (["ros", "--params-file", "{d}/bad.yaml"], ["bad.yaml:3"]),
    (["sim-ros", "--seed", "-1"], ["--seed"]),
    (["sim-ros", "--real-time-factor", "0"], ["--real-time-factor"]),
    # hostile input: loading never runs code (weights, checkpoints, CLIP checkpoints)
    (["train", "--resume", "--out", "{d}/evil_run"], ["evil_run/imitation.pt", "refused"]),
    (["train", "--phase", "sac", "--resume", "--out", "{d}/evil_sac"], ["evil_sac/checkpoint.pt", "refused"]),
    (["train", "--resume", "--out", "{d}/trunc_run"], ["trunc_run/imitation.pt", "not a readable"]),
    (["train", "--init-actor", "{d}/evil_policy.pt", "--out", "{out}"], ["evil_policy.pt", "refused"]),
    (["train", "--seed", "18446744073709551616", "--out", "{out}"], ["--seed"]),
    (["train", "--set", "imitation.lr=-1", "--out", "{out}"], ["imitation.lr"]),
    # train data / scorer / depth: the perception models
    (["train", "data", "--out", "{out}/d", "--seed", "5"], ["--seed"]),
    (["train", "data", "--out", "{d}/afile"], ["--out", "afile"]),
    (["train", "data", "--out", "{out}/d", "--apartment-share", "2"], ["--apartment-share"]),
    (["train", "scorer", "--data", "{d}/adir", "--held-out", "{d}/adir", "--out", "{out}/s"], ["adir", "manifest.json"]),
    (["train", "depth", "--data", "{d}/adir", "--held-out", "{d}/adir", "--out", "{out}/s"], ["adir", "manifest.json"]),
    (["train", "depth", "--data", "{d}/adir", "--held-out", "{d}/adir", "--batch", "0"], ["--batch"]),
    (["train", "depth", "--data", "{d}/adir", "--held-out", "{d}/adir", "--batch-affine", "1.5"], ["--batch-affine"]),
    (["train", "depth", "--data", "{d}/adir", "--held-out", "{d}/adir", "--grad-weight", "-1"], ["--grad-weight"]),
    (["train", "depth", "--data", "{d}/adir", "--held-out", "{d}/adir", "--arch", "vit"], ["--arch"]),
    (["run", "find a chair", "--perception", "learned", "--scorer", "oracle", "--out", "{out}"],
     ["--perception", "--scorer"]),
    (["eval", "vln", "--perception", "privileged", "--depth", "sim-trained", "--json", "{out}/e.json"],
     ["--perception", "--depth"]),
    (["calibrate", "--perception", "learned"], ["--perception", "--sim"]),
    (["run", "find a chair", "--planner-set", "weights={d}/evil_policy.pt", "--out", "{out}"],
     ["evil_policy.pt", "refused"]),
    (["eval", "vln", "--planner-set", "weights={d}/neg_policy.pt", "--json", "{out}/x.json"],
     ["neg_policy.json", "network.hidden"]),
    (["run", "find a chair", "--scorer", "clip", "--clip-weights", "{d}/evil_clip.pt", "--out", "{out}"],
     ["evil_clip.pt", "refused"]),
    # named weights that do not load are an error under auto too (not a silent switch to the oracle)
    (["run", "find a chair", "--clip-weights", "{d}/evil_clip.pt", "--out", "{out}"], ["evil_clip.pt", "refused"]),
    # hostile input: configs (YAML aliases, ranges, physically impossible values)
    (["run", "find a chair", "--vln-config", "{d}/laughs.yaml", "--set", "stop.k=4", "--out", "{out}"],
     ["laughs.yaml:1", "anchors and aliases"]),
    (["train", "--config", "{d}/laughs.yaml", "--set", "seed=1", "--out", "{out}/t"], ["laughs.yaml:1", "aliases"]),
    (["ros", "--params-file", "{d}/laughs.yaml"], ["laughs.yaml:1", "aliases"]),
    (["run", "find a chair", "--set", "stop.k=*a", "--out", "{out}"], ["--set", "stop.k", "aliases"]),
    (["run", "find a chair", "--robot", "{d}/robot_w1.yaml", "--out", "{out}"], ["cam_w1.yaml", "image_width"]),
    (["run", "find a chair", "--planner", "dwa", "--planner-set", "global_path.resolution_m=0", "--out", "{out}"],
     ["--planner-set", "global_path.resolution_m"]),
    (["run", "find a chair", "--safety-config", "{d}/safety_robots.yaml", "--out", "{out}"],
     ["safety_robots.yaml", "robots.dmr1"]),
    # hostile input: evaluations, rows files, reports, replay, calibrate (outputs, counts, resume)
    (["eval", "vln", "--episodes", "1000000000"], ["--episodes"]),
    (["eval", "barn", "--barn-dir", "{barn}", "--runs", "1000000000"], ["--runs"]),
    (["eval", "vln", "--episodes", "100000", "--robot", "dmr1", "--robot", "dmr2"], ["--episodes", "2 robots"]),
    (["eval", "vln", "--json", "{out}/x.json", "--report", "{out}/x.json"], ["--json", "--report"]),
    (["eval", "vln", "--json", "{out}/f.png", "--plot", "{out}/f.png"], ["--json", "--plot"]),
    (["eval", "vln", "--json", "{out}/r/results.json", "--report", "{out}/r"], ["--json", "--report", "results.json"]),
    (["eval", "vln", "--log-dir", "{out}/x.json", "--json", "{out}/x.json"], ["--log-dir", "--json"]),
    (["eval", "barn", "--barn-dir", "{barn}", "--worlds", "1", "--json", "{out}/x", "--plot", "{out}/x"],
     ["--json", "--plot"]),
    (["eval", "vln", "--report", "{d}/userpage"], ["--report", "userpage", "--force"]),
    (["eval", "barn", "--barn-dir", "{barn}", "--worlds", "1", "--report", "{d}/userpage"], ["--report", "userpage"]),
    (["eval", "barn", "--barn-dir", "{barn}", "--planner", "dwa", "--worlds", "1", "--json", "{d}/forged.json",
      "--resume"], ["forged.rows.jsonl:2", "key 'status'"]),
    (["replay", "{d}/foreign.rrd"], ["foreign.rrd", "not an episode log"]),
    (["replay", "{d}/foreign.rrd", "--rescore"], ["foreign.rrd", "not an episode log"]),
    (["eval", "vln", "--logs", "{d}/foreign"], ["foreign.rrd", "not an episode log"]),
    (["calibrate", "--sim", "--near", "1e6", "--far", "2e6"], ["--near", "<= 100"]),
    (["calibrate", "--sim", "--near", "50", "--far", "90"], ["--far"]),
    (["calibrate", "--sim", "--near", "0.01"], ["--near"]),
    (["calibrate", "--sim", "--test-rooms", "1000000000"], ["--test-rooms"]),
    (["calibrate", "--sim", "--depth-model", "nosuch"], ["--depth-model"]),
    (["calibrate", "--camera", str(CAMERA), "--images", "{d}", "--marker-size", "0.3", "--depth-model", "nosuch"],
     ["--depth-model", "nosuch"]),
    (["replay", "{d}/badbag", "--depth", "ground-truth", "--out", "{out}/logs"], ["badbag"]),
    # hostile input: run, ros, sim-ros, prompts (culprits named, nothing ignored, validation before work)
    (["run", "find a unicorn", "--out", "{out}"], ["instruction", "unicorn"]),
    (["run", os.fsdecode(b"find a \xff chair"), "--out", "{out}"], ["instruction", "UTF-8"]),
    (["run", "find a chair", "--set", "camera=nosuchcam", "--out", "{out}"], ["--set camera=nosuchcam", "front"]),
    (["run", "find a chair", "--set", "scorer=nosuch", "--out", "{out}"], ["--set scorer=nosuch", "scorer"]),
    (["run", "find a chair", "--set", "=5", "--out", "{out}"], ["--set =5"]),
    (["run", "find a chair", "--set", "policy=PAPER", "--out", "{out}"], ["--set policy=PAPER", "policy"]),
    (["run", "find a chair", "--depth", "nosuch", "--out", "{out}"], ["--depth", "nosuch"]),
    (["run", "find a chair", "--planner-set", "weights={d}/junk.pt", "--out", "{out}"], ["--planner-set", "junk.pt"]),
    (["run", "find a chair", "--vln-config", "{d}/vln_prompts.yaml", "--out", "{out}"], ["badprompts.yaml", "templates"]),
    (["run", "find a chair", "--safety-config", "{d}/badsafety.yaml", "--out", "{out}"], ["badsafety.yaml"]),
    (["run", "find a chair", "--out", "{out}/" + "x" * 300], ["--out", "255"]),
    (["eval", "vln", "--vln-config", "{d}/vln_prompts.yaml", "--json", "{out}/x.json"], ["badprompts.yaml"]),
    (["ros", "--params-file", "{d}/robto.yaml"], ["robto.yaml", "robto"]),
    (["ros", "--params-file", "{d}/othernode.yaml"], ["othernode.yaml", "cerlp_vln"]),
    (["ros", "--params-file", "{d}/camtopic.yaml"], ["camtopic.yaml", "image_topic", "{cam}"]),
    (["ros", "--params-file", "{d}/rate.yaml"], ["rate.yaml", "rate_hz"]),
    (["ros", "--depth", "nosuch"], ["parameter depth", "nosuch"]),
    (["ros", "--robot", "nosuch"], ["parameter robot", "nosuch"]),
    (["sim-ros", "--params-file", "{d}/simwidth.yaml"], ["simwidth.yaml", "render_width"]),
    (["sim-ros", "--real-time-factor", "1e9"], ["--real-time-factor"]),
    # hostile input: found by the property test and the review
    (["eval", "student", "--weights", "v9"], ["--weights", "'v9'", "v1, v2"]),
    (["eval", "student", "--episodes", "0"], ["--episodes"]),
    (["eval", "student", "--config", "{d}/bad.yaml"], ["bad.yaml:3"]),
    (["eval", "student", "--json", "{d}/adir"], ["--json", "adir"]),
    (["eval", "bodies", "--robots", "dmr1,nosuch"], ["--robots nosuch"]),
    (["eval", "bodies", "--planners", "dwa,warp"], ["--planners", "warp"]),
    (["eval", "bodies", "--weights", "v9"], ["--weights", "'v9'", "v1, v2"]),
    (["eval", "bodies", "--episodes", "1000001"], ["--episodes"]),
    (["eval", "bodies", "--json", "{d}/adir"], ["--json", "adir"]),
    (["run", "find a chair", "--planner-set", "weights=v9", "--out", "{out}"], ["--planner-set", "'v9'", "v1, v2"]),
    (["eval", "barn", "--barn-dir", "{barn}", "--worlds", "1", "--planner", "dclp", "--planner-set", "weights=v9"],
     ["--planner-set", "'v9'", "v1, v2"]),
    (["run", "find a chair", "--planner", "dwa", "--planner-set", "v_min_mps=5", "--out", "{out}"],
     ["--planner-set", "v_min_mps", "v_max"]),
    (["calibrate", "--sim", "--marker-size", "1e-300"], ["--marker-size"]),
    (["calibrate", "--sim", "--edge-blur", "1e9"], ["--edge-blur"]),
    (["calibrate", "--camera", str(CAMERA), "--images", "{d}/pngbomb", "--marker-size", "0.3", "--rel-depth",
      "{d}/pngbomb"], ["board.png", "20000 x 20000"]),
    (["calibrate", "--camera", str(CAMERA), "--images", "{d}/pnghalf", "--marker-size", "0.3", "--rel-depth",
      "{d}/pnghalf"], ["board.png", "truncated"]),
]


def _inputs(d: Path) -> None:
    (d / "afile").write_text("x")
    (d / "adir").mkdir()
    (d / "emptybarn" / "cylinder_files").mkdir(parents=True)
    (d / "bad.yaml").write_text("image_width: 640\nimage_height: [360\n")
    (d / "scene.yaml").write_text("seed: 3\nn_furniture: [2, 4]\n")
    (d / "apartment.yaml").write_text("kind: apartment\nseed: 3\ndoor_width_m: 5\n")
    (d / "narrow.yaml").write_text("kind: apartment\nseed: 3\ndoor_width_m: 0.8\n")
    cam = yaml.safe_load(CAMERA.read_text())
    cam["camera_matrix"]["data"][0] = "abc"
    (d / "camstr.yaml").write_text(yaml.safe_dump(cam))
    (d / "nan_cal.yaml").write_text("s1: .nan\ns2: 0.1\n")
    (d / "zero.npy").write_bytes(b"")
    np.savez(d / "npz.npz", a=np.zeros((4, 4)))
    (d / "npz.npz").rename(d / "npz.npy")
    np.save(d / "complex.npy", np.ones((4, 4)) * (1 + 2j))
    np.save(d / "empty.npy", np.zeros((0, 0)))
    np.save(d / "rel.npy", np.ones((4, 4)))
    (d / "text.npy").write_text("hello\n")
    (d / "text.rrd").write_text("hello\n")
    (d / "garbage.rrd").write_bytes(b"RRF2\x00\x29\x00\x00\x01\x02\x00\x00" + bytes(range(256)) * 8)
    from tests.test_hostile_loading import write_hostile_inputs

    write_hostile_inputs(d)
    (d / "junk.pt").write_bytes(b"not a checkpoint")
    (d / "badprompts.yaml").write_text("templates: [a photo]\nbackground: [a wall]\nclasses: {chair: []}\n")
    (d / "vln_prompts.yaml").write_text(f"prompts: {d / 'badprompts.yaml'}\n")
    (d / "badsafety.yaml").write_text("collision_monitor: {nosuch: 1}\n")
    (d / "robto.yaml").write_text("cerlp_vln:\n  ros__parameters:\n    robto: dmr2\n")
    (d / "othernode.yaml").write_text("other_node:\n  ros__parameters:\n    robot: dmr2\n")
    (d / "camtopic.yaml").write_text("cerlp_vln:\n  ros__parameters:\n    image_topic: '{cam}/image_raw'\n")
    (d / "rate.yaml").write_text("cerlp_vln:\n  ros__parameters:\n    rate_hz: 1.0e9\n")
    (d / "simwidth.yaml").write_text("sim_ros:\n  ros__parameters:\n    render_width: 0\n")
    (d / "laughs.yaml").write_text(billion_laughs())
    (d / "cam_w1.yaml").write_text(CAMERA.read_text().replace("image_width: 640", "image_width: 1"))
    (d / "robot_w1.yaml").write_text((CONFIG_ROOT / "robots" / "dmr6.yaml").read_text()
                                     .replace("camera_info: orbbec_femto_bolt_rgb", "camera_info: cam_w1.yaml"))
    (d / "safety_robots.yaml").write_text("robots: {dmr1: 5}\n")
    _hostile_output_inputs(d)
    _image_inputs(d)


def _image_inputs(d: Path) -> None:
    """Calibration image folders: a PNG whose header claims 20000 x 20000 pixels, and half a PNG."""
    import cv2

    from tests.hostile_files import png_header

    for name, data in [("pngbomb", png_header(20000, 20000)),
                       ("pnghalf", cv2.imencode(".png", np.full((48, 64, 3), 90, np.uint8))[1].tobytes()[:60])]:
        (d / name).mkdir()
        (d / name / "board.png").write_bytes(data)
        np.save(d / name / "board.npy", np.ones((48, 64), np.float32))


def _hostile_output_inputs(d: Path) -> None:
    """Inputs of the evaluation, replay and bag cases: a user's own page, a forged rows file, a rerun file of someone else, a bag
    with damaged metadata."""
    import json

    import rerun as rr

    from cerlp_vln.evaluation.barn import TrialSpec, resume_config
    from tests.conftest import BARN_DIR

    (d / "userpage").mkdir()
    (d / "userpage" / "index.html").write_text("<html>my own page</html>")
    # eval barn --planner dwa --worlds 1's header, and a row lacking its status
    head = {"rows_of": "eval barn",
            "config": json.loads(json.dumps(resume_config([TrialSpec(str(BARN_DIR), 1, 0, "dwa", "jackal", 0.5, 0)])))}
    (d / "forged.rows.jsonl").write_text(json.dumps(head) + "\n" + json.dumps({"world": 1, "run": 0}) + "\n")
    rec = rr.RecordingStream("someone-else")
    rec.save(str(d / "foreign.rrd"))
    rec.log("points", rr.Points3D([[0.0, 0.0, 0.0]]))
    rec.flush()   # written through before the file is read
    del rec
    (d / "foreign").mkdir()
    (d / "foreign" / "foreign.rrd").write_bytes((d / "foreign.rrd").read_bytes())
    (d / "badbag").mkdir()
    (d / "badbag" / "metadata.yaml").write_text("rosbag2_bagfile_information: [1\n")


def _run(argv: list[str], cwd: Path) -> subprocess.CompletedProcess:
    """One CLI call in a fresh process, running this checkout's package; a case that runs on
    (a bad input taken for a real job) is a failure, not a hang."""
    env = {**os.environ, "PYTHONPATH": str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    try:
        return subprocess.run([sys.executable, "-m", "cerlp_vln", *argv], capture_output=True, text=True, env=env,
                              cwd=cwd, timeout=60)
    except subprocess.TimeoutExpired:
        return subprocess.CompletedProcess(argv, None, "", "(still running after 60 s: it took the input for a job)")


def test_every_subcommand_refuses_bad_input_with_one_line(tmp_path):
    from tests.conftest import BARN_DIR

    d = tmp_path / "in"
    d.mkdir()
    _inputs(d)
    from tests.conftest import unwritable_folder

    ro = unwritable_folder(tmp_path)
    barn = BARN_DIR if (BARN_DIR / "cylinder_files").is_dir() else None
    jobs = []
    for i, (argv, culprits) in enumerate(CASES):
        text = " ".join(argv)
        if ("{ro}" in text and ro is None) or ("{barn}" in text and barn is None):
            continue
        out = tmp_path / f"out{i}"
        out.mkdir()
        subst = {"{d}": str(d), "{out}": str(out), "{ro}": str(ro), "{barn}": str(barn)}
        args = []
        for a in argv:
            for k, v in subst.items():
                a = a.replace(k, v)
            args.append(a)
        jobs.append((args, [c.replace("{d}", str(d)) for c in culprits], out))
    before = sorted(p.relative_to(d) for p in d.rglob("*"))
    with ThreadPoolExecutor(2) as pool:
        results = list(pool.map(lambda job: _run(job[0], job[2]), jobs))
    failures = []
    for (args, culprits, out), res in zip(jobs, results):
        lines = [l for l in res.stderr.splitlines() if l.strip()]
        problems = []
        if res.returncode != 2:
            problems.append(f"exit {res.returncode}")
        if len(lines) != 1:
            problems.append(f"{len(lines)} stderr lines")
        if "Traceback" in res.stderr:
            problems.append("traceback")
        missing = [c for c in culprits if not lines or c not in lines[0]]
        if missing:
            problems.append(f"does not name {missing}")
        if any(out.iterdir()):
            problems.append(f"left {[p.name for p in out.iterdir()]}")
        if problems:
            failures.append(f"cerlp-vln {' '.join(args)}: {'; '.join(problems)}\n    stderr: {res.stderr.strip()[:400]}")
    assert sorted(p.relative_to(d) for p in d.rglob("*")) == before, "a case wrote into the inputs folder"
    assert not failures, "\n".join(failures)
    assert len(jobs) >= 40


@pytest.mark.slow
def test_a_refused_run_leaves_no_recording(tmp_path):
    """`run "find a unicorn"` (the instruction is checked once the robot's navigator is built,
    a few seconds in): refused, and no .rrd of an episode that never ran."""
    res = _run(["run", "find a unicorn", "--planner", "dwa", "--depth", "ground-truth", "--out", str(tmp_path / "logs")],
               tmp_path)
    lines = [l for l in res.stderr.splitlines() if l.strip()]
    assert res.returncode == 2 and len(lines) == 1 and "unicorn" in lines[0], res.stderr
    assert not list(tmp_path.iterdir())
