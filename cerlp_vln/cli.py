"""``cerlp-vln``: one entry point, one module per subcommand in ``cerlp_vln/commands/``.

Every subcommand module has ``register(subparsers)``, which adds its parser and sets
``func(args) -> int``. Bad input (CerlpError) prints one line naming what is wrong and where
and exits with code 2; Ctrl-C exits 130 after the command has saved what it had.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from cerlp_vln import __version__
from cerlp_vln.errors import CerlpError

# Subcommands, in the order `--help` lists them.
COMMANDS = ["run", "replay", "eval", "calibrate", "scan", "train", "bench", "ros", "sim-ros"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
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
    try:
        return int(args.func(args) or 0)
    except CerlpError as exc:
        print(f"cerlp-vln {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"cerlp-vln {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
