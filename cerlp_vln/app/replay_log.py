"""Read an episode's .rrd back from the file alone (rerun's chunk reader), complete or truncated."""

from __future__ import annotations

import json
import struct
import tempfile
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cerlp_vln.app.records import REGIONS, EpisodeSummary, EpisodeTrace, path_length_m, summary_targets
from cerlp_vln.errors import InputError
from cerlp_vln.fileio import decode_image



@dataclass
class EpisodeLog:
    """Per-tick arrays of a logged episode (NaN where a tick did not log that value)."""

    path: Path
    ticks: np.ndarray                 # (n,)
    sim_time_s: np.ndarray            # (n,)
    poses_world: np.ndarray           # (n, 3)
    cmds: np.ndarray                  # (n, 2)
    region_scores: np.ndarray         # (n, 3)
    decisions: list[tuple[int, str]]
    images_jpeg: dict[str, list[tuple[int, bytes]]] = field(default_factory=dict)
    segmentation: dict[str, dict[int, np.ndarray]] = field(default_factory=dict)  # camera -> tick -> ids
    depth_m: dict[str, dict[int, np.ndarray]] = field(default_factory=dict)  # camera -> tick -> (H, W) m, 0: none
    decision_values: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))  # (n, 4) theta, d, best, stop
    scan_ranges: list[np.ndarray | None] = field(default_factory=list)  # per tick float32 (bins,), None: not logged
    config: dict = field(default_factory=dict)
    scene: dict = field(default_factory=dict)
    instruction: str = ""
    summary: dict | None = None
    people: np.ndarray | None = None  # (n, P, 3) x, y, radius of the walking people per tick (None: nobody)


def _column(table: dict, name: str, n: int, width: int) -> np.ndarray:
    out = np.full((n, width), np.nan)
    for i, v in enumerate(table.get(name, [None] * n)):
        if v is not None and len(v) == width:
            out[i] = v
    return out


def _first_text(static: dict, entity: str) -> str | None:
    vals = static.get(f"/{entity}:TextDocument:text") or [None]
    return vals[0][0] if vals[0] else None


_HEADER = 12                 # "RRF2", version, options
_MESSAGE_KINDS = (1, 2, 3)   # SetStoreInfo, ArrowMsg, BlueprintActivationCommand; 0 ends the stream


def _message_ends(data: bytes) -> list[int]:
    """End offsets of the whole messages of an .rrd, in order, up to the end-of-stream marker.

    RRD framing of rerun 0.41 (pinned): a 12-byte file header ``RRF2...``, then messages of a
    16-byte header (u64 kind, u64 payload length, little-endian) and the payload; kind 0 ends
    the stream (the footer follows it). A message cut short, or a header that is not one (an
    unknown kind: garbage), ends the list.
    """
    ends, off = [], _HEADER
    while off + 16 <= len(data):
        kind, length = struct.unpack_from("<QQ", data, off)
        if kind not in _MESSAGE_KINDS or off + 16 + length > len(data):
            break
        off += 16 + length
        ends.append(off)
    return ends


def complete_frames_prefix(data: bytes) -> bytes:
    """The longest prefix of an .rrd made of whole messages (a process killed mid-write cuts one)."""
    ends = _message_ends(data)
    return data[:ends[-1] if ends else _HEADER]


# -- decoding, in a child process ----------------------------------------------------------------
# rerun 0.41 is built with panic=abort: a damaged Arrow message can make its decoder abort the
# whole process (e.g. "the offset of the new Buffer cannot exceed the existing length"), which no
# Python code can catch. So every .rrd is decoded in a child process: if that dies, the parent
# knows which prefix killed it and goes on with a shorter one. The child also takes rerun's
# native log lines (WARN/ERROR on stderr) with it, so the CLI still prints one line.

def _load_tables(path: Path) -> tuple[dict, dict]:
    import rerun.chunk as rc

    with warnings.catch_warnings():  # a crashed run leaves no footer: the reader warns, then scans
        warnings.simplefilter("ignore")
        store = rc.RrdReader(path).stream().collect()
        try:
            ticked = store.reader(index="tick").to_arrow_table().to_pydict()
        except Exception:  # noqa: BLE001 (no tick timeline: the episode died before its first tick)
            ticked = {}
        static = store.reader(index=None).to_arrow_table().to_pydict()
    return ticked, static


def _try_tables(path: Path) -> tuple[tuple[dict, dict] | None, bool, str]:
    """(tables or None, whether the file holds no recording yet, the reason it failed)."""
    import rerun.chunk as rc

    try:
        return _load_tables(path), False, ""
    except (KeyboardInterrupt, SystemExit, GeneratorExit):
        raise
    except BaseException as exc:  # noqa: BLE001 (rerun raises several types for a damaged file)
        reason = " ".join(str(exc).split()) or type(exc).__name__
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            empty = not rc.RrdReader(path).recordings()
    except BaseException:  # noqa: BLE001
        empty = False
    return None, empty, reason


def _child_main(argv: list[str]) -> None:
    """The child: ``PATH TMP whole`` or ``PATH TMP bisect LO HI BEST``; prints ``try K`` before
    and ``ok K`` / ``bad K REASON`` after each decode (K = 0: the whole file, else the first K
    messages), then ``tables K`` once it has pickled the tables of the longest readable one
    (BEST: the longest an earlier child found) to TMP/tables.pickle, or ``none``."""
    import pickle

    path, tmp, mode = Path(argv[0]), Path(argv[1]), argv[2]
    say = lambda line: print(line, flush=True)  # noqa: E731
    if mode == "whole":
        say("try 0")
        tables, _, reason = _try_tables(path)
        if tables is not None:
            (tmp / "tables.pickle").write_bytes(pickle.dumps(tables))
            say("ok 0")
            say("tables 0")
            return
        say(f"bad 0 {reason}")
        lo, hi, before = 1, None, 0
    else:
        lo, hi, before = int(argv[3]), int(argv[4]), int(argv[5])
    data = path.read_bytes()
    ends = _message_ends(data)
    hi = len(ends) if hi is None else hi
    prefix, best = tmp / path.name, None
    while lo <= hi:    # the same bisection as the parent's, which resumes it if this process dies
        mid = (lo + hi) // 2
        prefix.write_bytes(data[:ends[mid - 1]])
        say(f"try {mid}")
        tables, empty, reason = _try_tables(prefix)
        if tables is not None or empty:
            say(f"ok {mid}")
            lo = mid + 1
            if tables is not None:
                best = (mid, tables)
        else:
            say(f"bad {mid} {reason}")
            hi = mid - 1
    if best is None and before:   # nothing longer than what an earlier child read: read that again
        prefix.write_bytes(data[:ends[before - 1]])
        tables, _, _ = _try_tables(prefix)
        best = (before, tables) if tables is not None else None
    if best is None:
        say("none")
        return
    (tmp / "tables.pickle").write_bytes(pickle.dumps(best[1]))
    say(f"tables {best[0]}")


def _decode(path: Path) -> tuple[tuple[dict, dict] | None, str]:
    """The tables of the whole file, or of its longest prefix of whole messages that decodes
    (a damaged message makes every prefix holding it fail or abort; a prefix too short to
    hold the recording decodes to nothing); None and the reason when nothing does."""
    import os
    import pickle
    import subprocess
    import sys

    root = str(Path(__file__).resolve().parents[2])   # the child runs this very package
    code = (f"import sys; sys.path.insert(0, {root!r}); "
            "from cerlp_vln.app.replay_log import _child_main; _child_main(sys.argv[1:])")
    n = len(_message_ends(path.read_bytes()))
    reason, lo, hi, best, mode = "", 1, n, 0, ["whole"]
    with tempfile.TemporaryDirectory() as tmp:
        while True:
            env = {**os.environ, "RUST_LOG": "off", "RUST_BACKTRACE": "0"}
            proc = subprocess.run([sys.executable, "-c", code, str(path), tmp, *mode], capture_output=True,
                                  text=True, env=env)
            trying = None
            for line in proc.stdout.splitlines():
                word, _, rest = line.partition(" ")
                if word == "try":
                    trying = int(rest)
                elif word in ("ok", "bad"):
                    k, _, why = rest.partition(" ")
                    trying = None
                    if word == "bad" and (int(k) == 0 or not reason):
                        reason = why
                    if int(k) > 0 and word == "ok":
                        lo, best = int(k) + 1, int(k)
                    elif int(k) > 0:
                        hi = int(k) - 1
                elif word == "tables":
                    return pickle.loads((Path(tmp) / "tables.pickle").read_bytes()), ""
                elif word == "none":
                    return None, reason
            if trying is None:   # finished without tables, or failed outside a decode (should not happen)
                tail = proc.stderr.strip().splitlines()[-1:] if proc.returncode else []
                return None, reason or " ".join(tail) or "nothing decodes"
            # The decoder died (rerun aborts on some damaged messages): that prefix is damaged.
            reason = reason or f"the rerun decoder aborted (exit {proc.returncode})"
            if trying > 0:
                hi = trying - 1
            if lo > hi and not best:
                return None, reason
            mode = ["bisect", str(lo), str(hi), str(best)]


def read_episode(path: str | Path) -> EpisodeLog:
    """Everything a summary or a re-score needs; a file cut short, or damaged part-way, yields
    what was written before the damage; a file with nothing readable is an InputError."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{path}: is a folder, not an .rrd log")
    if not path.is_file():
        raise InputError(f"{path}: no such log file")
    try:
        with path.open("rb") as f:
            head = f.read(4)
    except OSError as err:
        raise InputError(f"{path}: cannot be read ({err.strerror or err})") from None
    if head != b"RRF2":
        raise InputError(f"{path}: not a rerun recording (no RRF2 header)")
    tables, reason = _decode(path)
    if tables is None:
        raise InputError(f"{path}: not a readable rerun recording ({reason})")
    ticked, static = tables
    try:
        return _episode_log(path, ticked, static)
    except InputError as exc:    # a logged image refused by its header
        raise InputError(f"{path}: {exc}") from None
    except (ValueError, TypeError, KeyError, IndexError, AttributeError) as exc:
        raise InputError(f"{path}: not an episode log of cerlp-vln ({type(exc).__name__}: "
                         f"{' '.join(str(exc).split())})") from None


def require_episode(log: EpisodeLog, scene: bool = False) -> EpisodeLog:
    """``log`` if it is an episode of ours (the recorder logs its config and instruction documents
    first), else an InputError saying so, not a summary made up of nothing; ``scene``: one of a
    simulated scene (``run`` / ``eval vln``: its scene document), as ``eval vln --logs`` needs."""
    if not log.config and not log.instruction:
        raise InputError(f"{log.path}: a rerun recording, but not an episode log of cerlp-vln "
                         "(no config or instruction document)")
    if scene and not log.scene.get("target"):
        raise InputError(f"{log.path}: not an episode log of `run` / `eval vln` (no scene document)")
    if scene and not isinstance(log.scene["target"], str):
        raise InputError(f"{log.path}: its scene document is damaged (target {log.scene['target']!r})")
    return log


def _json_dict(text: str | None) -> dict:
    value = json.loads(text) if text else {}
    if not isinstance(value, dict):
        raise ValueError(f"a document holds {type(value).__name__}, not a JSON object")
    return value


def _depths(ticked: dict, n: int) -> dict[str, dict[int, np.ndarray]]:
    """camera -> tick -> logged depth (m) on decision ticks (what ``replay --rescore`` reads; a full
    log has depth every tick, decoded here only where a decision was taken): the lean log's PNG of
    centimetres, or the full log's floats."""
    decided = [v is not None for v in ticked.get("/vln/stop:Scalars:scalars", [None] * n)]
    out: dict[str, dict[int, np.ndarray]] = {}
    for col, vals in ticked.items():
        if not col.startswith("/world/robot/"):
            continue
        cam = col.split("/")[3]
        if col.endswith("/image/depth:EncodedDepthImage:blob"):
            for i, v in enumerate(vals):
                if v and decided[i]:
                    cm = decode_image(bytes(v[0]), f"the depth image of camera {cam}", unchanged=True)
                    out.setdefault(cam, {})[int(ticked["tick"][i])] = cm.astype(np.float32) / 100.0
        elif col.endswith("/image/depth:DepthImage:buffer"):
            fmt = ticked.get(col.replace(":buffer", ":format"), [None] * n)
            for i, v in enumerate(vals):
                if v and fmt[i] and decided[i]:
                    h, w = fmt[i][0]["height"], fmt[i][0]["width"]
                    raw = np.asarray(v[0], dtype=np.uint8)
                    dtype = np.float32 if raw.size == 4 * h * w else np.float64
                    out.setdefault(cam, {})[int(ticked["tick"][i])] = raw.view(dtype).reshape(h, w).astype(np.float32)
    return out


def _episode_log(path: Path, ticked: dict, static: dict) -> EpisodeLog:
    n = len(ticked.get("tick", []))
    sim = ticked.get("sim_time", [None] * n)
    images: dict[str, list[tuple[int, bytes]]] = {}
    for col, vals in ticked.items():
        if col.endswith("/image/rgb:EncodedImage:blob"):
            cam = col.split("/")[3]
            images[cam] = [(int(ticked["tick"][i]), bytes(v[0])) for i, v in enumerate(vals) if v]
    segmentation: dict[str, dict[int, np.ndarray]] = {}
    for col, vals in ticked.items():
        if col.endswith("/image/segmentation:SegmentationImage:buffer"):
            cam = col.split("/")[3]
            fmt = ticked.get(col.replace(":buffer", ":format"), [None] * n)
            for i, v in enumerate(vals):
                if v and fmt[i]:
                    f = fmt[i][0]
                    segmentation.setdefault(cam, {})[int(ticked["tick"][i])] = (
                        np.asarray(v[0], dtype=np.uint8).view(np.int32).reshape(f["height"], f["width"]) - 1)
        if col.startswith("/oracle/") and col.endswith("/segmentation:EncodedImage:blob"):   # ids + 1, PNG
            cam = col.split("/")[2]
            for i, v in enumerate(vals):
                if v:
                    ids = decode_image(bytes(v[0]), f"the segmentation image of camera {cam}", unchanged=True)
                    segmentation.setdefault(cam, {})[int(ticked["tick"][i])] = ids.astype(np.int32) - 1
    depth_m = _depths(ticked, n)
    scans = [np.asarray(v[0]["buffer"], dtype=np.float32) if v else None
             for v in ticked.get("/scan/ranges:Tensor:data", [None] * n)]
    decisions = [(int(ticked["tick"][i]), v[0]) for i, v in enumerate(ticked.get("/decisions:TextLog:text", []))
                 if v]
    config_text = _first_text(static, "config")
    summary_text = _first_text(static, "summary")
    people = None
    pos, radii = ticked.get("/world/people:Points3D:positions"), ticked.get("/world/people:Points3D:radii")
    if pos is not None and radii is not None and all(p is not None for p in pos):
        people = np.stack([np.c_[np.asarray(p, dtype=float).reshape(-1, 3)[:, :2], np.asarray(r, dtype=float)]
                           for p, r in zip(pos, radii)])
    return EpisodeLog(
        path=path,
        ticks=np.asarray(ticked.get("tick", []), dtype=int),
        sim_time_s=np.array([s.total_seconds() if s is not None else np.nan for s in sim], dtype=float),
        poses_world=_column(ticked, "/pose:Scalars:scalars", n, 3),
        cmds=np.c_[_column(ticked, "/cmd/v_mps:Scalars:scalars", n, 1), _column(ticked, "/cmd/w_radps:Scalars:scalars", n, 1)],
        region_scores=np.c_[tuple(_column(ticked, f"/vln/score/{r}:Scalars:scalars", n, 1) for r in REGIONS)],
        decisions=decisions,
        images_jpeg=images,
        segmentation=segmentation,
        depth_m=depth_m,
        decision_values=np.c_[tuple(_column(ticked, f"/vln/{k}:Scalars:scalars", n, 1)
                                    for k in ("theta_cmd_rad", "d_cmd_m", "best_region", "stop"))],
        scan_ranges=scans,
        config=_json_dict(config_text),
        scene=_json_dict(_first_text(static, "scene")),
        instruction=str(_first_text(static, "instruction") or ""),
        summary=_json_dict(summary_text) or None,
        people=people,
    )


def summarize(log: EpisodeLog) -> EpisodeSummary:
    """The `run --json` keys from the log alone; an episode without a summary is 'truncated'."""
    poses = log.poses_world[np.all(np.isfinite(log.poses_world), axis=1)]
    if log.summary:
        s = log.summary
        return EpisodeSummary(s["outcome"], int(s["steps"]), float(s["sim_time_s"]), float(s["path_length_m"]),
                              s["scorer"], str(log.path), summary_targets(s.get("targets", []), log.path))
    sim = log.sim_time_s[np.isfinite(log.sim_time_s)]
    return EpisodeSummary("truncated", int(len(log.ticks)), float(sim.max()) if sim.size else 0.0,
                          path_length_m(poses), str(log.config.get("scorer", "?")), str(log.path))


def trace_of(log: EpisodeLog) -> EpisodeTrace:
    """The episode picture's input from the log alone (the same as the recorder's own trace)."""
    ok = np.all(np.isfinite(log.poses_world), axis=1)
    rows = []
    for i in np.flatnonzero(np.all(np.isfinite(log.decision_values), axis=1) & ok):
        theta, d, _, stop = log.decision_values[i]
        scores = log.region_scores[i]
        s_max = float(np.max(scores)) if np.isfinite(scores).all() else float("nan")
        rows.append(EpisodeTrace.decision_row(log.poses_world[i], theta, d, s_max, bool(stop)))
    people = log.people[ok] if log.people is not None and len(log.people) == len(ok) else None
    summary = summarize(log)
    return EpisodeTrace(log.poses_world[ok], log.sim_time_s[ok], np.asarray(rows, dtype=float).reshape(-1, 7),
                        summary.outcome, log.instruction, log.scene, str(log.config.get("robot", "")), people,
                        summary.targets)
