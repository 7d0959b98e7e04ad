"""The `refground` console script: one thin parser per subcommand, errors as one line.

Each subcommand lives in its own module under `app/commands/` and exposes
`add_parser(subparsers)` (which sets `func` on its parser) so this file only wires them.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from app.errors import AppError
from dialog.errors import DialogError
from grounding.errors import GroundingError
from sim.errors import SimError

# Subcommand modules, in the order `--help` lists them; each appears only once it works.
COMMANDS: list[str] = ["scene", "robot", "view", "data", "train", "ground", "eval", "bench"]

USER_ERRORS = (AppError, SimError, GroundingError, DialogError, FileNotFoundError, PermissionError)


class _Parser(argparse.ArgumentParser):
    """argparse that reports bad usage as one line and exit code 2 (its usual code)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"refground: error: {message}\n")


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser with every subcommand, or with `only` that one (imports stay light: a
    subcommand's module loads torch or pybullet only when that subcommand is asked for)."""
    parser = _Parser(prog="refground", description=__doc__.splitlines()[0])
    subparsers = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMANDS if only not in COMMANDS else [only]:
        importlib.import_module(f"app.commands.{name}").add_parser(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    args = build_parser(argv[0] if argv else None).parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except USER_ERRORS as exc:
        print(f"refground: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
