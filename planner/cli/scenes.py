"""``antlink convert`` and ``antlink scenes [list|new]``: scene files in and out.

The scene loader (numpy, shapely) is imported only when a command runs, so that building the parser
for ``antlink --help`` stays light. Output files are written whole or not at all
(:func:`planner.atomic.write_files`); one that cannot be written (a missing directory, no
permission, a full disk) is one line naming it and exit status 1, as the CLI's contract has it
for an output's I/O failure.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from planner.atomic import write_files
from planner.cli.common import add_map_arguments, cannot_write, map_options
from planner.formats.detect import STDIN, WRITABLE, format_of, sidecar_path
from planner.formats.write import scene_files, scene_text
from planner.scene.errors import SceneError

if TYPE_CHECKING:  # planner.scene.model imports numpy and shapely, which 'antlink --help' need not
    from planner.scene.model import Scene

__all__ = ["add_commands", "add_convert_arguments", "add_scenes_arguments", "run_convert",
           "run_scenes"]


def add_commands(sub: Any) -> tuple[argparse.ArgumentParser, argparse.ArgumentParser]:
    """The ``convert`` and ``scenes`` subparsers of ``sub`` (``add_subparsers()``)."""
    convert = sub.add_parser("convert", help="convert a scene between JSON, GeoJSON and WKT "
                             "(or from a ROS map)", description="Read a scene in any format "
                             "(docs/scene-format.md) and write it as JSON, GeoJSON or WKT.")
    add_convert_arguments(convert)
    convert.set_defaults(func=run_convert, subparser=convert)
    scenes = sub.add_parser("scenes", help="list the shipped scenes, or make a random one "
                            "('scenes new --random N --seed S')")
    add_scenes_arguments(scenes)
    scenes.set_defaults(func=run_scenes, subparser=scenes)
    return convert, scenes


def add_convert_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``antlink convert``: input, output, format and the map flags."""
    parser.add_argument("input", help="scene file (JSON, GeoJSON, WKT, ROS map YAML), shipped "
                                      "scene name, or '-' (standard input: JSON, GeoJSON, WKT)")
    parser.add_argument("output", help="file to write ('-': standard output)")
    parser.add_argument("--format", choices=(*WRITABLE, "rosmap"),
                        help="output format (default: by the output's extension: .json, "
                             ".geojson, .wkt (and FILE.wkt.json beside it), or .yaml for a "
                             "ROS map: the YAML and a PGM beside it)")
    parser.add_argument("--resolution", type=float, metavar="M",
                        help="ROS map output: metres per cell (default: the input map's, or "
                             "the field's longer side / 400)")
    parser.add_argument("--start", nargs=2, type=float, metavar=("X", "Y"),
                        help="start point (replaces the input's)")
    parser.add_argument("--target", nargs=2, type=float, metavar=("X", "Y"),
                        help="target point (replaces the input's)")
    parser.add_argument("--radius", type=float, metavar="R",
                        help="robot radius (replaces the input's)")
    add_map_arguments(parser)


def add_scenes_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``antlink scenes``: ``list`` (default) or ``new --random N``."""
    parser.add_argument("action", nargs="?", choices=("list", "new"), default="list",
                        help="list the shipped scenes (default) or make a new one")
    parser.add_argument("--random", type=int, metavar="N",
                        help="new: a random scene of N convex obstacles")
    parser.add_argument("--seed", type=int, default=0, metavar="S",
                        help="new: seed of the random scene (default 0; same seed, same scene)")
    parser.add_argument("--out", metavar="FILE",
                        help="new: write the scene here (default: print it)")
    parser.add_argument("--format", choices=WRITABLE,
                        help="new: format (default: by --out's extension, else JSON)")


def _output_format(out: str, given: str | None) -> str:
    if given is not None:
        return given
    fmt = format_of(out) if out != "-" else "json"
    if fmt is None:
        raise SceneError(f"{out}: cannot tell the output format from the extension (use "
                         f".json, .geojson or .wkt, or --format)")
    return fmt


def _same_file(target: Path, source: str) -> bool:
    """Whether writing ``target`` would overwrite the input file ``source``."""
    if source == STDIN or not Path(source).exists():
        return False
    try:
        return target.exists() and os.path.samefile(target, source)
    except OSError:
        return False


def _write(scene: Scene, out: str, fmt: str, source: str | None = None) -> None:
    """A scene to ``out`` (``-``: standard output; WKT: with its sidecar ``FILE.wkt.json``),
    each file whole or not at all.

    Raises:
        SceneError: ``out`` is the input file or a directory (invalid input).
        OSError: a file that cannot be written.
    """
    if out == "-":
        sys.stdout.write(scene_text(scene, fmt))
        return
    files = scene_files(scene, out, fmt)
    for target in files:
        if source is not None and _same_file(target, source):
            raise SceneError(f"{target}: is the input file; write to another file")
        if target.is_dir():
            raise SceneError(f"{target}: is a directory")
    write_files(files)


def _input_resolution(name: str) -> float | None:
    """The resolution of the input when it is a ROS map (kept on a map -> map conversion)."""
    from planner.formats.load import scene_path

    if name == "-":
        return None
    path = scene_path(name)
    if format_of(path) != "rosmap":
        return None
    from planner.formats.rosmap import map_resolution

    return map_resolution(path)


def run_convert(args: argparse.Namespace) -> int:
    """Handler of ``antlink convert``; returns the exit code."""
    from planner.formats.load import load_scene

    fmt = _output_format(args.output, args.format)
    if args.resolution is not None and fmt != "rosmap":
        raise SceneError("antlink convert: --resolution is for a ROS map output (.yaml)")
    scene = load_scene(args.input, radius=args.radius, start=args.start, target=args.target,
                       **map_options(args))
    if fmt == "rosmap":
        return _write_map(scene, args)
    try:
        _write(scene, args.output, fmt, source=scene.source)
    except OSError as exc:
        return cannot_write(args.output, exc)
    if args.output != "-":
        also = f" and {sidecar_path(args.output).name}" if fmt == "wkt" else ""
        print(f"wrote {args.output}{also} ({fmt}): {len(scene.obstacles)} obstacles",
              file=sys.stderr)
    return 0


def _write_map(scene: Scene, args: argparse.Namespace) -> int:
    """A ROS map (YAML + PGM), then read back: S or T in a blocked cell is refused."""
    from planner.formats.load import load_scene
    from planner.formats.rosmap import MAX_CELLS, write_map

    out = Path(args.output)
    if out == Path("-") or out.is_dir():
        raise SceneError(f"{args.output}: a ROS map is written as FILE.yaml and FILE.pgm")
    for target in (out, out.with_suffix(".pgm")):
        if _same_file(target, scene.source):
            raise SceneError(f"{target}: is the input file; write to another file")
    resolution = args.resolution if args.resolution is not None else \
        _input_resolution(args.input)
    max_cells = args.max_cells if args.max_cells is not None else MAX_CELLS
    try:
        image = write_map(scene, out, resolution, max_cells=max_cells)
    except OSError as exc:
        return cannot_write(args.output, exc)
    try:
        back = load_scene(out, max_cells=max_cells)
    except SceneError as exc:
        raise SceneError(f"{args.output}: written, but the map does not read back as a valid "
                         f"scene at this resolution ({exc}); try a finer --resolution") from None
    print(f"wrote {out} and {image.name} (rosmap): {len(back.obstacles)} obstacles from the "
          f"cells", file=sys.stderr)
    return 0


def run_scenes(args: argparse.Namespace) -> int:
    """Handler of ``antlink scenes``: the shipped scenes, one line each, or a new one."""
    from planner.formats.load import list_scenes, load_scene

    if args.action == "new":
        return _new(args)
    given = [flag for flag, value in (("--random", args.random), ("--out", args.out),
                                      ("--format", args.format)) if value is not None]
    if given:
        raise SceneError(f"antlink scenes: {given[0]} belongs to 'antlink scenes new'")
    for path in list_scenes():
        try:
            s = load_scene(path)
            kind = "" if path.suffix == ".json" else f" [{path.suffix[1:]}]"
            print(f"{path.stem:16s} {len(s.obstacles):4d} obstacles  {s.description}{kind}")
        except SceneError as exc:
            print(f"{path.stem:16s} invalid: {exc}")
    return 0


def _new(args: argparse.Namespace) -> int:
    from planner.scene.random import random_scene

    if args.random is None:
        raise SceneError("antlink scenes new: give --random N (a random scene of N "
                         "obstacles; --seed S, --out FILE)")
    if args.seed < 0:
        raise SceneError(f"antlink scenes new: --seed must be >= 0, got {args.seed}")
    fmt = _output_format(args.out or "-", args.format)
    scene = random_scene(args.random, args.seed)
    try:
        _write(scene, args.out or "-", fmt)
    except OSError as exc:
        return cannot_write(args.out or "-", exc)
    if args.out:
        print(f"wrote {args.out} ({fmt}): {scene.name}, {len(scene.obstacles)} obstacles",
              file=sys.stderr)
    return 0
