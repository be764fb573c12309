"""The ``antlink`` command: the parser assembled from one module per command, and the dispatch.

Commands: ``solve`` (``planner/cli/solve.py``), ``bench`` (``bench.py``), ``sweep``
(``sweep.py``), ``serve`` (``serve.py``), ``convert`` and ``scenes`` (``scenes.py``); what they
share (exit codes, one-line errors, ``cannot_write``, the map flags) is ``planner/cli/common.py``.
Each command module imports its numeric work only when it runs, so ``antlink --help`` and
``--version`` import no numpy.

Exit codes: 0 ok, 1 internal error (a bug; one line, ``--debug`` for the traceback) or an
output file that cannot be written (``solve --path-out``, ``convert``, ``scenes new --out``:
one line naming it, :func:`~planner.cli.common.cannot_write`), 2 invalid input (flags, scene
file, config: one line on stderr), 3 no path from S to T.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from typing import Any

from planner._version import __version__
from planner.cli import bench, scenes, serve, solve, sweep
from planner.cli.common import (
    EXIT_BUG,
    EXIT_OK,
    OneLineParser,
    UsageError,
    clip,
    fail,
    one_line,
)
from planner.scene.errors import SceneError  # not planner.scene.model: --help must not import numpy

__all__ = ["main", "build_parser"]

CONFIG_MAX_BYTES = 1024 * 1024
CONFIG_MAX_DEPTH = 4
CONFIG_MAX_VALUES = 10_000


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit code.

    Bad input of any kind (flags, scene, config) is one line on stderr and exit 2; an
    unexpected exception is a bug: one line asking for a report and exit 1 (``--debug``
    shows the traceback instead).
    """
    _escape_unprintable_output()
    argv = list(sys.argv[1:] if argv is None else argv)
    args = None
    try:
        parser = build_parser(argv)
        args = _parse(parser, argv)
        if getattr(args, "config", None):
            # Config values become defaults; flags given on the command line still win.
            args.subparser.set_defaults(**_read_config(args.config))
            args = _parse(parser, argv)
        code = int(args.func(args))
        sys.stdout.flush()  # a closed pipe shows here, inside the handlers below
        return code
    except UsageError as exc:
        return fail(str(exc), prefix="")
    except SceneError as exc:
        return fail(str(exc))
    except SystemExit as exc:  # --help
        if exc.code is None or isinstance(exc.code, int):
            return exc.code or 0
        return fail(str(exc.code))
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_OK
    except Exception as exc:  # noqa: BLE001 - the last line of defence, see the docstring
        if getattr(args, "debug", False) or (args is None and "--debug" in argv):
            raise
        if isinstance(exc, OSError) and exc.filename is not None:
            # a path the user gave (bench --out on a file, a full disk): their input
            return fail(f"{exc.filename}: {exc.strerror or exc}")
        what = "out of memory" if isinstance(exc, MemoryError) else \
            f"{type(exc).__name__}: {one_line(exc)}"
        print(f"antlink: internal error: {clip(what)} (this is a bug: please report it with "
              f"the command line and the scene file; rerun with --debug for the traceback)",
              file=sys.stderr)
        return EXIT_BUG


def _parse(parser: argparse.ArgumentParser, argv: list[str]) -> argparse.Namespace:
    args, extra = parser.parse_known_args(argv)
    if extra:
        sub = getattr(args, "subparser", parser)
        sub.error(f"unrecognized argument(s): {clip(' '.join(extra))}")
    return args


def _read_config(path: str) -> dict[str, Any]:
    """The colony parameters of a ``--config`` file, range-checked (raises UsageError)."""
    from planner.colony.params import ColonyParams
    from planner.jsonfile import JSONFileError, read_json_file

    try:
        data = read_json_file(path, max_bytes=CONFIG_MAX_BYTES, max_depth=CONFIG_MAX_DEPTH,
                              max_values=CONFIG_MAX_VALUES)
        return ColonyParams.from_dict(data).to_dict()
    except JSONFileError as exc:
        raise UsageError(f"antlink: error: --config {exc}") from None
    except ValueError as exc:
        raise UsageError(f"antlink: error: --config {path}: invalid colony config: "
                         f"{one_line(exc)}") from None


def _escape_unprintable_output() -> None:
    """Text the terminal's encoding cannot show (a name in another script under LANG=C, a
    file name with undecodable bytes) is printed as escapes instead of raising."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.reconfigure(errors="backslashreplace")  # type: ignore[union-attr]
        except (AttributeError, ValueError, OSError):
            pass


def _silence_stdout() -> None:
    """After a closed pipe (``antlink solve paper | head -1``): no second error at exit."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass


def _wants(command: str, argv: Sequence[str] | None) -> bool:
    """True when the command line names this subcommand (so another's imports can be skipped;
    with none named, ``antlink --help`` or an error, no subcommand's flags are needed)."""
    args = list(sys.argv[1:] if argv is None else argv)
    first = next((a for a in args if not a.startswith("-")), None)
    return first == command


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The ``antlink`` parser: one subparser per command, each from its module. ``bench`` and
    ``sweep`` get their flags only when ``argv`` names them (solve must not pay for them)."""
    parser = OneLineParser(
        prog="antlink",
        description="MAKLINK free space + Dijkstra + ant colony path planning.")
    parser.add_argument("--debug", action="store_true",
                        help="show the traceback of an internal error")
    parser.add_argument("--version", action="version", version=f"antlink {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    solve.add_command(sub)
    bench.add_command(sub, flags=_wants("bench", argv))
    sweep.add_command(sub, flags=_wants("sweep", argv))
    serve.add_command(sub)
    scenes.add_commands(sub)
    for command in sub.choices.values():  # --debug also after the command's name
        command.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                             help="show the traceback of an internal error")
    return parser
