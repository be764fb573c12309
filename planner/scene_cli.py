"""``antlink convert`` and ``antlink scenes [list|new]``: scene files in and out.

Kept out of ``planner/cli.py`` (shared by every command) so that its edits stay small.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from planner.errors import SceneError
from planner.formats import WRITABLE, format_of, scene_text

if TYPE_CHECKING:  # planner.scene imports numpy and shapely: not for 'antlink solve --help'
    from planner.scene import Scene

__all__ = ["add_map_arguments", "add_convert_arguments", "add_scenes_arguments",
           "run_convert", "run_scenes"]


def add_map_arguments(parser: argparse.ArgumentParser) -> None:
    """``--unknown``: what a ROS map's unknown cells are (solve, convert)."""
    parser.add_argument("--unknown", choices=("occupied", "free"),
                        help="a ROS map's unknown cells (default: the YAML's 'unknown', else "
                             "occupied)")


def add_convert_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("input", help="scene file (JSON, GeoJSON, WKT, ROS map YAML) or "
                                      "shipped scene name")
    parser.add_argument("output", help="file to write ('-': standard output)")
    parser.add_argument("--format", choices=(*WRITABLE, "rosmap"),
                        help="output format (default: by the output's extension: .json, "
                             ".geojson, .wkt, or .yaml for a ROS map: the YAML and a PGM "
                             "beside it)")
    parser.add_argument("--resolution", type=float, metavar="M",
                        help="ROS map output: metres per cell (default: the field's longer "
                             "side / 400)")
    parser.add_argument("--start", nargs=2, type=float, metavar=("X", "Y"),
                        help="start point (replaces the input's)")
    parser.add_argument("--target", nargs=2, type=float, metavar=("X", "Y"),
                        help="target point (replaces the input's)")
    parser.add_argument("--radius", type=float, metavar="R",
                        help="robot radius (replaces the input's)")
    add_map_arguments(parser)


def add_scenes_arguments(parser: argparse.ArgumentParser) -> None:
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


def _write(scene: Scene, out: str, fmt: str, source: str | None = None) -> None:
    text = scene_text(scene, fmt)
    if out == "-":
        sys.stdout.write(text)
        return
    target = Path(out)
    if source is not None and target.exists() and os.path.samefile(target, source):
        raise SceneError(f"{out}: is the input file; write to another file")
    if target.is_dir():
        raise SceneError(f"{out}: is a directory")
    try:
        target.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise SceneError(f"{out}: cannot write: {exc.strerror or exc}") from None


def run_convert(args: argparse.Namespace) -> int:
    from planner.scene import load_scene

    fmt = _output_format(args.output, args.format)
    if args.resolution is not None and fmt != "rosmap":
        raise SceneError("antlink convert: --resolution is for a ROS map output (.yaml)")
    scene = load_scene(args.input, radius=args.radius, start=args.start, target=args.target,
                       unknown=args.unknown)
    if fmt == "rosmap":
        return _write_map(scene, args)
    _write(scene, args.output, fmt, source=scene.source)
    if args.output != "-":
        print(f"wrote {args.output} ({fmt}): {len(scene.obstacles)} obstacles", file=sys.stderr)
    return 0


def _write_map(scene: Scene, args: argparse.Namespace) -> int:
    """A ROS map (YAML + PGM), then read back: S or T in a blocked cell is refused."""
    from planner.formats.rosmap import write_map
    from planner.scene import load_scene

    out = Path(args.output)
    if out == Path("-") or out.is_dir():
        raise SceneError(f"{args.output}: a ROS map is written as FILE.yaml and FILE.pgm")
    for target in (out, out.with_suffix(".pgm")):
        if target.exists() and os.path.samefile(target, scene.source):
            raise SceneError(f"{target}: is the input file; write to another file")
    try:
        image = write_map(scene, out, args.resolution)
    except OSError as exc:
        raise SceneError(f"{args.output}: cannot write: {exc.strerror or exc}") from None
    try:
        back = load_scene(out)
    except SceneError as exc:
        raise SceneError(f"{args.output}: written, but the map does not read back as a valid "
                         f"scene at this resolution ({exc}); try a finer --resolution") from None
    print(f"wrote {out} and {image.name} (rosmap): {len(back.obstacles)} obstacles from the "
          f"cells", file=sys.stderr)
    return 0


def run_scenes(args: argparse.Namespace) -> int:
    from planner.scene import list_scenes, load_scene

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
    from planner.randomscene import random_scene

    if args.random is None:
        raise SceneError("antlink scenes new: give --random N (a random scene of N "
                         "obstacles; --seed S, --out FILE)")
    if args.seed < 0:
        raise SceneError(f"antlink scenes new: --seed must be >= 0, got {args.seed}")
    fmt = _output_format(args.out or "-", args.format)
    scene = random_scene(args.random, args.seed)
    _write(scene, args.out or "-", fmt)
    if args.out:
        print(f"wrote {args.out} ({fmt}): {scene.name}, {len(scene.obstacles)} obstacles",
              file=sys.stderr)
    return 0
