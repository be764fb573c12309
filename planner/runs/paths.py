"""Paths a robot can use: cleaned of repeated points, written as CSV, GeoJSON or ROS
``nav_msgs/Path`` (YAML).

A planner's path may repeat a point: the colony's path crosses every link of its corridor and
two links that share an obstacle vertex give the same point twice when both are crossed at
that vertex (the paper's colony path has 3 zero-length segments out of 7). A path follower
computes its heading from consecutive points, so a zero-length segment has none.
:func:`clean_path` removes them; every writer here writes cleaned paths only.

Pure functions (numpy, PyYAML); files are written by :func:`planner.atomic.write_files`.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["PATH_KINDS", "PATH_FORMATS", "PathFormatError", "clean_path", "zero_segments",
           "csv_text", "geojson_feature", "path_properties", "nav_path", "yaw_quaternion",
           "nav_path_yaml", "path_format", "path_text", "path_file_text"]

PATH_KINDS = ("colony", "dijkstra", "global")
"""Which path to write: the colony's best, the Dijkstra route's, the exact global optimum."""

PATH_FORMATS: dict[str, str] = {".csv": "csv", ".geojson": "geojson", ".json": "geojson",
                                ".yaml": "nav_path", ".yml": "nav_path"}
"""File name extension -> format (``--path-out``)."""

class PathFormatError(ValueError):
    """A path file name whose extension names no path format (one line)."""


def clean_path(points: Sequence[Sequence[float]] | np.ndarray, tol: float = 0.0) -> np.ndarray:
    """The path without repeated consecutive points: no segment is ``tol`` long or shorter.
    A point at most ``tol`` from the last kept one is dropped, and so is a kept point at
    most ``tol`` from the last point T; the path starts at the first point S and ends at T
    exactly, and every dropped point is within ``tol`` of a kept one.

    When S and T are within ``tol`` (S == T) the path is that one point ``[S]``, ``(1, 2)``;
    an empty path stays empty ``(0, 2)``. Returns a new read-only float array.

    Raises:
        ValueError: for points that are not ``(k, 2)`` finite numbers, or a negative ``tol``.
    """
    pts = np.asarray(points, dtype=float)
    if pts.size == 0:
        pts = pts.reshape(0, 2)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"a path must be (k, 2) points, got shape {pts.shape}")
    if not np.isfinite(pts).all():
        raise ValueError("a path's points must be finite numbers")
    if not (tol >= 0.0 and math.isfinite(tol)):
        raise ValueError(f"tol={tol!r}: expected a finite number >= 0")
    if len(pts) < 2:
        out = pts.copy()
        out.setflags(write=False)
        return out
    last = len(pts) - 1
    keep = [0]
    start, near_t = 1, False
    while True:
        for i in range(start, last):
            if math.dist(pts[i], pts[keep[-1]]) > tol and not (
                    near_t and math.dist(pts[i], pts[last]) <= tol):
                keep.append(i)
        if len(keep) == 1 or math.dist(pts[keep[-1]], pts[last]) > tol:
            break
        # The last kept point is within tol of T: drop it, so the path ends at T with no
        # short segment, and look again at the points it stood for (all within 2 tol of T),
        # keeping only those farther than tol from T as well.
        start, near_t = keep.pop() + 1, True
    if math.dist(pts[keep[-1]], pts[last]) > tol:
        keep.append(last)
    out = pts[keep].copy()
    out.setflags(write=False)
    return out


def zero_segments(points: Sequence[Sequence[float]] | np.ndarray, tol: float = 0.0) -> int:
    """How many segments of a path are ``tol`` long or shorter (0 for a clean path)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) < 2:
        return 0
    return int((np.hypot(*np.diff(pts, axis=0).T) <= tol).sum())


def _pairs(points: np.ndarray) -> list[list[float]]:
    return [[float(x), float(y)] for x, y in np.asarray(points, dtype=float).reshape(-1, 2)]


def csv_text(points: Sequence[Sequence[float]] | np.ndarray) -> str:
    """``x,y`` then one row per point (shortest round-trip decimal form of each float)."""
    rows = [f"{x!r},{y!r}" for x, y in _pairs(np.asarray(points))]
    return "\n".join(["x,y", *rows]) + "\n"


def geojson_feature(points: Sequence[Sequence[float]] | np.ndarray,
                    properties: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """A GeoJSON Feature (RFC 7946) of the path: a LineString, or a Point for a one-point
    path (S == T; a LineString needs two positions). ``properties`` are copied as given.

    Raises:
        ValueError: for an empty path (no path from S to T).
    """
    coords = _pairs(np.asarray(points))
    if not coords:
        raise ValueError("no path from S to T: nothing to write")
    geometry = ({"type": "Point", "coordinates": coords[0]} if len(coords) == 1 else
                {"type": "LineString", "coordinates": coords})
    return {"type": "Feature", "geometry": geometry, "properties": dict(properties or {})}


def yaw_quaternion(yaw: float) -> dict[str, float]:
    """The rotation by ``yaw`` radians about z as a unit quaternion ``{x, y, z, w}``."""
    return {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2.0), "w": math.cos(yaw / 2.0)}


def nav_path(points: Sequence[Sequence[float]] | np.ndarray, frame_id: str = "map",
             stamp: float = 0.0) -> dict[str, Any]:
    """The path as a ROS ``nav_msgs/Path`` message (plain dicts, ROS 2 field names):
    ``header {frame_id, stamp {sec, nanosec}}`` and one ``geometry_msgs/PoseStamped`` per
    point, z = 0, each facing the next point (the last keeps the heading of the segment that
    reaches it; a one-point path faces +x). ``stamp``: seconds (0: "now" to most ROS tools).

    Raises:
        ValueError: for an empty path (no path from S to T) or a negative or non-finite stamp.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if not len(pts):
        raise ValueError("no path from S to T: nothing to write")
    if not (math.isfinite(stamp) and stamp >= 0.0):
        raise ValueError(f"stamp={stamp!r}: expected seconds >= 0")
    sec = int(stamp)
    nanosec = min(int(round((stamp - sec) * 1e9)), 999_999_999)
    frame = str(frame_id)
    d = np.diff(pts, axis=0)
    yaws = np.arctan2(d[:, 1], d[:, 0]).tolist()
    yaws.append(yaws[-1] if yaws else 0.0)
    poses = [{"header": {"frame_id": frame, "stamp": {"sec": sec, "nanosec": nanosec}},
              "pose": {"position": {"x": float(x), "y": float(y), "z": 0.0},
                       "orientation": yaw_quaternion(yaw)}}
             for (x, y), yaw in zip(pts.tolist(), yaws)]
    return {"header": {"frame_id": frame, "stamp": {"sec": sec, "nanosec": nanosec}},
            "poses": poses}


def nav_path_yaml(message: Mapping[str, Any]) -> str:
    """A ``nav_msgs/Path`` dict as YAML (what ``ros2 topic pub /plan nav_msgs/msg/Path``
    takes as its message argument)."""
    import yaml

    return str(yaml.safe_dump(dict(message), sort_keys=False, default_flow_style=False))


def path_properties(scene: str, which: str, length: float, radius: float) -> dict[str, Any]:
    """The GeoJSON properties of a written path: ``scene`` (its name), ``which`` (colony,
    dijkstra, global), ``length``, ``radius`` (the robot's) and ``planner`` ("antlink")."""
    return {"scene": scene, "which": which, "length": float(length), "radius": float(radius),
            "planner": "antlink"}


def path_format(filename: str | os.PathLike[str]) -> str:
    """The format of a path file by its extension: ``csv``, ``geojson`` or ``nav_path``.

    Raises:
        PathFormatError: for another extension (naming it and the allowed ones).
    """
    suffix = Path(filename).suffix.lower()
    if suffix not in PATH_FORMATS:
        shown = f"extension '{suffix}'" if suffix else "no extension"
        raise PathFormatError(f"{os.fspath(filename)}: {shown}: a path file must end in "
                              f"{', '.join(PATH_FORMATS)}")
    return PATH_FORMATS[suffix]


def path_text(points: Sequence[Sequence[float]] | np.ndarray, fmt: str, *,
              properties: Mapping[str, Any] | None = None, frame_id: str = "map") -> str:
    """The path as the text of a ``fmt`` file (see :func:`path_format`); ``properties`` go
    into the GeoJSON Feature, ``frame_id`` into the nav_msgs/Path header."""
    if fmt == "csv":
        return csv_text(points)
    if fmt == "geojson":
        return json.dumps(geojson_feature(points, properties), indent=1) + "\n"
    if fmt == "nav_path":
        return nav_path_yaml(nav_path(points, frame_id))
    raise ValueError(f"unknown path format {fmt!r} (expected csv, geojson or nav_path)")


def path_file_text(points: Sequence[Sequence[float]] | np.ndarray, fmt: str, *, scene_name: str,
                   bounds: Sequence[float], which: str, length: float, radius: float,
                   frame_id: str = "map") -> str:
    """The text of a path file as every front end writes it (``Result.save``, ``antlink solve
    --path-out``, the viewer's downloads): ``points`` cleaned at the scene's tolerance
    (``planner.geometry.tolerance(bounds)``), then :func:`path_text` with the
    :func:`path_properties` of ``scene_name``, ``which``, ``length`` and ``radius``.

    Raises:
        ValueError: an empty path (no path from S to T), an unknown ``fmt``, bad points.
    """
    from planner.geometry import tolerance  # shapely: only when a file is written

    return path_text(clean_path(points, tolerance(bounds)), fmt,
                     properties=path_properties(scene_name, which, length, radius),
                     frame_id=frame_id)
