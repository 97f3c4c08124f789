"""Errors that reach the user: each names what is wrong and where (file, key, topic)."""

from __future__ import annotations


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
