"""The Scene tab's path downloads: the current path as CSV, GeoJSON or ROS nav_msgs/Path
YAML, cleaned and written by :mod:`planner.runs.paths` (the writers of ``antlink solve
--path-out`` and ``planner.Result.save``), so a file from the browser equals the command's.
"""

from __future__ import annotations

import re
from typing import TYPE_CHECKING, Any

import numpy as np

from planner.runs.paths import path_file_text

if TYPE_CHECKING:
    from viewer.session import Session

PATHS = {"colony (best so far)": "colony", "Dijkstra": "dijkstra", "global optimum": "global"}
"""The path picker's entries -> which path."""
FORMATS = {"CSV": ("csv", ".csv"), "GeoJSON": ("geojson", ".geojson"),
           "nav_msgs YAML": ("nav_path", ".yaml")}
"""The download buttons -> (planner.runs.paths format, file extension)."""


class NoPathYet(Exception):
    """The path asked for does not exist yet (no colony iteration, no route): the message
    says what to do."""


def current_path(session: Session, which: str) -> tuple[np.ndarray, float]:
    """The session's path ``which`` (``colony``: the best so far, over every corridor
    tried; ``dijkstra``; ``global``) and its length.

    Raises:
        NoPathYet: no route from S to T, or no colony iteration yet.
        ValueError: an unknown ``which``.
    """
    state = session.state
    route = state.route if state is not None else None
    if state is None or route is None or not route.reachable:
        raise NoPathYet("no path from S to T: move S or T")
    if which == "dijkstra":
        return np.asarray(route.dijkstra.path), float(route.dijkstra.length)
    if which == "global":
        opt = route.global_opt  # worked out now if it was not revealed yet
        assert opt is not None
        return np.asarray(opt.path), float(opt.length)
    if which != "colony":
        raise ValueError(f"unknown path {which[:20]!r}")
    snap = state.corridors.best if state.corridors is not None else state.snapshot
    if snap is None or not np.isfinite(snap.best_length):
        raise NoPathYet("no colony path yet: press Play or Step (or download the Dijkstra "
                        "path)")
    return np.asarray(snap.best_path), float(snap.best_length)


def path_file(session: Session, which: str, button: str) -> tuple[str, bytes]:
    """The file name and content of the download ``button`` (a :data:`FORMATS` key) of path
    ``which`` (a :data:`PATHS` value).

    Raises:
        NoPathYet, ValueError: see :func:`current_path`; an unknown button.
    """
    if button not in FORMATS:
        raise ValueError(f"unknown path format {button[:20]!r}")
    fmt, suffix = FORMATS[button]
    points, length = current_path(session, which)
    scene = session.scene
    text = path_file_text(points, fmt, scene_name=scene.name, bounds=scene.bounds, which=which,
                          length=length, radius=scene.radius)
    stem = re.sub(r"[^A-Za-z0-9._-]+", "_", scene.name).strip("._") or "scene"
    return f"{stem}-{which}-path{suffix}", text.encode("utf-8")


def on_path_download(session: Session, value: Any, client: Any) -> None:
    """Send the file of a path download request ``(path picker entry, button)``."""
    label, button = (str(v) for v in value)
    if label not in PATHS:
        raise ValueError(f"unknown path {label[:20]!r}")
    try:
        name, data = path_file(session, PATHS[label], button)
    except NoPathYet as exc:
        session.notify(client, "No path to download", str(exc), color="yellow")
        return
    for browser in ([client] if client is not None else session.clients()):
        browser.send_file_download(name, data, save_immediately=True)
