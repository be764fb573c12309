"""WKT scenes: one standard WKT geometry, antlink's other fields in a JSON sidecar.

antlink writes (docs/scene-format.md, "WKT") ``FILE.wkt``, one geometry that any WKT reader
(``shapely.from_wkt``, GDAL, PostGIS) takes, one member per line::

    GEOMETRYCOLLECTION (
    POINT (20 180),                                   S: the first POINT
    POINT (160 90),                                   T: the second POINT
    POLYGON ((40 140, 60 120, 100 140, 60 160, 40 140)),   the obstacles, in order
    LINESTRING (40 140, 0 140)                        explicit links, in order (end A first)
    )

and ``FILE.wkt.json`` beside it, the fields WKT has no place for: ``{"name", "description",
"bounds", "radius"}`` (each optional when read). Read: a GEOMETRYCOLLECTION as above, or a
plain POLYGON / MULTIPOLYGON / GEOMETRYCOLLECTION of polygons (no POINTs: S and T from
``--start``/``--target``); without a sidecar the name is the file's stem and the bounds the
box around everything, grown by 5 %. The tagged lines of antlink 0.1 are still read::

    # comments and blank lines are ignored
    NAME "paper"                                  (a JSON string; optional: the file's stem)
    DESCRIPTION "The paper's field ..."           (a JSON string; optional)
    RADIUS 2.5                                    (optional)
    BOUNDS POLYGON ((0 0, 200 0, 200 200, 0 200, 0 0))   (optional: box around all, + 5 %)
    START POINT (20 180)
    TARGET POINT (160 90)
    POLYGON ((40 140, 60 120, 100 140, 60 160, 40 140))  (an obstacle; OBSTACLE may precede it)
    LINK LINESTRING (40 140, 0 140)               (optional explicit links, in order)

Numbers are written exactly (the shortest text that reads back to the same float), so
JSON -> WKT (+ sidecar) -> JSON is equal.
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import shapely
from shapely.errors import GEOSException
from shapely.geometry import box

from planner.formats.common import SceneData, finish
from planner.scene.errors import MAX_OBSTACLES, SceneError

__all__ = ["scene_data_from_wkt", "wkt_from_scene", "sidecar_text", "read_sidecar",
           "SIDECAR_KEYS"]

SIDECAR_KEYS = ("name", "description", "bounds", "radius")
"""The fields of ``FILE.wkt.json``."""
_ROLES = {"BOUNDS": "Polygon", "START": "Point", "TARGET": "Point", "LINK": "LineString",
          "OBSTACLE": None}
_TEXT = {"NAME", "DESCRIPTION"}
_WKT_TYPES = {"POLYGON", "MULTIPOLYGON", "POINT", "LINESTRING", "MULTIPOINT",
              "MULTILINESTRING", "GEOMETRYCOLLECTION"}
_HEAD = re.compile(r"\s*([A-Za-z]+)\s*(.*?)\s*$", re.S)
MAX_LINE = 4 * 1024 * 1024
"""Longest line read (an obstacle of 10 000 vertices with long numbers is about 500 kB)."""
_HINTS = {"start": "START POINT (x y) line", "target": "TARGET POINT (x y) line",
          "both": "START or TARGET POINT line"}
_HINTS_WKT = {"start": "start (a GEOMETRYCOLLECTION's first POINT is S)",
              "target": "target (a GEOMETRYCOLLECTION's second POINT is T)",
              "both": "start or target (plain WKT polygons; a GEOMETRYCOLLECTION's first two "
                      "POINTs are S and T)"}


def _parse(src: str, at: str, text: str) -> Any:
    try:
        geom = shapely.from_wkt(text)
    except (GEOSException, ValueError) as exc:
        reason = " ".join(str(exc).split()).removeprefix("ParseException: ")
        where = f"{at}: " if at else ""
        raise SceneError(f"{src}: {where}invalid WKT: {reason[:200]}") from None
    if geom is None or (geom.is_empty and at):
        raise SceneError(f"{src}: {at or 'the geometry'}: empty geometry")
    if shapely.has_z(geom):
        geom = shapely.force_2d(geom)
    return geom


def _tagged(text: str) -> bool:
    """Whether a WKT file is antlink 0.1's tagged lines (a comment, a keyword, or several
    geometries one per line) rather than one WKT geometry."""
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    if not lines:
        return False
    for ln in lines:
        m = _HEAD.match(ln)
        if ln.startswith("#") or (m and m[1].upper() in _ROLES.keys() | _TEXT | {"RADIUS"}):
            return True
    if lines[0].upper().startswith("GEOMETRYCOLLECTION"):
        return False
    starts = sum(1 for ln in lines if (m := _HEAD.match(ln)) and m[1].upper() in _WKT_TYPES)
    return starts > 1


def scene_data_from_wkt(text: str, src: str, given: Mapping[str, Any] | None = None,
                        extra: Mapping[str, Any] | None = None) -> SceneData:
    """The JSON form of a WKT scene (raises SceneError, one line naming the member or line).

    ``given``: the caller's start/target (they replace the file's, which may then be
    missing); ``extra``: the sidecar's fields (see :func:`read_sidecar`)."""
    given = dict(given or {})
    if _tagged(text):
        return _tagged_scene(text, src, given)
    return _geometry_scene(text, src, given, dict(extra or {}))


def _rings_of(src: str, where: str, geom: Any, obstacles: list, labels: list[str],
              points: list) -> None:
    parts = list(getattr(geom, "geoms", [geom]))
    for k, poly in enumerate(parts, 1):
        at = where if len(parts) == 1 else f"{where}, polygon {k}"
        if poly.is_empty:
            raise SceneError(f"{src}: {at}: empty polygon")
        if poly.interiors:
            raise SceneError(f"{src}: {at}: has {len(poly.interiors)} hole(s); obstacles with "
                             f"holes are not supported")
        ring = [list(p) for p in poly.exterior.coords[:-1]]
        obstacles.append(ring)
        labels.append(at)
        points.extend(ring)
    if len(obstacles) > MAX_OBSTACLES:
        raise SceneError(f"{src}: more than {MAX_OBSTACLES} obstacles (the limit)")


def _geometry_scene(text: str, src: str, given: dict[str, Any],
                    extra: dict[str, Any]) -> SceneData:
    """One standard WKT geometry (and the sidecar's fields) as the JSON form."""
    if not text.strip():
        raise SceneError(f"{src}: the file is empty (expected a WKT geometry)")
    geom = _parse(src, "", text)
    out: dict[str, Any] = {"name": Path(src).stem or "scene", **extra}
    obstacles: list = []
    labels: list[str] = []
    links: list = []
    link_labels: list[str] = []
    points: list = []
    found: list[list[float]] = []
    kind = geom.geom_type
    if kind in ("Polygon", "MultiPolygon"):
        _rings_of(src, "geometry 1", geom, obstacles, labels, points)
    elif kind == "GeometryCollection":
        for i, g in enumerate(geom.geoms, 1):
            at = f"geometry {i} ({g.geom_type.upper()})"
            if g.is_empty:
                raise SceneError(f"{src}: {at}: empty geometry")
            if g.geom_type in ("Polygon", "MultiPolygon"):
                _rings_of(src, at, g, obstacles, labels, points)
            elif g.geom_type == "Point":
                found.append([g.x, g.y])
            elif g.geom_type == "LineString":
                links.append(_link(src, at, g, "a LINESTRING is a link"))
                link_labels.append(at)
            else:
                raise SceneError(f"{src}: {at}: not part of a scene (POINTs S and T, POLYGONs, "
                                 f"LINESTRING links)")
    else:
        raise SceneError(f"{src}: a WKT scene is a POLYGON, MULTIPOLYGON or GEOMETRYCOLLECTION, "
                         f"got {kind.upper()}")
    if len(found) not in (0, 2):
        raise SceneError(f"{src}: {len(found)} POINT{'' if len(found) == 1 else 's'}; a scene's "
                         f"GEOMETRYCOLLECTION holds two, S first, then T (or none, with --start "
                         f"and --target)")
    if found:
        out["start"], out["target"] = found
    return finish(src, out, "wkt", points, obstacles, labels, links, link_labels, given,
                  _HINTS_WKT)


def _tagged_scene(text: str, src: str, given: dict[str, Any]) -> SceneData:
    """antlink 0.1's tagged lines as the JSON form."""
    out: dict[str, Any] = {"name": Path(src).stem or "scene"}
    obstacles: list = []
    labels: list[str] = []
    links: list = []
    link_labels: list[str] = []
    points: list = []
    for n, line in enumerate(text.splitlines(), 1):
        at = f"line {n}"
        if len(line) > MAX_LINE:
            raise SceneError(f"{src}: {at}: longer than {MAX_LINE} characters")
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
                raise SceneError(f"{src}: {at}: {word} needs a JSON string (\"...\"), got "
                                 f"{rest[:40]!r}")
            out[word.lower()] = value
            continue
        if word == "RADIUS":
            try:
                out["radius"] = float(rest)
            except ValueError:
                raise SceneError(f"{src}: {at}: RADIUS needs a number, got {rest[:40]!r}") from None
            continue
        if word in _WKT_TYPES:
            word, rest = "OBSTACLE", line
        if word not in _ROLES:
            raise SceneError(f"{src}: {at}: expected a WKT geometry or one of NAME, DESCRIPTION, "
                             f"RADIUS, BOUNDS, START, TARGET, OBSTACLE, LINK; got {word[:20]!r}")
        geom = _parse(src, at, rest)
        kind = geom.geom_type
        want = _ROLES[word]
        if word == "OBSTACLE":
            if kind not in ("Polygon", "MultiPolygon"):
                raise SceneError(f"{src}: {at}: an obstacle is a POLYGON or MULTIPOLYGON, got "
                                 f"{kind.upper()}")
            _rings_of(src, at, geom, obstacles, labels, points)
            continue
        if kind != want:
            raise SceneError(f"{src}: {at}: {word} needs a {str(want).upper()}, got "
                             f"{kind.upper()}")
        key = word.lower()
        if word == "LINK":
            links.append(_link(src, at, geom, "a LINK is a LINESTRING"))
            link_labels.append(at)
            continue
        if key in out:
            raise SceneError(f"{src}: {at}: a second {word}")
        if word == "BOUNDS":
            if geom.interiors or not geom.equals(box(*geom.bounds)):
                raise SceneError(f"{src}: {at}: BOUNDS must be an axis-aligned rectangle")
            out["bounds"] = list(geom.bounds)
        else:
            out[key] = [geom.x, geom.y]
    return finish(src, out, "wkt", points, obstacles, labels, links, link_labels, given,
                  _HINTS)


def read_sidecar(path: Path) -> dict[str, Any] | None:
    """The antlink fields of ``FILE.wkt.json`` (None when there is none): an object of
    ``SIDECAR_KEYS`` only, read within the JSON file limits (the loader checks the values).

    Raises:
        SceneError: one line naming the sidecar.
    """
    from planner.jsonfile import JSONFileError, read_json_file

    try:
        if not path.is_file():
            return None
    except (OSError, ValueError):
        return None
    try:
        data = read_json_file(path, max_bytes=1024 * 1024, max_depth=4, max_values=100)
    except JSONFileError as exc:
        raise SceneError(str(exc)) from None
    if not isinstance(data, dict):
        raise SceneError(f"{path}: a WKT scene's sidecar must be a JSON object of "
                         f"{', '.join(SIDECAR_KEYS)}")
    bad = sorted(str(k) for k in data if k not in SIDECAR_KEYS)
    if bad:
        raise SceneError(f"{path}: unknown field(s) {', '.join(repr(k[:40]) for k in bad[:5])} "
                         f"(a WKT scene's sidecar holds {', '.join(SIDECAR_KEYS)})")
    return data


def _n(v: float) -> str:
    """The shortest text that reads back as the same float (``200`` for 200.0)."""
    text = repr(float(v))
    return text[:-2] if text.endswith(".0") else text


def _pts(coords: Any) -> str:
    return ", ".join(f"{_n(x)} {_n(y)}" for x, y in coords)


def wkt_from_scene(scene: Any) -> str:
    """A scene as one standard WKT GEOMETRYCOLLECTION: S and T (the first two POINTs), the
    obstacles (POLYGONs) and the explicit links (LINESTRINGs), one member per line. The
    rest goes into the sidecar (:func:`sidecar_text`)."""
    members = [f"POINT ({_pts([scene.start])})", f"POINT ({_pts([scene.target])})"]
    members += [f"POLYGON (({_pts(o.exterior.coords)}))" for o in scene.obstacles]
    if scene.links is not None:
        members += [f"LINESTRING ({_pts(link)})" for link in scene.links]
    return "GEOMETRYCOLLECTION (\n" + ",\n".join(members) + "\n)\n"


def sidecar_text(scene: Any) -> str:
    """``FILE.wkt.json``: the scene's name, description, bounds and radius."""
    data: dict[str, Any] = {"name": scene.name, "description": scene.description,
                            "bounds": list(scene.bounds)}
    if scene.radius:
        data["radius"] = scene.radius
    return json.dumps(data, indent=1) + "\n"


def _link(src: str, at: str, geom: Any, what: str) -> list[list[float]]:
    """A link's two end points from a LINESTRING (``what``: how the message names it)."""
    coords = [list(p) for p in geom.coords]
    if len(coords) != 2:
        raise SceneError(f"{src}: {at}: {what} of 2 points, got {len(coords)}")
    return coords
