"""``antlink serve``: the interactive viewer (``viewer.app``) on a scene given by its flags.

The scene is loaded once, with ``--start/--target/--radius`` and the map flags applied before any
check, and its free space built (and cached for the viewer's sessions) before viser is imported,
so that a bad scene is one line and exit 2 without a server.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from planner.cli.common import add_map_arguments, fail, map_options

__all__ = ["add_command", "run_serve"]


def add_command(sub: Any) -> argparse.ArgumentParser:
    """The ``serve`` subparser of ``sub`` (``add_subparsers()``)."""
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
    serve.set_defaults(func=run_serve, subparser=serve)
    return serve



def run_serve(args: argparse.Namespace) -> int:
    """Handler of ``antlink serve``: load the scene with its flags, build its free space (a bad
    scene is one line before the server starts), then serve until Ctrl-C (``viewer.app``)."""
    if not (0 <= args.port <= 65535):
        return fail(f"--port {args.port}: must be 0..65535")
    from planner.formats.endpoints import load_with_endpoints, placed_note
    from planner.runs.problem import problem_for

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
