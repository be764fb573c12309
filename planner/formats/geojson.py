"""GeoJSON scenes (RFC 7946) <-> the antlink JSON form.

Convention (docs/scene-format.md, "GeoJSON"): Polygon features are obstacles (a MultiPolygon
or a GeometryCollection of polygons is split into one obstacle per polygon; holes are
refused), Point features with the property ``role: start`` / ``role: target`` are S and T, an
optional Polygon with ``role: bounds`` (an axis-aligned rectangle) is the field, LineString
features with ``role: link`` are explicit link lines in order. The collection's foreign
members ``name``, ``description`` and ``radius`` carry the rest. Without bounds the field is
the box around everything, grown by 5 %. Plain GeoJSON, a FeatureCollection, a single Feature
or a bare Polygon / MultiPolygon / GeometryCollection without antlink's roles, is a scene once
``--start`` and ``--target`` give S and T.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import shapely
from shapely.geometry import box, mapping

from planner.formats.common import SceneData, finish
from planner.scene.checks import kind_of
from planner.scene.errors import MAX_OBSTACLES, SceneError

__all__ = ["is_geojson", "scene_data_from_geojson", "geojson_from_scene"]

_HINTS = {"start": 'Point feature with "role": "start"',
          "target": 'Point feature with "role": "target"',
          "both": 'Point feature with "role": "start" or "target"'}
_GEOMETRIES = {"Polygon", "MultiPolygon", "GeometryCollection"}
"""Bare geometries read as a scene's obstacles (plain GeoJSON)."""
_GEOJSON_TYPES = {"FeatureCollection", "Feature", "Polygon", "MultiPolygon", "Point",
                  "LineString", "MultiPoint", "MultiLineString", "GeometryCollection"}


def is_geojson(data: Any) -> bool:
    """True for a decoded JSON object that is GeoJSON (it has a GeoJSON ``type``)."""
    return isinstance(data, dict) and data.get("type") in _GEOJSON_TYPES


def _ring(src: str, where: str, ring: Any) -> list:
    """A closed GeoJSON ring as the loader's open vertex list (z dropped)."""
    if not isinstance(ring, list) or len(ring) < 4:
        raise SceneError(f"{src}: {where}: a polygon ring must be a list of at least 4 positions "
                         f"(closed: the last repeats the first), got "
                         f"{len(ring) if isinstance(ring, list) else kind_of(ring)}"
                         f"{' positions' if isinstance(ring, list) else ''}")
    out = []
    for j, p in enumerate(ring, 1):
        if not isinstance(p, list) or len(p) not in (2, 3):
            raise SceneError(f"{src}: {where}, position {j}: must be [x, y] (or [x, y, z]), got "
                             f"{kind_of(p)}")
        out.append(p[:2])
    if out[0] != out[-1]:
        raise SceneError(f"{src}: {where}: the ring is not closed (GeoJSON repeats the first "
                         f"position at the end)")
    return out[:-1]


def _polygons(src: str, where: str, geom: dict) -> list[tuple[str, list]]:
    """The rings of a Polygon, MultiPolygon or GeometryCollection of them, with labels."""
    if geom["type"] == "GeometryCollection":
        members = geom.get("geometries")
        if not isinstance(members, list):
            raise SceneError(f"{src}: {where}: 'geometries' must be a list, got {kind_of(members)}")
        out = []
        for k, g in enumerate(members, 1):
            at = f"{where}, geometry {k}"
            if not isinstance(g, dict) or g.get("type") not in ("Polygon", "MultiPolygon"):
                shown = g.get("type") if isinstance(g, dict) else None
                got = str(shown)[:40] if shown else kind_of(g)
                raise SceneError(f"{src}: {at}: a GeometryCollection of obstacles holds Polygons "
                                 f"and MultiPolygons, got {got}")
            out += _polygons(src, at, g)
        return out
    coords = geom.get("coordinates")
    polys = [coords] if geom["type"] == "Polygon" else coords
    if not isinstance(polys, list) or (geom["type"] == "MultiPolygon" and not polys):
        raise SceneError(f"{src}: {where}: 'coordinates' must be a non-empty list, got "
                         f"{kind_of(polys)}")
    out = []
    for k, rings in enumerate(polys, 1):
        at = where if geom["type"] == "Polygon" else f"{where}, polygon {k}"
        if not isinstance(rings, list) or not rings:
            raise SceneError(f"{src}: {at}: a polygon must be a non-empty list of rings")
        if len(rings) > 1:
            raise SceneError(f"{src}: {at}: has {len(rings) - 1} hole(s); obstacles with holes "
                             f"are not supported (draw the inside as free space around separate "
                             f"obstacles)")
        out.append((at, _ring(src, at, rings[0])))
    return out


def _features(src: str, data: dict) -> tuple[list, str]:
    """The features of any GeoJSON object a scene can be, and how to name feature i."""
    kind = data.get("type")
    if kind == "FeatureCollection":
        features = data.get("features")
        if not isinstance(features, list):
            raise SceneError(f"{src}: GeoJSON 'features' must be a list, got {kind_of(features)}")
        return features, "feature {i}"
    if kind == "Feature":
        return [data], "the feature"
    if kind in _GEOMETRIES:
        return [{"type": "Feature", "properties": None, "geometry": data}], "the geometry"
    raise SceneError(f"{src}: GeoJSON of type {str(kind)[:40]!r}: a scene is a FeatureCollection "
                     f"(obstacle Polygons, start/target Points), a Feature or a Polygon, "
                     f"MultiPolygon or GeometryCollection of obstacles")


def scene_data_from_geojson(data: dict, src: str,
                            given: Mapping[str, Any] | None = None) -> SceneData:
    """The JSON form of a GeoJSON scene (raises SceneError, one line); ``given``: the caller's
    start/target, which replace the file's (which may then be missing)."""
    features, naming = _features(src, data)
    out: dict[str, Any] = {"name": data.get("name", Path(src).stem or "scene")}
    for key in ("description", "radius"):
        if key in data:
            out[key] = data[key]
    obstacles: list = []
    labels: list[str] = []
    links: list = []
    link_labels: list[str] = []
    points: list = []
    for i, f in enumerate(features, 1):
        where = naming.format(i=i)
        if not isinstance(f, dict) or f.get("type") != "Feature":
            raise SceneError(f"{src}: {where}: must be an object with \"type\": \"Feature\"")
        props = f.get("properties") or {}
        geom = f.get("geometry")
        if not isinstance(props, dict):
            raise SceneError(f"{src}: {where}: 'properties' must be an object or null")
        if not isinstance(geom, dict) or not isinstance(geom.get("type"), str):
            raise SceneError(f"{src}: {where}: needs a geometry object with a 'type', got "
                             f"{kind_of(geom)}")
        role = props.get("role", "obstacle")
        kind = geom["type"]
        shown = repr(role[:40]) if isinstance(role, str) else kind_of(role)
        where = f"{where} ({kind[:40]}{'' if role == 'obstacle' else ', role ' + shown})"
        if kind in _GEOMETRIES and role == "obstacle":
            for at, ring in _polygons(src, where, geom):
                obstacles.append(ring)
                labels.append(at)
                points.extend(ring)
            if len(obstacles) > MAX_OBSTACLES:
                raise SceneError(f"{src}: more than {MAX_OBSTACLES} obstacles (the limit)")
        elif kind == "Polygon" and role == "bounds":
            if "bounds" in out:
                raise SceneError(f"{src}: {where}: a second bounds polygon")
            out["bounds"] = _bounds(src, where, _polygons(src, where, geom)[0][1])
        elif kind == "Point" and role in ("start", "target"):
            if role in out:
                raise SceneError(f"{src}: {where}: a second {role} point")
            p = geom.get("coordinates")
            if not isinstance(p, list) or len(p) not in (2, 3):
                raise SceneError(f"{src}: {where}: 'coordinates' must be [x, y], got {kind_of(p)}")
            out[role] = p[:2]
        elif kind == "LineString" and role == "link":
            line = geom.get("coordinates")
            if not isinstance(line, list) or len(line) != 2:
                raise SceneError(f"{src}: {where}: a link is a LineString of 2 positions")
            links.append([p[:2] if isinstance(p, list) else p for p in line])
            link_labels.append(where)
        else:
            expected = {"Point": "a Point needs role 'start' or 'target'",
                        "LineString": "a LineString is a link: role 'link'",
                        "Polygon": "a Polygon is an obstacle (no role, or 'obstacle') or "
                                   "the field (role 'bounds')",
                        "MultiPolygon": "a MultiPolygon is obstacles (no role)",
                        "GeometryCollection": "a GeometryCollection is obstacles (no role)"}
            hint = expected.get(kind, "use Polygon, MultiPolygon, Point, LineString")
            raise SceneError(f"{src}: {where}: not part of a scene ({hint})")
    return finish(src, out, "geojson", points, obstacles, labels, links, link_labels, given,
                  _HINTS)


def _bounds(src: str, where: str, ring: list) -> Any:
    try:
        poly = shapely.Polygon([(float(x), float(y)) for x, y in ring])
    except (TypeError, ValueError):
        raise SceneError(f"{src}: {where}: positions must be numbers") from None
    rect = box(*poly.bounds)
    if not (poly.is_valid and poly.area > 0 and poly.equals(rect)):
        raise SceneError(f"{src}: {where}: the bounds must be an axis-aligned rectangle")
    return list(poly.bounds)


def _feature(geom: Any, **props: Any) -> dict[str, Any]:
    return {"type": "Feature", "properties": props, "geometry": mapping(geom)}


def geojson_from_scene(scene: Any) -> dict[str, Any]:
    """A scene as a GeoJSON FeatureCollection (exact coordinates; reads back equal)."""
    features = [_feature(box(*scene.bounds, ccw=True), role="bounds")]
    features += [_feature(o, role="obstacle") for o in scene.obstacles]
    features += [_feature(shapely.Point(scene.start), role="start"),
                 _feature(shapely.Point(scene.target), role="target")]
    if scene.links is not None:
        features += [_feature(shapely.LineString(link), role="link") for link in scene.links]
    out: dict[str, Any] = {"type": "FeatureCollection", "name": scene.name}
    if scene.description:
        out["description"] = scene.description
    if scene.radius:
        out["radius"] = scene.radius
    out["features"] = features
    return out
