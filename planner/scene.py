"""Scenes: the static world of a planning problem, loaded from JSON and validated.

A scene is immutable. Every validation failure raises :class:`SceneError` with one line that
names the file, the field, obstacle or vertex, and the problem, so the CLI can print it as is.
Obstacle and vertex numbers in messages are 1-based, as a user counts them in the file.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import shapely
from shapely.geometry import LineString, Point, Polygon, box
from shapely.geometry.polygon import orient
from shapely.validation import explain_validity

from planner.geometry import CLEAR_OF, ENDS_ONLY, tolerance

XY = tuple[float, float]
Link = tuple[XY, XY]

_SCENE_DIR = Path(__file__).resolve().parent.parent / "scenes"


class SceneError(ValueError):
    """An invalid scene or an invalid start/target: the message is one line for the user."""


@dataclass(frozen=True)
class Scene:
    """A bounded field with polygon obstacles, a start and a target.

    ``obstacles`` are counter-clockwise shapely polygons; ``links`` holds explicit free link
    lines from the file (``None`` means they are built automatically).
    """

    name: str
    description: str
    bounds: tuple[float, float, float, float]
    obstacles: tuple[Polygon, ...]
    start: XY
    target: XY
    links: tuple[Link, ...] | None = None
    source: str = "<memory>"

    @property
    def field(self) -> Polygon:
        """The field's rectangle."""
        return box(*self.bounds)

    def with_endpoints(self, start: Sequence[float], target: Sequence[float]) -> Scene:
        """A copy with another start and target, validated like the file's."""
        s = _check_point(self.source, "start", start, self.bounds, self.obstacles)
        t = _check_point(self.source, "target", target, self.bounds, self.obstacles)
        return replace(self, start=s, target=t)

    def to_dict(self) -> dict[str, Any]:
        """The scene in the JSON file format (obstacles in counter-clockwise order)."""
        data: dict[str, Any] = {
            "name": self.name,
            "description": self.description,
            "bounds": list(self.bounds),
            "obstacles": [[list(p) for p in o.exterior.coords[:-1]] for o in self.obstacles],
            "start": list(self.start),
            "target": list(self.target),
        }
        if self.links is not None:
            data["links"] = [[list(a), list(b)] for a, b in self.links]
        return data


def list_scenes() -> list[Path]:
    """The shipped scene files, sorted by name (from a checkout or an installed package)."""
    return sorted(_scene_dir().glob("*.json"))


def scene_path(name: str) -> Path:
    """Resolve a scene given as a file path or as the name of a shipped scene (``paper``)."""
    p = Path(name)
    if p.suffix == ".json" and p.exists():
        return p
    shipped = _scene_dir() / f"{p.stem if p.suffix == '.json' else name}.json"
    if shipped.exists():
        return shipped
    if p.exists():
        return p
    names = ", ".join(q.stem for q in list_scenes())
    raise SceneError(f"{name}: no such scene file or shipped scene (shipped: {names})")


def load_scene(name_or_path: str | Path) -> Scene:
    """Load and validate a scene from a file path or a shipped scene's name."""
    path = scene_path(str(name_or_path))
    src = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(f"{src}: cannot read file: {exc}") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise SceneError(f"{src}: invalid JSON at line {exc.lineno} column {exc.colno}: {exc.msg}")\
            from None
    return scene_from_dict(data, source=src)


def scene_from_dict(data: Any, source: str = "<memory>") -> Scene:
    """Validate a decoded JSON scene and build a :class:`Scene`."""
    if not isinstance(data, dict):
        raise SceneError(f"{source}: the scene must be a JSON object, got {_kind(data)}")
    unknown = sorted(set(data) - {"name", "description", "bounds", "obstacles", "start",
                                  "target", "links"})
    if unknown:
        raise SceneError(f"{source}: unknown field(s) {', '.join(map(repr, unknown))}")
    for key in ("name", "bounds", "obstacles", "start", "target"):
        if key not in data:
            raise SceneError(f"{source}: missing field '{key}'")
    name = data["name"]
    if not isinstance(name, str) or not name.strip():
        raise SceneError(f"{source}: field 'name' must be a non-empty string")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise SceneError(f"{source}: field 'description' must be a string")

    bounds = tuple(_numbers(source, "bounds", data["bounds"], 4))
    xmin, ymin, xmax, ymax = bounds
    if not (xmin < xmax and ymin < ymax):
        raise SceneError(f"{source}: field 'bounds' must be [xmin, ymin, xmax, ymax] with "
                         f"xmin < xmax and ymin < ymax, got {list(bounds)}")

    raw = data["obstacles"]
    if not isinstance(raw, list):
        raise SceneError(f"{source}: field 'obstacles' must be a list of polygons, "
                         f"got {_kind(raw)}")
    obstacles = tuple(_obstacle(source, i, o, bounds) for i, o in enumerate(raw, 1))
    _check_disjoint(source, obstacles, bounds)

    start = _check_point(source, "start", data["start"], bounds, obstacles)
    target = _check_point(source, "target", data["target"], bounds, obstacles)

    links = None
    if "links" in data:
        links = _links(source, data["links"], bounds, obstacles)
    scene = Scene(name=name, description=description, bounds=bounds, obstacles=obstacles,
                  start=start, target=target, links=links, source=source)
    if links is not None:
        # Local import: the cell decomposition lives with the free-space model.
        from planner.freespace import check_convex_cells

        check_convex_cells(scene)
    return scene


def _kind(value: Any) -> str:
    return {dict: "an object", list: "a list", str: "a string", bool: "a boolean",
            type(None): "null"}.get(type(value), f"a {type(value).__name__}")


def _numbers(source: str, what: str, value: Any, count: int) -> list[float]:
    if not isinstance(value, list) or len(value) != count:
        raise SceneError(f"{source}: {what} must be a list of {count} numbers, got "
                         f"{json.dumps(value) if _short(value) else _kind(value)}")
    out = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise SceneError(f"{source}: {what} must hold numbers, got {json.dumps(v)}")
        if not math.isfinite(v):
            raise SceneError(f"{source}: {what} holds a non-finite number ({v})")
        out.append(float(v))
    return out


def _short(value: Any) -> bool:
    try:
        return len(json.dumps(value)) < 60
    except (TypeError, ValueError):
        return False


def _obstacle(source: str, i: int, raw: Any, bounds: tuple[float, ...]) -> Polygon:
    where = f"obstacle {i}"
    if not isinstance(raw, list):
        raise SceneError(f"{source}: {where} must be a list of [x, y] vertices, got {_kind(raw)}")
    if len(raw) < 3:
        raise SceneError(f"{source}: {where} has {len(raw)} vertices, a polygon needs at least 3")
    pts = [tuple(_numbers(source, f"{where}, vertex {j}", v, 2)) for j, v in enumerate(raw, 1)]
    seen: dict[tuple[float, float], int] = {}
    for j, p in enumerate(pts, 1):
        if p in seen:
            first = seen[p]
            hint = " (do not repeat the first vertex at the end)" if j == len(pts) and first == 1 \
                else ""
            raise SceneError(f"{source}: {where}, vertex {j} {_fmt(p)} repeats vertex {first}"
                             f"{hint}")
        seen[p] = j
    poly = Polygon(pts)
    crossing = _self_intersection(pts, adjacent=False)
    if crossing:
        raise SceneError(f"{source}: {where} is not a simple polygon: {crossing}")
    if poly.area <= 1e-12 * (bounds[2] - bounds[0]) * (bounds[3] - bounds[1]):
        raise SceneError(f"{source}: {where} has zero area (its vertices are collinear)")
    if not poly.is_valid:
        raise SceneError(f"{source}: {where} is not a simple polygon: "
                         f"{_self_intersection(pts, adjacent=True) or explain_validity(poly)}")
    field = box(*bounds)
    if not field.covers(poly):
        for j, p in enumerate(pts, 1):
            if not field.covers(Point(p)):
                raise SceneError(f"{source}: {where}, vertex {j} {_fmt(p)} lies outside the "
                                 f"bounds {list(bounds)}")
    return orient(poly, sign=1.0)


def _self_intersection(pts: list[tuple[float, float]], adjacent: bool) -> str:
    """Name the first pair of edges that cross (or, with ``adjacent``, that fold back)."""
    n = len(pts)
    edges = [LineString([pts[k], pts[(k + 1) % n]]) for k in range(n)]

    def name(k: int) -> str:
        return f"{k + 1}-{(k + 1) % n + 1}"

    for a in range(n):
        for b in range(a + 1, n):
            neighbours = b == a + 1 or (a == 0 and b == n - 1)
            if neighbours and adjacent:
                if edges[a].intersection(edges[b]).geom_type != "Point":
                    return f"edges {name(a)} and {name(b)} overlap"
            elif not neighbours and edges[a].intersects(edges[b]):
                return f"edge {name(a)} crosses edge {name(b)}"
    return ""


def _check_disjoint(source: str, obstacles: tuple[Polygon, ...], bounds: tuple[float, ...]) -> None:
    if len(obstacles) < 2:
        return
    tree = shapely.STRtree(obstacles)
    left, right = tree.query(obstacles, predicate="intersects")
    for a, b in zip(left.tolist(), right.tolist()):
        if a >= b:
            continue
        pa, pb = obstacles[a], obstacles[b]
        if pa.relate_pattern(pb, "T********"):
            raise SceneError(f"{source}: obstacles {a + 1} and {b + 1} overlap")
        touch = pa.intersection(pb)
        parts = getattr(touch, "geoms", [touch])
        if any(g.geom_type == "Point" for g in parts):
            pt = next(g for g in parts if g.geom_type == "Point")
            raise SceneError(f"{source}: obstacles {a + 1} and {b + 1} touch at the single point "
                             f"{_fmt((pt.x, pt.y))}, a zero-width gap: separate them or let "
                             f"them share an edge")


def _check_point(source: str, what: str, value: Any, bounds: tuple[float, ...],
                 obstacles: Sequence[Polygon]) -> XY:
    if hasattr(value, "tolist"):
        value = value.tolist()
    if isinstance(value, tuple):
        value = list(value)
    x, y = _numbers(source, what, value, 2)
    xmin, ymin, xmax, ymax = bounds
    if not (xmin <= x <= xmax and ymin <= y <= ymax):
        raise SceneError(f"{source}: {what} {_fmt((x, y))} lies outside the bounds "
                         f"{list(bounds)}")
    pt = Point(x, y)
    tol = tolerance(bounds)
    for i, o in enumerate(obstacles, 1):
        if o.exterior.distance(pt) <= tol:
            # Within rounding of a vertex: snap onto it, so that paths leaving along the
            # obstacle's edges are exactly on them rather than 1e-12 inside.
            for vx, vy in o.exterior.coords[:-1]:
                if math.dist((vx, vy), (x, y)) <= tol:
                    return (float(vx), float(vy))
        elif o.contains(pt):
            raise SceneError(f"{source}: {what} {_fmt((x, y))} lies inside obstacle {i}")
    return (x, y)


def _links(source: str, raw: Any, bounds: tuple[float, ...],
           obstacles: tuple[Polygon, ...]) -> tuple[Link, ...]:
    if not isinstance(raw, list):
        raise SceneError(f"{source}: field 'links' must be a list of [[x, y], [x, y]], "
                         f"got {_kind(raw)}")
    field = box(*bounds)
    tol = tolerance(bounds)
    out: list[Link] = []
    segs: list[LineString] = []
    for k, item in enumerate(raw, 1):
        where = f"link {k}"
        if not isinstance(item, list) or len(item) != 2:
            raise SceneError(f"{source}: {where} must be [[x, y], [x, y]]")
        a = tuple(_numbers(source, f"{where}, end A", item[0], 2))
        b = tuple(_numbers(source, f"{where}, end B", item[1], 2))
        if math.dist(a, b) <= tol:
            raise SceneError(f"{source}: {where} has zero length")
        for end, p in (("A", a), ("B", b)):
            q = Point(p)
            if not field.covers(q):
                raise SceneError(f"{source}: {where}, end {end} {_fmt(p)} lies outside the bounds")
            on_wall = field.exterior.distance(q) <= tol
            on_obstacle = any(o.exterior.distance(q) <= tol for o in obstacles)
            if not (on_wall or on_obstacle):
                raise SceneError(f"{source}: {where}, end {end} {_fmt(p)} is neither on an "
                                 f"obstacle nor on a wall")
        seg = LineString([a, b])
        for i, o in enumerate(obstacles, 1):
            if not seg.relate_pattern(o, CLEAR_OF):
                raise SceneError(f"{source}: {where} {_fmt(a)}-{_fmt(b)} crosses obstacle {i}")
        if not seg.relate_pattern(field, "T********"):
            raise SceneError(f"{source}: {where} runs along a wall")
        for j, other in enumerate(segs, 1):
            if not seg.relate_pattern(other, ENDS_ONLY):
                raise SceneError(f"{source}: {where} crosses link {j}")
        segs.append(seg)
        out.append((a, b))  # type: ignore[arg-type]
    return tuple(out)


def _fmt(p: Sequence[float]) -> str:
    return "(" + ", ".join(f"{v:g}" for v in p) + ")"


def _scene_dir() -> Path:
    if _SCENE_DIR.is_dir():
        return _SCENE_DIR
    try:  # installed as a package: scenes ship as the antlink_scenes package data
        from importlib.resources import files

        return Path(str(files("antlink_scenes")))
    except ModuleNotFoundError:  # pragma: no cover - broken install
        return _SCENE_DIR
