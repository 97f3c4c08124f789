"""Evaluations that survive interruption: every finished trial's row is appended to a
``.rows.jsonl`` file at once, after a header line naming the command and its config; ``--resume``
reads that file back, checks that it was made by the same command with the same config and
seeds, and runs only the trials it lacks. Ctrl-C keeps the rows done (``Interrupted``).

    {"rows_of": "eval barn", "config": {...}}      <- header
    {"world": 1, "run": 0, "status": "success", ...}
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path
from typing import Any, Callable, Hashable

from cerlp_vln.config import from_dict
from cerlp_vln.errors import InputError
from cerlp_vln.evaluation.backends import Backend, run_indexed


# Trials of one evaluation: every trial's spec and key is listed before the first runs, so the
# count is bounded before that table is allocated (a forged --episodes 10**9 would fill memory).
MAX_TRIALS = 100_000
# A row is a few hundred bytes (the header, with its config, a few kB): a rows file of MAX_TRIALS
# trials is tens of MB. A larger one is not ours, and is refused before it is read.
MAX_ROWS_FILE_BYTES = 256 * 1024 ** 2


def check_trial_count(n: int, what: str) -> None:
    """Refuse a run of more than ``MAX_TRIALS`` trials, naming the options that multiply to ``n``."""
    if n > MAX_TRIALS:
        raise InputError(f"{what}: {n} trials, more than the {MAX_TRIALS} one evaluation may run")


class Interrupted(KeyboardInterrupt):
    """Ctrl-C during an evaluation: ``done`` of ``total`` trials are in ``rows_path``."""

    def __init__(self, done: int, total: int, rows_path: Path | None):
        super().__init__(done, total, rows_path)
        self.done, self.total, self.rows_path = done, total, rows_path

    def message(self, command: str) -> str:
        where = (f"; their rows are in {self.rows_path} (run the same command with --resume to go on)"
                 if self.rows_path else "")
        return f"{command}: interrupted after {self.done} of {self.total} trials{where}"


def _jsonable(obj: Any) -> Any:
    return json.loads(json.dumps(obj, default=str))


def check_row(row: Any, row_type: type, source: str) -> dict:
    """``row`` if it holds the keys of ``row_type`` (a dataclass of a row's schema) with values of
    their types and ranges (its fields' metadata, checked by ``config.from_dict``); other keys
    are left as they are. A forged or damaged row is a ConfigError naming ``source`` and the key."""
    schema = {f.name for f in dataclasses.fields(row_type)}
    from_dict(row_type, {k: v for k, v in row.items() if k in schema} if isinstance(row, dict) else row, source)
    return row


def read_rows(rows_path: Path, command: str, config: dict, row_type: type | None = None) -> tuple[list[dict], int]:
    """The rows of an earlier run of ``command`` with ``config`` and the byte length of the file's
    whole lines (a line cut short by a crash is dropped); refuses another command's or config's,
    and (``row_type``: ``check_row``) a row lacking a key or holding a value out of range."""
    where = f"--resume: {rows_path}"
    if not rows_path.is_file():
        raise InputError(f"{where}: no such file (nothing to resume; run without --resume)")
    size = rows_path.stat().st_size
    if size > MAX_ROWS_FILE_BYTES:
        raise InputError(f"{where}: {size:,} bytes, more than the rows of {MAX_TRIALS:,} trials take "
                         f"(at most {MAX_ROWS_FILE_BYTES:,}): not a rows file of ours")
    data = rows_path.read_bytes()
    good = data.rfind(b"\n") + 1           # whole lines only: the last may be half-written
    lines = data[:good].decode("utf-8", errors="replace").splitlines()
    if len(lines) > MAX_TRIALS + 1:
        raise InputError(f"{where}: {len(lines) - 1:,} rows, more than an evaluation has ({MAX_TRIALS:,})")
    if not lines:
        raise InputError(f"{where}: empty (nothing to resume; run without --resume)")
    try:
        head = json.loads(lines[0])
    except json.JSONDecodeError:
        head = None
    if not isinstance(head, dict) or "rows_of" not in head:
        raise InputError(f"{where}: line 1 is not the header of a rows file (written by an older version?)")
    if head["rows_of"] != command:
        raise InputError(f"{where}: holds the rows of `{head['rows_of']}`, not of `{command}`")
    old = head.get("config")
    old = old if isinstance(old, dict) else {}
    want = _jsonable(config)
    if old != want:
        diff = sorted(k for k in set(old) | set(want) if old.get(k) != want.get(k))
        k = diff[0]
        raise InputError(f"{where}: made with another config ({k}: {old.get(k)!r} there, {want.get(k)!r} now); "
                         "resume with the same options, or start again without --resume")
    rows = []
    for n, line in enumerate(lines[1:], start=2):
        try:
            row = json.loads(line)
        except (json.JSONDecodeError, RecursionError):
            raise InputError(f"{where}: line {n} is not JSON") from None
        rows.append(check_row(row, row_type, f"{where}:{n}") if row_type is not None else row)
    return rows, good


def run_resumable(fn: Callable[[Any], dict], specs: list, key_of_spec: Callable[[Any], Hashable],
                  key_of_row: Callable[[dict], Hashable], rows_path: Path | None, command: str, config: dict,
                  backend: Backend, resume: bool = False, progress: bool = False, desc: str = "trials",
                  row_type: type | None = None) -> list[dict]:
    """Every spec's row, in spec order: those already in ``rows_path`` (``resume``: each checked
    against ``row_type``), the others run on ``backend`` and appended to it as they finish.
    Raises ``Interrupted`` on Ctrl-C."""
    from tqdm import tqdm

    keys = [key_of_spec(s) for s in specs]
    if len(set(keys)) != len(keys):
        raise InputError(f"{command}: two trials share a key ({len(keys) - len(set(keys))} duplicates)")
    done: dict[Hashable, dict] = {}
    sink = None
    if rows_path is not None:
        if resume:
            old, good = read_rows(rows_path, command, config, row_type)
            index = set(keys)
            for r in old:
                k = key_of_row(r)
                if k not in index:
                    raise InputError(f"--resume: {rows_path}: holds trial {k} that this run does not have "
                                     "(other seeds or counts); resume with the same options")
                done[k] = r
            with open(rows_path, "r+b") as f:   # drop a half-written last line before appending
                f.truncate(good)
            sink = open(rows_path, "a")
        else:
            rows_path.parent.mkdir(parents=True, exist_ok=True)
            sink = open(rows_path, "w")
            sink.write(json.dumps({"rows_of": command, "config": _jsonable(config)}) + "\n")
            sink.flush()
    elif resume:
        raise InputError("--resume needs --json (the rows are resumed from OUT.rows.jsonl)")
    todo = [(i, s) for i, s in enumerate(specs) if keys[i] not in done]
    bar = tqdm(total=len(specs), initial=len(specs) - len(todo), desc=desc, unit="trial", disable=not progress)
    try:
        for i, row in run_indexed(fn, todo, backend):
            done[keys[i]] = row
            if sink is not None:
                sink.write(json.dumps(row) + "\n")
                sink.flush()
                os.fsync(sink.fileno())
            bar.update(1)
    except KeyboardInterrupt:
        raise Interrupted(len(done), len(specs), rows_path) from None
    except SystemError as exc:
        # Ctrl-C while a numba kernel is called: CPython reports the kernel (and numba's own
        # helpers inside it) "returned a result with an exception set", with the KeyboardInterrupt
        # at the root of the chain of causes. It is the same interruption.
        if _interrupted(exc):
            raise Interrupted(len(done), len(specs), rows_path) from None
        raise
    finally:
        bar.close()
        if sink is not None:
            sink.close()
    return [done[k] for k in keys]


def _interrupted(exc: BaseException) -> bool:
    """Whether a KeyboardInterrupt lies at the root of ``exc``'s chain of causes."""
    seen = 0
    while exc is not None and seen < 20:
        if isinstance(exc, KeyboardInterrupt):
            return True
        exc, seen = exc.__cause__, seen + 1
    return False


def count_rows(rows_path: Path) -> int:
    """Rows (not the header) in a rows file; 0 when it has none or does not exist."""
    if not rows_path.is_file():
        return 0
    lines = rows_path.read_text().splitlines()
    return max(0, len(lines) - 1) if lines and lines[0].startswith('{"rows_of"') else len(lines)
