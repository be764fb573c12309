"""``antlink solve``: plan on a scene and print the result (a table or one JSON object), and
write the path in a robot's format (``--path-out``).

The planning is the one pipeline (``planner.runs.pipeline.solve``), imported when the command
runs, so that building the parser for ``antlink --help`` stays light.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from typing import Any

from planner.cli.common import (
    EXIT_NO_PATH,
    EXIT_OK,
    UsageError,
    add_map_arguments,
    cannot_write,
    map_options,
)

__all__ = ["add_command", "run_solve", "fmt_pct"]


def add_command(sub: Any) -> argparse.ArgumentParser:
    """The ``solve`` subparser of ``sub`` (``add_subparsers()``), its colony flags generated
    from the declarations (``planner.colony.params``)."""
    from planner.colony.params import add_colony_arguments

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
    solve.set_defaults(func=run_solve, subparser=solve)
    return solve



def run_solve(args: argparse.Namespace) -> int:
    """Handler of ``antlink solve``: load, plan, print (a table or ``--json``), write
    ``--path-out``; returns the exit code (:data:`EXIT_NO_PATH` when T cannot be reached)."""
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


def _print_result(args: argparse.Namespace, result: dict[str, Any]) -> None:
    print(json.dumps(result) if args.json else _table(result))


def _path_request(args: argparse.Namespace) -> str:
    """Which path ``--path-out`` writes; a bad extension or ``--path-of`` combination is a
    usage error before any planning (raises UsageError)."""
    from planner.runs.paths import PathFormatError, path_format

    which = args.path_of or "colony"
    if args.path_out is None:
        if args.path_of is not None:
            raise UsageError(f"antlink solve: error: --path-of {args.path_of} needs "
                              f"--path-out FILE")
        return which
    try:
        path_format(args.path_out)
    except PathFormatError as exc:
        raise UsageError(f"antlink solve: error: --path-out {exc}") from None
    if which == "colony" and not args.colony:
        raise UsageError("antlink solve: error: --path-of colony needs the colony: drop "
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
        f"{label} {fmt_pct(g.get(key))}" for key, label in (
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


def fmt_pct(x: float | None) -> str:
    # "+ 0.0" turns a rounding residue such as -1e-13 (two equal optima) into 0.0000, not -0.0000
    return "-" if x is None else f"{round(x, 4) + 0.0:.4f} %"
