"""What every ``antlink`` command shares: exit codes, the one-line error printing, the
one-line argparse parser, :func:`cannot_write` and the ROS map flags.

A leaf of the command-line package: it imports no other ``planner.cli`` module (each command's
module imports it), and nothing that pulls numpy at import time (``antlink --help``).

Exit codes: 0 ok, 1 internal error (a bug; one line, ``--debug`` for the traceback) or an
output file that cannot be written (``solve --path-out``, ``convert``, ``scenes new --out``:
one line naming it, :func:`cannot_write`), 2 invalid input (flags, scene file, config: one line
on stderr), 3 no path from S to T.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
from typing import Any, NoReturn

from planner.scene.errors import MAX_MAP_CELLS  # not planner.scene.model: no numpy for --help

__all__ = ["EXIT_OK", "EXIT_BUG", "EXIT_OUTPUT", "EXIT_INVALID", "EXIT_NO_PATH", "UsageError",
           "OneLineParser", "fail", "one_line", "clip", "cannot_write", "add_map_arguments",
           "map_options"]

EXIT_OK = 0
EXIT_BUG = 1
EXIT_OUTPUT = 1
"""An output file cannot be written (an I/O failure, not invalid input)."""
EXIT_INVALID = 2
EXIT_NO_PATH = 3


class UsageError(Exception):
    """A command-line mistake; the message is the one line to print."""


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (flag, problem, allowed values, --help hint)
    instead of the usage block, and it is raised rather than exiting."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{self.prog}: error: {_with_allowed(self, message)}; "
                         f"see '{self.prog} --help'")


def _with_allowed(parser: argparse.ArgumentParser, message: str) -> str:
    """Add the allowed range or form of the flag a message names, if it does not say it."""
    m = re.match(r"argument ([^:\s]+)", message)
    if m is None:
        return message
    names = m.group(1).split("/")
    # argparse keeps a parser's actions in a private list and offers no public way to them
    action = next((a for a in parser._actions if set(names) & set(a.option_strings)), None)
    if action is None:
        return message
    from planner.colony.params import PARAMS_BY_NAME, format_number

    param = PARAMS_BY_NAME.get(action.dest)
    if param is not None and param.kind in ("int", "float", "grid") and "[" not in message:
        extra = f" or {' or '.join(param.choices)}" if param.kind == "grid" else ""
        lo, hi = param.bounds
        return f"{message} (allowed: {format_number(lo)}..{format_number(hi)}{extra})"
    if isinstance(action.nargs, int) and action.nargs > 1 and isinstance(action.metavar, tuple):
        return f"{message} (usage: {names[0]} {' '.join(action.metavar)})"
    return message


def fail(message: str, prefix: str = "antlink: error: ") -> int:
    """Print ``message`` as one line on stderr; returns :data:`EXIT_INVALID`."""
    print(f"{prefix}{clip(one_line(message), 2000)}", file=sys.stderr)
    return EXIT_INVALID


def one_line(obj: object) -> str:
    """``str(obj)`` with every run of white space (newlines too) one space."""
    return " ".join(str(obj).split())


def clip(text: str, width: int = 300) -> str:
    """``text`` cut to ``width`` characters, ``...`` marking a cut."""
    return text if len(text) <= width else text[:width] + "..."


def cannot_write(path: str | os.PathLike[str], why: str | OSError) -> int:
    """One line for an output file that cannot be written, ``antlink: error: PATH: cannot
    write: WHY``, and :data:`EXIT_OUTPUT`. An OSError that names its file names PATH (a ROS
    map's PGM, a WKT file's sidecar), else ``path`` is the output given."""
    if isinstance(why, OSError):
        path = why.filename if why.filename is not None else path
        why = why.strerror or str(why)
    print(f"antlink: error: {clip(one_line(os.fspath(path)))}: cannot write: "
          f"{one_line(why)}", file=sys.stderr)
    return EXIT_OUTPUT


def _cells(text: str) -> int:
    """``--max-cells``: a whole number >= 1 (``1e7`` and ``10_000_000`` too)."""
    try:
        value = float(text.replace("_", "")) if not text.strip().isdigit() else int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid number of cells: {text!r}") from None
    if value != value or value < 1 or value != int(value) or value > 1e12:
        raise argparse.ArgumentTypeError(f"must be a whole number from 1 to 1e12, got {text!r}")
    return int(value)


def add_map_arguments(parser: argparse.ArgumentParser) -> None:
    """What a ROS map's unknown cells are and the largest map read (solve, serve, convert)."""
    parser.add_argument("--unknown", choices=("occupied", "free"),
                        help="a ROS map's unknown cells (default: the YAML's 'unknown', else "
                             "occupied)")
    parser.add_argument("--max-cells", type=_cells, default=None, metavar="N",
                        help=f"largest ROS map read or written, in cells (default "
                             f"{MAX_MAP_CELLS:,}; memory and time grow with it)")


def map_options(args: argparse.Namespace) -> dict[str, Any]:
    """The map arguments as ``load_scene`` keywords: ``load_scene(path, **map_options(args))``."""
    return {"unknown": getattr(args, "unknown", None),
            "max_cells": getattr(args, "max_cells", None)}
