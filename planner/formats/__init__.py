"""Scene file formats: antlink JSON, GeoJSON, WKT and ROS map_server maps (docs/scene-format.md).

Every format is read into the antlink JSON form (a dict) and validated by
:func:`planner.scene.scene_from_dict`, so one set of checks, limits and one-line messages serves
all of them; a message that names an obstacle or a link also names where it came from (the
GeoJSON feature, the WKT line). The format is chosen by the file's extension (``.json``,
``.geojson``, ``.wkt``, ``.yaml``/``.yml`` for a ROS map) and, for any other name, by its
content (a JSON object, GeoJSON by its ``"type"``; a YAML map with ``image:``; else WKT).
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from planner.jsonfile import JSONFileError, decode_text, read_json_file, read_limited

__all__ = ["FORMATS", "WRITABLE", "SceneData", "format_of", "read_scene_data", "scene_text",
           "relabel"]

FORMATS = ("json", "geojson", "wkt", "rosmap")
WRITABLE = ("json", "geojson", "wkt")
_BY_EXTENSION = {".json": "json", ".geojson": "geojson", ".wkt": "wkt", ".yaml": "rosmap",
                 ".yml": "rosmap"}


@dataclass
class SceneData:
    """A scene file decoded into the JSON form, with where each obstacle and link came from
    (``"feature 3"``, ``"line 7"``; empty for antlink JSON, whose numbers are the file's)."""

    data: Any
    format: str
    obstacles: list[str] = field(default_factory=list)
    links: list[str] = field(default_factory=list)


def format_of(path: str | Path, head: bytes | None = None) -> str | None:
    """The format a file name (or, failing that, its first bytes) says, or None."""
    fmt = _BY_EXTENSION.get(Path(path).suffix.lower())
    if fmt is not None or head is None:
        return fmt
    text = head.lstrip(b"\xef\xbb\xbf \t\r\n")
    if text.startswith((b"{", b"[")):
        return "json"
    if re.search(rb"(?m)^\s*image\s*:", head):
        return "rosmap"
    return "wkt"


def read_scene_data(path: str | Path, *, unknown: str | None = None,
                    start: Sequence[float] | None = None,
                    target: Sequence[float] | None = None) -> SceneData:
    """Read a scene file of any supported format into the JSON form.

    ``unknown`` (``"occupied"``, the default, or ``"free"``) says what a ROS map's unknown
    cells are; ``start``/``target`` (the caller's, replacing the file's) are kept out of a
    map's simplified outlines.

    Raises:
        SceneError: one line naming the file and the problem.
    """
    from planner.scene import MAX_DEPTH, MAX_FILE_BYTES, MAX_VALUES, SceneError

    src = str(path)
    try:
        fmt = format_of(path)
        if fmt is None:
            fmt = format_of(path, read_limited(path, MAX_FILE_BYTES)[:4096])  # JSON by default
        if fmt == "rosmap":
            from planner.formats.rosmap import read_map

            return read_map(path, unknown=unknown, start=start, target=target)
        if unknown is not None:
            raise SceneError(f"{src}: unknown cells are a ROS map's ('--unknown'); this is "
                             f"a {fmt.upper() if fmt == 'wkt' else 'JSON'} scene")
        if fmt == "wkt":
            from planner.formats.wkt import scene_data_from_wkt

            raw = read_limited(path, MAX_FILE_BYTES, "WKT file")
            return scene_data_from_wkt(decode_text(src, raw, "WKT"), src)
        data = read_json_file(path, max_bytes=MAX_FILE_BYTES, max_depth=MAX_DEPTH,
                              max_values=MAX_VALUES)
    except JSONFileError as exc:
        raise SceneError(str(exc)) from None
    from planner.formats.geojson import is_geojson, scene_data_from_geojson

    if is_geojson(data):
        return scene_data_from_geojson(data, src)
    if fmt == "geojson":
        raise SceneError(f"{src}: not GeoJSON: expected an object with \"type\": "
                         f"\"FeatureCollection\"")
    return SceneData(data, "json")


_OBSTACLES = re.compile(r"\bobstacles (\d+) and (\d+)")
_OBSTACLE = re.compile(r"\bobstacle (\d+)(?! and)")
_LINK = re.compile(r"\blink (\d+)")


def relabel(message: str, found: SceneData) -> str:
    """A loader message with each obstacle/link number followed by where it came from."""
    def name(labels: list[str], k: str) -> str:
        i = int(k) - 1
        return f" ({labels[i]})" if 0 <= i < len(labels) and labels[i] else ""

    if found.obstacles:
        message = _OBSTACLES.sub(lambda m: f"obstacles {m[1]}{name(found.obstacles, m[1])} "
                                           f"and {m[2]}{name(found.obstacles, m[2])}", message)
        message = _OBSTACLE.sub(lambda m: f"obstacle {m[1]}{name(found.obstacles, m[1])}",
                                message)
    if found.links:
        message = _LINK.sub(lambda m: f"link {m[1]}{name(found.links, m[1])}", message)
    return message


def scene_text(scene: Any, fmt: str) -> str:
    """A scene written in one of ``WRITABLE`` (exact: reading it back gives the same scene)."""
    if fmt == "json":
        return _json_text(scene.to_dict())
    if fmt == "geojson":
        from planner.formats.geojson import geojson_from_scene

        return json.dumps(geojson_from_scene(scene), indent=1) + "\n"
    if fmt == "wkt":
        from planner.formats.wkt import wkt_from_scene

        return wkt_from_scene(scene)
    raise ValueError(f"cannot write format {fmt!r} (writable: {', '.join(WRITABLE)})")


def _json_text(data: dict[str, Any]) -> str:
    """The shipped scenes' layout: one key per line, one obstacle or link per line."""
    lines = []
    for key, value in data.items():
        if key in ("obstacles", "links") and value:
            rows = ",\n".join(f"    {json.dumps(v)}" for v in value)
            text = f"[\n{rows}\n  ]"
        else:
            text = json.dumps(value)
        lines.append(f"  {json.dumps(key)}: {text}")
    return "{\n" + ",\n".join(lines) + "\n}\n"


def finish(out: dict[str, Any], fmt: str, points: list, obstacles: list, labels: list[str],
           links: list, link_labels: list[str]) -> SceneData:
    """The JSON form of a GeoJSON/WKT scene once its geometries are read: bounds around
    everything when the file has none, obstacles and links in file order."""
    if "bounds" not in out:
        found = default_bounds(points)
        if found is not None:
            out["bounds"] = found
    out["obstacles"] = obstacles
    if links:
        out["links"] = links
    return SceneData(out, fmt, labels, link_labels)


def default_bounds(points: Sequence[Sequence[float]]) -> list[float] | None:
    """Bounds for a file without them: the box around every vertex, S and T, grown by 5 % of
    its longer side on each side (so obstacles at the edge do not become walls)."""
    xs, ys = [], []
    for p in points:
        try:
            x, y = float(p[0]), float(p[1])
        except (TypeError, ValueError, IndexError):
            continue
        if x == x and y == y and abs(x) != float("inf") and abs(y) != float("inf"):
            xs.append(x)
            ys.append(y)
    if not xs:
        return None
    xmin, xmax, ymin, ymax = min(xs), max(xs), min(ys), max(ys)
    pad = 0.05 * max(xmax - xmin, ymax - ymin) or 1.0
    return [xmin - pad, ymin - pad, xmax + pad, ymax + pad]
