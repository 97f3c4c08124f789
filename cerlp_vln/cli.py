"""``cerlp-vln``: one entry point, one module per subcommand in ``cerlp_vln/commands/``.

Every subcommand module has ``register(subparsers)``, which adds its parser and sets
``func(args) -> int``. Bad input prints one line naming what is wrong and where and exits
with code 2: a bad option (argparse), a CerlpError (a file, key or option at fault) or an
OSError (the path the system refused). Ctrl-C exits 130 after the command has saved what it had.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from cerlp_vln import __version__
from cerlp_vln.errors import CerlpError

# Subcommands, in the order `--help` lists them.
COMMANDS = ["run", "replay", "eval", "calibrate", "scan", "train", "bench", "doctor", "ros", "sim-ros"]


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a bad option is one line on stderr (not the usage block), exit 2.

    Subparsers inherit the class, so every subcommand reports the same way."""

    def error(self, message: str):  # noqa: D102 (argparse's hook)
        self.exit(2, f"{self.prog}: error: {one_line(message)} (see {self.prog} --help)\n")


def one_line(text: object) -> str:
    """A message folded onto one line (the CLI's contract: one line per error)."""
    return " ".join(part.strip() for part in str(text).splitlines() if part.strip())


def os_error_line(exc: OSError) -> str:
    """``PATH: reason`` of an OSError, naming the path the system refused."""
    reason = exc.strerror or str(exc)
    if exc.filename is None:
        return one_line(reason)
    where = str(exc.filename) + (f" -> {exc.filename2}" if exc.filename2 is not None else "")
    return one_line(f"{where}: {reason}")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="cerlp-vln",
        description="Camera -> metric virtual scan -> dimension-configurable local planner -> "
                    "vision-language navigation (CeRLP).")
    parser.add_argument("--version", action="version", version=f"cerlp-vln {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"cerlp_vln.commands.{name.replace('-', '_')}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    # The name argparse's own errors use too: "cerlp-vln eval barn".
    sub = getattr(args, "benchmark", None) or (getattr(args, "model", None) if args.command == "train" else None)
    name = " ".join(["cerlp-vln", args.command] + ([sub] if sub else []))
    try:
        return int(args.func(args) or 0)
    except CerlpError as exc:
        print(f"{name}: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except OSError as exc:   # a path the system refused (a full disk, a folder that went read-only, ...)
        print(f"{name}: error: {os_error_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{name}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
