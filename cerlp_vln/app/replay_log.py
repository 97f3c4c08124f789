"""Read an episode's .rrd back from the file alone (rerun's chunk reader), complete or truncated."""

from __future__ import annotations

import json
import struct
import tempfile
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cerlp_vln.app.records import REGIONS, EpisodeSummary, path_length_m
from cerlp_vln.errors import InputError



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
    decision_values: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))  # (n, 4) theta, d, best, stop
    config: dict = field(default_factory=dict)
    scene: dict = field(default_factory=dict)
    instruction: str = ""
    summary: dict | None = None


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


def _readable_prefix(path: Path, data: bytes, tmp: Path) -> tuple[dict, dict] | None:
    """The tables of the longest prefix of whole messages rerun can read, or None.

    A damaged message (garbage inside it) makes every prefix that holds it fail to decode,
    while a prefix too short to hold the recording's first message decodes to nothing: the
    longest undamaged prefix is found by bisection over the message boundaries."""
    ends = _message_ends(data)
    whole = tmp / path.name
    best, lo, hi = 0, 1, len(ends)
    while lo <= hi:
        mid = (lo + hi) // 2
        whole.write_bytes(data[:ends[mid - 1]])
        if _undamaged(whole):
            best, lo = mid, mid + 1
        else:
            hi = mid - 1
    if not best:
        return None
    whole.write_bytes(data[:ends[best - 1]])
    return _load_tables_or_none(whole)[0]


def _undamaged(path: Path) -> bool:
    """Whether every message of ``path`` decodes (a file holding no recording yet does)."""
    import rerun.chunk as rc

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            reader = rc.RrdReader(path)
            if reader.recordings():
                reader.stream().collect()
            return True
        except (KeyboardInterrupt, SystemExit, GeneratorExit):
            raise
        except BaseException:  # noqa: BLE001 (rerun's errors and panics, see _load_tables_or_none)
            return False


def _load_tables_or_none(path: Path) -> tuple[tuple[dict, dict] | None, str]:
    """``_load_tables``, or None and the reason: rerun raises several types for a damaged file,
    and its Rust panics reach Python as pyo3's ``PanicException``, a BaseException."""
    try:
        return _load_tables(path), ""
    except (KeyboardInterrupt, SystemExit, GeneratorExit):
        raise
    except BaseException as exc:  # noqa: BLE001 (see above)
        return None, " ".join(str(exc).split()) or type(exc).__name__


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


def read_episode(path: str | Path) -> EpisodeLog:
    """Everything a summary or a re-score needs; a file cut short, or damaged part-way, yields
    what was written before the damage; a file with nothing readable is an InputError."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{path}: is a folder, not an .rrd log")
    if not path.is_file():
        raise InputError(f"{path}: no such log file")
    tables, reason = _load_tables_or_none(path)
    if tables is None:
        try:
            data = path.read_bytes()
        except OSError as err:
            raise InputError(f"{path}: cannot be read ({err.strerror or err})") from None
        if data[:4] != b"RRF2":
            raise InputError(f"{path}: not a rerun recording (no RRF2 header)") from None
        with tempfile.TemporaryDirectory() as tmp:   # read the whole messages, drop the cut or damaged rest
            tables = _readable_prefix(path, data, Path(tmp))
        if tables is None:
            raise InputError(f"{path}: not a readable rerun recording ({reason})") from None
    ticked, static = tables
    try:
        return _episode_log(path, ticked, static)
    except (ValueError, TypeError, KeyError, IndexError, AttributeError) as exc:
        raise InputError(f"{path}: not an episode log of cerlp-vln ({type(exc).__name__}: "
                         f"{' '.join(str(exc).split())})") from None


def _json_dict(text: str | None) -> dict:
    value = json.loads(text) if text else {}
    if not isinstance(value, dict):
        raise ValueError(f"a document holds {type(value).__name__}, not a JSON object")
    return value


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
    decisions = [(int(ticked["tick"][i]), v[0]) for i, v in enumerate(ticked.get("/decisions:TextLog:text", []))
                 if v]
    config_text = _first_text(static, "config")
    summary_text = _first_text(static, "summary")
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
        decision_values=np.c_[tuple(_column(ticked, f"/vln/{k}:Scalars:scalars", n, 1)
                                    for k in ("theta_cmd_rad", "d_cmd_m", "best_region", "stop"))],
        config=_json_dict(config_text),
        scene=_json_dict(_first_text(static, "scene")),
        instruction=str(_first_text(static, "instruction") or ""),
        summary=_json_dict(summary_text) or None,
    )


def summarize(log: EpisodeLog) -> EpisodeSummary:
    """The `run --json` keys from the log alone; an episode without a summary is 'truncated'."""
    poses = log.poses_world[np.all(np.isfinite(log.poses_world), axis=1)]
    if log.summary:
        s = log.summary
        return EpisodeSummary(s["outcome"], int(s["steps"]), float(s["sim_time_s"]), float(s["path_length_m"]),
                              s["scorer"], str(log.path))
    sim = log.sim_time_s[np.isfinite(log.sim_time_s)]
    return EpisodeSummary("truncated", int(len(log.ticks)), float(sim.max()) if sim.size else 0.0,
                          path_length_m(poses), str(log.config.get("scorer", "?")), str(log.path))
