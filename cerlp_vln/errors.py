"""Errors that reach the user: each names what is wrong and where (file, key, topic)."""

from __future__ import annotations

import re


class CerlpError(Exception):
    """Base class of errors caused by bad input; the CLI prints them and exits with code 2."""


class ConfigError(CerlpError):
    """A config file (or override) is malformed: names the file and the dotted key."""

    def __init__(self, source: str, key: str | None, message: str):
        self.source = str(source)
        self.key = key
        self.message = message
        where = f"{self.source}: key '{key}'" if key else self.source
        super().__init__(f"{where}: {message}")


class InputError(CerlpError):
    """Data handed to a command cannot be used (missing file, wrong shape, too little data)."""


def first_line(exc: BaseException, limit: int = 200) -> str:
    """``Type: first line`` of an exception (torch's and open_clip's load errors run to a page)."""
    lines = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {' '.join(lines[0].split())[:limit]}" if lines else type(exc).__name__


def refused_pickle(where: str, exc: BaseException) -> InputError:
    """The line for a file that ``torch.load(weights_only=True)`` refused (``pickle.UnpicklingError``):
    loading it would have taken more than tensors and plain values, so it was not loaded."""
    asked = re.search(r"GLOBAL ([\w.]+)", str(exc))
    what = f"it asks for {asked.group(1)}" if asked else "it holds more than tensors and plain values"
    return InputError(f"{where}: refused: a pickle that would run code when loaded ({what}); it was not loaded")
