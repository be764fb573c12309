"""WKT scenes: one geometry per line, tagged with its role (docs/scene-format.md, "WKT").

::

    # comments and blank lines are ignored
    NAME "paper"                                  (a JSON string; optional: the file's stem)
    DESCRIPTION "The paper's field ..."           (a JSON string; optional)
    RADIUS 2.5                                    (optional)
    BOUNDS POLYGON ((0 0, 200 0, 200 200, 0 200, 0 0))   (optional: box around all, + 5 %)
    START POINT (20 180)
    TARGET POINT (160 90)
    POLYGON ((40 140, 60 120, 100 140, 60 160, 40 140))  (an obstacle; OBSTACLE may precede it)
    MULTIPOLYGON (((...)), ((...)))               (one obstacle per polygon)
    LINK LINESTRING (40 140, 0 140)               (optional explicit links, in order)

Keywords are case-insensitive. Geometries are parsed by shapely (GEOS); numbers are written
exactly (the shortest text that reads back to the same float), so JSON -> WKT -> JSON is equal.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import shapely
from shapely.errors import GEOSException
from shapely.geometry import box

from planner.formats import SceneData, finish

__all__ = ["scene_data_from_wkt", "wkt_from_scene"]

_ROLES = {"BOUNDS": "Polygon", "START": "Point", "TARGET": "Point", "LINK": "LineString",
          "OBSTACLE": None}
_TEXT = {"NAME", "DESCRIPTION"}
_WKT_TYPES = {"POLYGON", "MULTIPOLYGON", "POINT", "LINESTRING", "MULTIPOINT",
              "MULTILINESTRING", "GEOMETRYCOLLECTION"}
_HEAD = re.compile(r"\s*([A-Za-z]+)\s*(.*?)\s*$", re.S)
MAX_LINE = 4 * 1024 * 1024
"""Longest line read (an obstacle of 10 000 vertices with long numbers is about 500 kB)."""


def _error(msg: str) -> Exception:
    from planner.scene import SceneError

    return SceneError(msg)


def _parse(src: str, at: str, text: str) -> Any:
    try:
        geom = shapely.from_wkt(text)
    except (GEOSException, ValueError) as exc:
        reason = " ".join(str(exc).split()).removeprefix("ParseException: ")
        raise _error(f"{src}: {at}: invalid WKT: {reason[:200]}") from None
    if geom is None or geom.is_empty:
        raise _error(f"{src}: {at}: empty geometry")
    if shapely.has_z(geom):
        geom = shapely.force_2d(geom)
    return geom


def scene_data_from_wkt(text: str, src: str) -> SceneData:
    """The JSON form of a WKT scene (raises SceneError, one line naming the line)."""
    from planner.scene import MAX_OBSTACLES

    out: dict[str, Any] = {"name": Path(src).stem or "scene"}
    obstacles: list = []
    labels: list[str] = []
    links: list = []
    link_labels: list[str] = []
    points: list = []
    for n, line in enumerate(text.splitlines(), 1):
        at = f"line {n}"
        if len(line) > MAX_LINE:
            raise _error(f"{src}: {at}: longer than {MAX_LINE} characters")
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        m = _HEAD.match(line)
        word = m[1].upper() if m else ""
        rest = m[2] if m else line
        if word in _TEXT:
            try:
                value = json.loads(rest)
            except ValueError:
                value = None
            if not isinstance(value, str):
                raise _error(f"{src}: {at}: {word} needs a JSON string (\"...\"), got "
                             f"{rest[:40]!r}")
            out[word.lower()] = value
            continue
        if word == "RADIUS":
            try:
                out["radius"] = float(rest)
            except ValueError:
                raise _error(f"{src}: {at}: RADIUS needs a number, got {rest[:40]!r}") from None
            continue
        if word in _WKT_TYPES:
            word, rest = "OBSTACLE", line
        if word not in _ROLES:
            raise _error(f"{src}: {at}: expected a WKT geometry or one of NAME, DESCRIPTION, "
                         f"RADIUS, BOUNDS, START, TARGET, OBSTACLE, LINK; got {word[:20]!r}")
        geom = _parse(src, at, rest)
        kind = geom.geom_type
        want = _ROLES[word]
        if word == "OBSTACLE":
            if kind not in ("Polygon", "MultiPolygon"):
                raise _error(f"{src}: {at}: an obstacle is a POLYGON or MULTIPOLYGON, got "
                             f"{kind.upper()}")
            parts = list(getattr(geom, "geoms", [geom]))
            for k, poly in enumerate(parts, 1):
                where = at if len(parts) == 1 else f"{at}, polygon {k}"
                if poly.interiors:
                    raise _error(f"{src}: {where}: has {len(poly.interiors)} hole(s); "
                                 f"obstacles with holes are not supported")
                ring = [list(p) for p in poly.exterior.coords[:-1]]
                obstacles.append(ring)
                labels.append(where)
                points.extend(ring)
            if len(obstacles) > MAX_OBSTACLES:
                raise _error(f"{src}: more than {MAX_OBSTACLES} obstacles (the limit)")
            continue
        if kind != want:
            raise _error(f"{src}: {at}: {word} needs a {want.upper()}, got {kind.upper()}")
        key = word.lower()
        if word == "LINK":
            coords = [list(p) for p in geom.coords]
            if len(coords) != 2:
                raise _error(f"{src}: {at}: a LINK is a LINESTRING of 2 points, got "
                             f"{len(coords)}")
            links.append(coords)
            link_labels.append(at)
            continue
        if key in out:
            raise _error(f"{src}: {at}: a second {word}")
        if word == "BOUNDS":
            if geom.interiors or not geom.equals(box(*geom.bounds)):
                raise _error(f"{src}: {at}: BOUNDS must be an axis-aligned rectangle")
            out["bounds"] = list(geom.bounds)
        else:
            out[key] = [geom.x, geom.y]
            points.append(out[key])
    for word in ("START", "TARGET"):
        if word.lower() not in out:
            raise _error(f"{src}: no {word} POINT (x y) line")
    return finish(out, "wkt", points, obstacles, labels, links, link_labels)


def _n(v: float) -> str:
    """The shortest text that reads back as the same float (``200`` for 200.0)."""
    text = repr(float(v))
    return text[:-2] if text.endswith(".0") else text


def _pts(coords: Any) -> str:
    return ", ".join(f"{_n(x)} {_n(y)}" for x, y in coords)


def wkt_from_scene(scene: Any) -> str:
    """A scene as a WKT file of the convention above (reads back equal)."""
    lines = ["# antlink scene, WKT: one tagged geometry per line (docs/scene-format.md)",
             f"NAME {json.dumps(scene.name)}"]
    if scene.description:
        lines.append(f"DESCRIPTION {json.dumps(scene.description)}")
    if scene.radius:
        lines.append(f"RADIUS {_n(scene.radius)}")
    xmin, ymin, xmax, ymax = scene.bounds
    corners = [(xmin, ymin), (xmax, ymin), (xmax, ymax), (xmin, ymax), (xmin, ymin)]
    lines.append(f"BOUNDS POLYGON (({_pts(corners)}))")
    lines.append(f"START POINT ({_pts([scene.start])})")
    lines.append(f"TARGET POINT ({_pts([scene.target])})")
    lines += [f"POLYGON (({_pts(o.exterior.coords)}))" for o in scene.obstacles]
    if scene.links is not None:
        lines += [f"LINK LINESTRING ({_pts(link)})" for link in scene.links]
    return "\n".join(lines) + "\n"
