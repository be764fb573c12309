"""The ``antlink`` command: ``solve`` a scene, ``bench`` / ``sweep`` the colonies, ``serve``.

Exit codes: 0 ok, 1 internal error (a bug; one line, ``--debug`` for the traceback) or an
output file that cannot be written (``solve --path-out``, ``convert``, ``scenes new --out``:
one line naming it, :func:`cannot_write`), 2 invalid input (flags, scene file, config: one line
on stderr), 3 no path from S to T.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

from planner._version import __version__
from planner.scene.errors import SceneError  # not planner.scene.model: --help must not import numpy

EXIT_OK = 0
EXIT_BUG = 1
EXIT_OUTPUT = 1
"""An output file cannot be written (an I/O failure, not invalid input)."""
EXIT_INVALID = 2
EXIT_NO_PATH = 3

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
        parser = _parser(argv)
        args = _parse(parser, argv)
        if getattr(args, "config", None):
            # Config values become defaults; flags given on the command line still win.
            args.subparser.set_defaults(**_read_config(args.config))
            args = _parse(parser, argv)
        code = int(args.func(args))
        sys.stdout.flush()  # a closed pipe shows here, inside the handlers below
        return code
    except _UsageError as exc:
        return _fail(str(exc), prefix="")
    except SceneError as exc:
        return _fail(str(exc))
    except SystemExit as exc:  # --help
        if exc.code is None or isinstance(exc.code, int):
            return exc.code or 0
        return _fail(str(exc.code))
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
            return _fail(f"{exc.filename}: {exc.strerror or exc}")
        what = "out of memory" if isinstance(exc, MemoryError) else \
            f"{type(exc).__name__}: {_one_line(exc)}"
        print(f"antlink: internal error: {_clip(what)} (this is a bug: please report it with "
              f"the command line and the scene file; rerun with --debug for the traceback)",
              file=sys.stderr)
        return EXIT_BUG


class _UsageError(Exception):
    """A command-line mistake; the message is the one line to print."""


class _OneLineParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (flag, problem, allowed values, --help hint)
    instead of the usage block, and it is raised rather than exiting."""

    def error(self, message: str) -> NoReturn:
        raise _UsageError(f"{self.prog}: error: {_with_allowed(self, message)}; "
                          f"see '{self.prog} --help'")


def _with_allowed(parser: argparse.ArgumentParser, message: str) -> str:
    """Add the allowed range or form of the flag a message names, if it does not say it."""
    m = re.match(r"argument ([^:\s]+)", message)
    if m is None:
        return message
    names = m.group(1).split("/")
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


def _parse(parser: argparse.ArgumentParser, argv: list[str]) -> argparse.Namespace:
    args, extra = parser.parse_known_args(argv)
    if extra:
        sub = getattr(args, "subparser", parser)
        sub.error(f"unrecognized argument(s): {_clip(' '.join(extra))}")
    return args


def _read_config(path: str) -> dict[str, Any]:
    """The colony parameters of a ``--config`` file, range-checked (raises _UsageError)."""
    from planner.colony.params import ColonyParams
    from planner.jsonfile import JSONFileError, read_json_file

    try:
        data = read_json_file(path, max_bytes=CONFIG_MAX_BYTES, max_depth=CONFIG_MAX_DEPTH,
                              max_values=CONFIG_MAX_VALUES)
        return ColonyParams.from_dict(data).to_dict()
    except JSONFileError as exc:
        raise _UsageError(f"antlink: error: --config {exc}") from None
    except ValueError as exc:
        raise _UsageError(f"antlink: error: --config {path}: invalid colony config: "
                          f"{_one_line(exc)}") from None


def _fail(message: str, prefix: str = "antlink: error: ") -> int:
    print(f"{prefix}{_clip(_one_line(message), 2000)}", file=sys.stderr)
    return EXIT_INVALID


def _one_line(obj: object) -> str:
    return " ".join(str(obj).split())


def _clip(text: str, width: int = 300) -> str:
    return text if len(text) <= width else text[:width] + "..."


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


def _parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    from planner.cli.scenes import add_convert_arguments, add_map_arguments, add_scenes_arguments
    from planner.colony.params import add_colony_arguments

    parser = _OneLineParser(
        prog="antlink",
        description="MAKLINK free space + Dijkstra + ant colony path planning.")
    parser.add_argument("--debug", action="store_true",
                        help="show the traceback of an internal error")
    parser.add_argument("--version", action="version", version=f"antlink {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    solve = sub.add_parser("solve", help="plan on a scene and print the result",
                           description="Plan a path on a scene: Dijkstra over the link "
                           "midpoints, the ant colony along the link lines, and the exact "
                           "corridor and global optima.")
    solve.add_argument("scene", help="scene file or shipped scene name (see 'antlink scenes')")
    solve.add_argument("--start", nargs=2, type=float, metavar=("X", "Y"),
                       help="start point (default: the scene's)")
    solve.add_argument("--target", nargs=2, type=float, metavar=("X", "Y"),
                       help="target point (default: the scene's)")
    solve.add_argument("--radius", type=float, metavar="R",
                       help="robot radius: plan with R clearance from obstacles and walls "
                            "(overrides the scene file's 'radius'; default: the file's, or 0)")
    add_map_arguments(solve)
    solve.add_argument("--json", action="store_true", help="print one JSON object")
    solve.add_argument("--no-colony", dest="colony", action="store_false",
                       help="skip the ant colony (Dijkstra and optima only)")
    solve.add_argument("--config", help="JSON file of colony parameters (flags override it)")
    solve.add_argument("--path-out", metavar="FILE",
                       help="write the path to FILE, a robot's format chosen by the "
                            "extension: .csv (x,y rows), .geojson or .json (a GeoJSON "
                            "LineString Feature), .yaml or .yml (a ROS nav_msgs/Path); "
                            "repeated points removed (docs/api.md)")
    solve.add_argument("--path-of", choices=("colony", "dijkstra", "global"),
                       help="which path --path-out writes: the colony's (default), the "
                            "Dijkstra route's or the exact global optimum's")
    solve.add_argument("--frame-id", default="map", metavar="NAME",
                       help="the nav_msgs/Path header's frame_id (default: map)")
    add_colony_arguments(solve)
    solve.set_defaults(func=_solve, subparser=solve)

    bench = sub.add_parser("bench", help="run variants x grids x seeds and summarise",
                           description="Benchmark the colony variants on scenes.")
    if _wants("bench", argv):  # solve must not pay for importing the benchmark module
        from planner.study.bench import add_bench_arguments

        add_bench_arguments(bench)
    bench.set_defaults(func=_bench, subparser=bench)

    sweep = sub.add_parser("sweep", help="a parameter study: lists of colony parameters x "
                           "scenes x seeds, on every core or a Dask cluster",
                           description="Run the cartesian product of colony parameter lists "
                           "over scenes and seeds; resumable (DIR/study.sqlite), with a "
                           "report (DIR/report/index.html). See docs/sweeps.md.")
    if _wants("sweep", argv):
        from planner.cli.sweep import add_sweep_arguments

        add_sweep_arguments(sweep)
    sweep.set_defaults(func=_sweep, subparser=sweep)

    serve = sub.add_parser("serve", help="start the interactive viewer in the browser",
                           description="Start the viser viewer and print its URL.")
    serve.add_argument("scene", nargs="?", default="paper",
                       help="scene file or shipped scene name (default: paper)")
    serve.add_argument("--host", default="127.0.0.1",
                       help="interface to bind (default 127.0.0.1; 0.0.0.0 opens it to the LAN)")
    serve.add_argument("--port", type=int, default=8080,
                       help="port (default 8080; 0: any free port; a busy one is an error, "
                            "exit 1)")
    serve.add_argument("--shared", action="store_true",
                       help="one session for every browser tab (a lecture)")
    serve.add_argument("--start", nargs=2, type=float, metavar=("X", "Y"),
                       help="start point S (default: the scene's; a ROS map without one: a "
                            "free point, printed)")
    serve.add_argument("--target", nargs=2, type=float, metavar=("X", "Y"),
                       help="target point T (default: the scene's; a ROS map without one: a "
                            "free point far from S, printed)")
    serve.add_argument("--radius", type=float, metavar="R",
                       help="robot radius (overrides the scene file's 'radius'; default: the "
                            "file's, or 0)")
    add_map_arguments(serve)
    serve.add_argument("--scenes-dir", metavar="DIR", default=None,
                       help="where edited, saved and uploaded scenes are kept (default: "
                            "<user data dir>/antlink/scenes)")
    serve.set_defaults(func=_serve, subparser=serve)

    convert = sub.add_parser("convert", help="convert a scene between JSON, GeoJSON and WKT "
                             "(or from a ROS map)", description="Read a scene in any format "
                             "(docs/scene-format.md) and write it as JSON, GeoJSON or WKT.")
    add_convert_arguments(convert)
    convert.set_defaults(func=_convert, subparser=convert)

    scenes = sub.add_parser("scenes", help="list the shipped scenes, or make a random one "
                            "('scenes new --random N --seed S')")
    add_scenes_arguments(scenes)
    scenes.set_defaults(func=_scenes, subparser=scenes)
    for command in sub.choices.values():  # --debug also after the command's name
        command.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                             help="show the traceback of an internal error")
    return parser


def _solve(args: argparse.Namespace) -> int:
    from planner.cli.scenes import map_options
    from planner.colony.params import colony_params_from_args
    from planner.formats.load import load_scene
    from planner.runs.pipeline import solve

    which = _path_request(args)
    if args.path_out and not os.path.isdir(os.path.dirname(args.path_out) or "."):
        return cannot_write(args.path_out, "no such directory")  # before a long run
    scene = load_scene(args.scene, radius=args.radius, start=args.start, target=args.target,
                       **map_options(args))
    params = colony_params_from_args(args)
    solution = solve(scene, params, colony=args.colony)
    result, route = solution.data, solution.prepared.route
    if not route.reachable:
        _print_result(args, result)
        print(f"antlink: no path from S {_pt(route.start)} to T {_pt(route.target)} in "
              f"{scene.source}" + (" (no path file written)" if args.path_out else ""),
              file=sys.stderr)
        return EXIT_NO_PATH
    if args.path_out:
        from planner.api import result_from_solution

        try:
            result_from_solution(solution, params).save(
                args.path_out, which, frame_id=args.frame_id)
        except OSError as exc:  # a full disk, a read-only directory: the user's file, exit 1
            return cannot_write(args.path_out, exc)
    _print_result(args, result)
    return EXIT_OK


def cannot_write(path: str | os.PathLike[str], why: str | OSError) -> int:
    """One line for an output file that cannot be written, ``antlink: error: PATH: cannot
    write: WHY``, and :data:`EXIT_OUTPUT`. An OSError that names its file names PATH (a ROS
    map's PGM, a WKT file's sidecar), else ``path`` is the output given."""
    if isinstance(why, OSError):
        path = why.filename if why.filename is not None else path
        why = why.strerror or str(why)
    print(f"antlink: error: {_clip(_one_line(os.fspath(path)))}: cannot write: "
          f"{_one_line(why)}", file=sys.stderr)
    return EXIT_OUTPUT


def _print_result(args: argparse.Namespace, result: dict[str, Any]) -> None:
    print(json.dumps(result) if args.json else _table(result))


def _path_request(args: argparse.Namespace) -> str:
    """Which path ``--path-out`` writes; a bad extension or ``--path-of`` combination is a
    usage error before any planning (raises _UsageError)."""
    from planner.runs.paths import PathFormatError, path_format

    which = args.path_of or "colony"
    if args.path_out is None:
        if args.path_of is not None:
            raise _UsageError(f"antlink solve: error: --path-of {args.path_of} needs "
                              f"--path-out FILE")
        return which
    try:
        path_format(args.path_out)
    except PathFormatError as exc:
        raise _UsageError(f"antlink solve: error: --path-out {exc}") from None
    if which == "colony" and not args.colony:
        raise _UsageError("antlink solve: error: --path-of colony needs the colony: drop "
                          "--no-colony or give --path-of dijkstra or global")
    return which


def _pt(p: Sequence[float]) -> str:
    return "(" + ", ".join(f"{v:g}" for v in p) + ")"


def _table(r: dict[str, Any]) -> str:
    links = f"{len(r['links'])} ({'automatic' if r['automatic_links'] else 'from the file'})"
    lines = [
        f"scene      {r['scene']}  ({r['source']})",
        f"start      {_pt(r['start'])}    target {_pt(r['target'])}"
        + (f"    robot radius {r['radius']:g}" if r.get("radius") else ""),
        f"links      {links}    cells {r['cells']}",
        "",
    ]
    if not r["reachable"]:
        lines.append("no path: T cannot be reached from S")
        return "\n".join(lines)
    dj = r["dijkstra"]
    opt = r["optimum"]
    rows = [("Dijkstra", dj["length"], " ".join(dj["nodes"]))]
    if "aco" in r:
        a = r["aco"]
        gain = 100 * (1 - a["length"] / dj["length"]) if dj["length"] else 0.0
        where = (f" on corridor #{a['corridor']} of {len(r['corridors'])}"
                 if len(r.get("corridors", ())) > 1 else "")
        rows.append((f"ACO {a['variant']}", a["length"],
                     f"{gain:.2f} % shorter; best at iteration {a['best_iteration']} of "
                     f"{a['iterations']}{where}, {a['elapsed_s'] * 1e3:.1f} ms"))
    rows.append(("grid optimum", opt["grid_length"],
                 f"exact, best path on the colony's grid ({opt['grid']})"))
    rows.append(("corridor optimum", opt["corridor_length"], "exact, same link lines"))
    if len(r.get("corridors", ())) > 1:
        rows.append(("best corridor", opt["best_corridor_length"],
                     f"exact, best of the {len(r['corridors'])} corridors tried"))
    rows.append(("global optimum", opt["global_length"], "exact, visibility graph"))
    lines.append(f"{'':18s}{'length':>12s}   ")
    for name, length, note in rows:
        lines.append(f"{name:18s}{length:12.4f}   {note}")
    g = r.get("gaps", {})
    lines.append("")
    lines.append("gaps: " + "  ".join(
        f"{label} {_fmt_pct(g.get(key))}" for key, label in (
            ("dijkstra_to_grid", "Dijkstra->grid"), ("grid_to_corridor", "grid->corridor"),
            ("corridor_to_global", "corridor->global"), ("colony_to_grid", "colony->grid"))
        if key in g))
    if len(r.get("corridors", ())) > 1:
        lines += ["", _corridor_table(r)]
    return "\n".join(lines)


def _corridor_table(r: dict[str, Any]) -> str:
    """The corridors tried: links crossed, finer-graph estimate, exact optimum, colony."""
    win = r.get("winner")
    head = f"corridors  {len(r['corridors'])} tried" + (
        f", winner #{win}" if win is not None else "") + "  (* = winner)"
    lines = [head, f"  {'#':>3s} {'links':>5s} {'estimate':>10s} {'optimum':>10s} "
             f"{'colony':>10s} {'iter':>6s}"]
    for c in r["corridors"]:
        mark = "*" if c["rank"] == win else " "
        colony = "-" if c["colony_length"] is None else f"{c['colony_length']:.4f}"
        lines.append(f"  {c['rank']:>2d}{mark} {len(c['links']):5d} {c['estimate']:10.4f} "
                     f"{c['corridor_optimum']:10.4f} {colony:>10s} {c['iterations']:6d}")
    return "\n".join(lines)


def _fmt_pct(x: float | None) -> str:
    # "+ 0.0" turns a rounding residue such as -1e-13 (two equal optima) into 0.0000, not -0.0000
    return "-" if x is None else f"{round(x, 4) + 0.0:.4f} %"


def _bench(args: argparse.Namespace) -> int:
    from planner.study.bench import run_bench

    return int(run_bench(args))


def _sweep(args: argparse.Namespace) -> int:
    from planner.cli.sweep import run_sweep

    return int(run_sweep(args))


def _serve(args: argparse.Namespace) -> int:
    if not (0 <= args.port <= 65535):
        return _fail(f"--port {args.port}: must be 0..65535")
    from planner.cli.scenes import map_options
    from planner.runs.problem import problem_for
    from viewer.edit.map_files import load_with_endpoints, placed_note  # no viser: fails fast

    # Loaded once, the flags applied before any check (a map without S/T in its YAML).
    scene, placed = load_with_endpoints(args.scene, radius=args.radius, start=args.start,
                                        target=args.target, **map_options(args))
    problem_for(scene)  # a bad scene (its links) is one line before the server starts; cached
    if placed:
        print(f"antlink serve: {placed_note(scene, placed)} (drag them in the viewer, or give "
              f"--start X Y --target X Y)", file=sys.stderr)
    from viewer.app import run_server

    return int(run_server(scene, host=args.host, port=args.port, shared=args.shared,
                          scenes_dir=args.scenes_dir))


def _scenes(args: argparse.Namespace) -> int:
    from planner.cli.scenes import run_scenes

    return int(run_scenes(args))


def _convert(args: argparse.Namespace) -> int:
    from planner.cli.scenes import run_convert

    return int(run_convert(args))


