"""The ``glassrs`` command line. Each subcommand lives in its own module of this package and
exposes ``add_parser(subparsers)``; the parser it adds carries ``func(args) -> int``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from ..errors import GlassrsError

# One line per subcommand module.
_SUBCOMMANDS: list[str] = [
    "demo",
    "info",
    "sim",
    "detect",
    "stream",
    "eval",
    "seg",
    "depth",
    "coverage",
    "mapfix",
    "confmap",
]


def build_parser() -> argparse.ArgumentParser:
    import importlib

    from .. import __version__

    parser = argparse.ArgumentParser(
        prog="glassrs",
        description="Find glass in 16-line LiDAR (VLP-16, RS-16) and laser-scanner data, "
        "and repair the point clouds and the maps.",
    )
    parser.add_argument("--version", action="version", version=f"glassrs {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in _SUBCOMMANDS:
        importlib.import_module(f"{__name__}.{name}").add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except GlassrsError as e:
        print(f"glassrs {args.command}: error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
