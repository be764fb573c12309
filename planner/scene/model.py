"""Scenes: the static world of a planning problem, loaded from JSON and validated.

A scene is immutable. Every validation failure raises :class:`SceneError` with one line that
names the file, the field, obstacle or vertex, and the problem, so the CLI can print it as is.
Obstacle and vertex numbers in messages are 1-based, as a user counts them in the file.

The loader scales: every check is linear or uses an STRtree (no pair loops over vertices or
obstacles), and the sizes it accepts are bounded by the ``MAX_*`` limits
(:mod:`planner.scene.errors`), so a file cannot make it run for minutes or exhaust memory.
Coordinates are accepted in the range of ``docs/scene-format.md``; sizes (areas, widths) are
measured in the field's normalised frame (lower-left corner at 0, longest side 1), so nothing
overflows inside that range.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from shapely.geometry import Polygon, box

from planner.geometry import CLEAR_OF, ENDS_ONLY, tolerance
from planner.jsonfile import quote
from planner.scene.checks import (
    NUMBER,
    XY,
    check_bounds,
    check_numbers,
    check_point,
    check_radius,
    check_text,
    kind_of,
)
from planner.scene.errors import (
    MAX_COORD,
    MAX_DESCRIPTION,
    MAX_LINKS,
    MAX_NAME,
    MAX_OBSTACLES,
    MAX_TOTAL_VERTICES,
    MAX_VERTICES,
    SceneError,
    fmt_list,
    fmt_point,
)

Link = tuple[XY, XY]

_SCENE_DIR = Path(__file__).resolve().parent.parent / "scenes"

_KEYS = {"name", "description", "bounds", "obstacles", "start", "target", "links", "radius"}
_IGNORED = {"results"}  # the viewer's export stores its run here; the loader ignores it


@dataclass(frozen=True)
class Scene:
    """A bounded field with polygon obstacles, a start and a target.

    ``obstacles`` are counter-clockwise shapely polygons; ``links`` holds explicit free link
    lines from the file (``None`` means they are built automatically). ``radius`` is the
    robot's radius R: the planners work on :func:`planner.scene.cspace.configuration_scene` (the
    obstacles inflated by R, the walls moved in by R), so every path keeps R clearance.
    """

    name: str
    description: str
    bounds: tuple[float, float, float, float]
    obstacles: tuple[Polygon, ...]
    start: XY
    target: XY
    links: tuple[Link, ...] | None = None
    source: str = "<memory>"
    radius: float = 0.0

    @property
    def field(self) -> Polygon:
        """The field's rectangle."""
        return box(*self.bounds)

    @property
    def inflated_from(self) -> Scene | None:
        """For a configuration scene (:func:`planner.scene.cspace.configuration_scene`), the user's
        scene it was built from, so that its S/T checks can speak of the robot radius; else
        None. Kept outside the dataclass fields: a copy made with ``replace`` (a new S/T, the
        normalised frame) is no longer that configuration scene and forgets it."""
        return self.__dict__.get("_inflated_from")

    def with_endpoints(self, start: Sequence[float], target: Sequence[float]) -> Scene:
        """A copy with another start and target, validated like the file's (including the
        robot radius's clearance from obstacles and walls)."""
        real = self.inflated_from
        if real is not None:  # one-line messages about R and the real obstacle first
            real.with_endpoints(start, target)
        s = check_point(self.source, "start", start, self.bounds, self.obstacles)
        t = check_point(self.source, "target", target, self.bounds, self.obstacles)
        out = replace(self, start=s, target=t)
        if self.radius:
            from planner.scene.cspace import check_clearance

            check_clearance(self, "start", s)
            check_clearance(self, "target", t)
        return out

    def with_radius(self, radius: float) -> Scene:
        """A copy with another robot radius, validated like the file's ``radius``: finite,
        >= 0, smaller than half the field's shorter side, and S and T at least ``radius``
        from every obstacle and wall."""
        r = check_radius(self.source, radius, self.bounds)
        out = replace(self, radius=r)
        if r:
            from planner.scene.cspace import check_clearance

            check_clearance(out, "start", self.start)
            check_clearance(out, "target", self.target)
        return out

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
        if self.radius:  # absent means 0: scenes without a robot radius keep their files
            data["radius"] = self.radius
        return data


SCENE_SUFFIXES = (".json", ".geojson", ".wkt", ".yaml")
"""Suffixes of shipped scene files (a ROS map is its ``.yaml``; the image lies beside it)."""


def list_scenes() -> list[Path]:
    """The shipped scene files, sorted by name (from a checkout or an installed package)."""
    d = _scene_dir()
    return sorted((p for p in d.iterdir() if p.suffix in SCENE_SUFFIXES and p.is_file()),
                  key=lambda p: (p.stem, p.suffix))


def scene_path(name: str) -> Path:
    """Resolve a scene given as a file path or as the name of a shipped scene (``paper``)."""
    p = Path(name)
    try:
        if p.suffix in SCENE_SUFFIXES and p.exists():
            return p
        if "/" not in name and "\\" not in name:
            named = p.suffix in SCENE_SUFFIXES  # "paper.json": that file of the shipped ones
            for suffix in (p.suffix,) if named else SCENE_SUFFIXES:
                shipped = _scene_dir() / f"{p.stem if named else name}{suffix}"
                if shipped.exists():
                    return shipped
        if p.exists() or p.is_symlink():
            return p
    except (OSError, ValueError) as exc:  # a name too long, a NUL byte
        raise SceneError(f"{quote(name, 60)}: not a usable file name "
                         f"({getattr(exc, 'strerror', None) or exc})") from None
    names = ", ".join(q.stem for q in list_scenes())
    raise SceneError(f"{quote(name, 60) if _odd(name) else name}: no such scene file or "
                     f"shipped scene (shipped: {names})")


def _odd(text: str) -> bool:
    return len(text) > 60 or not text.isprintable()


def load_scene(name_or_path: str | Path, *, radius: float | None = None,
               start: Sequence[float] | None = None, target: Sequence[float] | None = None,
               unknown: str | None = None, max_cells: int | None = None) -> Scene:
    """Load and validate a scene from a file path or a shipped scene's name (``"-"``: from
    standard input: JSON, GeoJSON or WKT, by content).

    The file is read with the limits of :mod:`planner.jsonfile` (regular files only, at most
    ``MAX_FILE_BYTES``, UTF-8, nesting at most ``MAX_DEPTH``, no duplicate keys). ``radius``,
    ``start`` and ``target`` override the file's (``antlink solve --radius/--start/--target``)
    before anything is checked, in every format: a file's S too close for its radius can still
    be moved, and a file without S and T (plain GeoJSON or WKT polygons, a SLAM map) is a
    scene once they are given. GeoJSON, WKT and ROS map_server maps (``.yaml``) are read too
    (:mod:`planner.formats`); ``unknown`` (``"occupied"``/``"free"``) is what a map's unknown
    cells are, and ``max_cells`` (default ``planner.formats.rosmap.MAX_CELLS``) the largest
    map image read.
    """
    from planner.formats import STDIN, read_scene_data, read_stdin, relabel

    if str(name_or_path) == "-":
        found = read_stdin(unknown=unknown, start=start, target=target)
        source = STDIN
    else:
        path = scene_path(str(name_or_path))
        found = read_scene_data(path, unknown=unknown, start=start, target=target,
                                radius=radius, max_cells=max_cells)
        source = str(path)
    try:
        return scene_from_dict(found.data, source=source, radius=radius, start=start,
                               target=target)
    except SceneError as exc:
        raise SceneError(relabel(str(exc), found)) from None


def scene_from_dict(data: Any, source: str = "<memory>", *, radius: float | None = None,
                    start: Sequence[float] | None = None,
                    target: Sequence[float] | None = None) -> Scene:
    """Validate a decoded JSON scene and build a :class:`Scene` (``radius``, ``start`` and
    ``target`` replace the data's when given)."""
    if not isinstance(data, dict):
        raise SceneError(f"{source}: the scene must be a JSON object, got {kind_of(data)}")
    overrides: dict[str, Any] = {k: list(v) for k, v in (("start", start), ("target", target))
                                 if v is not None}
    if radius is not None:
        overrides["radius"] = radius
    if overrides:
        data = {**data, **overrides}
    unknown = sorted(str(k) for k in set(data) - _KEYS - _IGNORED)
    if unknown:
        shown = ", ".join(quote(k) for k in unknown[:5]) + (", ..." if len(unknown) > 5 else "")
        raise SceneError(f"{source}: unknown field(s) {shown}")
    for key in ("name", "bounds", "obstacles", "start", "target"):
        if key not in data:
            raise SceneError(f"{source}: missing field '{key}'")
    name = check_text(source, "name", data["name"], MAX_NAME, multiline=False)
    if not name.strip():
        raise SceneError(f"{source}: field 'name' must be a non-empty string")
    description = check_text(source, "description", data.get("description", ""), MAX_DESCRIPTION,
                             multiline=True)

    bounds = check_bounds(source, data["bounds"])

    raw = data["obstacles"]
    if not isinstance(raw, list):
        raise SceneError(f"{source}: field 'obstacles' must be a list of polygons, "
                         f"got {kind_of(raw)}")
    if len(raw) > MAX_OBSTACLES:
        raise SceneError(f"{source}: {len(raw)} obstacles, more than the limit of "
                         f"{MAX_OBSTACLES}")
    total = sum(len(o) if isinstance(o, list) else 0 for o in raw)
    if total > MAX_TOTAL_VERTICES:
        raise SceneError(f"{source}: {total} obstacle vertices in all, more than the limit of "
                         f"{MAX_TOTAL_VERTICES}")
    frame = _Frame(bounds)
    obstacles = _obstacles(source, raw, frame)
    _check_disjoint(source, obstacles)

    start = check_point(source, "start", data["start"], bounds, obstacles)
    target = check_point(source, "target", data["target"], bounds, obstacles)

    links = None
    if "links" in data:
        links = _links(source, data["links"], bounds, obstacles)
    # Whether explicit links cut the free space into convex cells is checked where the cells
    # are built (planner.freespace.build.build_free_space raises the same one-line SceneError), so
    # the loader does not depend on the free-space model.
    scene = Scene(name=name, description=description, bounds=bounds, obstacles=obstacles,
                  start=start, target=target, links=links, source=source)
    if "radius" in data:
        scene = scene.with_radius(data["radius"])
    return scene


def check_obstacles(source: str, bounds: tuple[float, float, float, float],
                    rings: list[list[list[float]]]) -> tuple[Polygon, ...]:
    """Validate obstacle vertex lists inside ``bounds`` exactly as the loader does (simple,
    non-degenerate, inside the field, pairwise disjoint or sharing edges) and return them as
    counter-clockwise polygons; for geometry made by the program (inflated obstacles, maps)."""
    frame = _Frame(check_bounds(source, list(bounds)))
    obstacles = _obstacles(source, rings, frame)
    _check_disjoint(source, obstacles)
    return obstacles


class _Frame:
    """The field's normalised frame: (p - lower-left corner) / longest side."""

    def __init__(self, bounds: tuple[float, float, float, float]) -> None:
        self.bounds = bounds
        self.origin = np.array(bounds[:2])
        self.size = max(bounds[2] - bounds[0], bounds[3] - bounds[1])
        self.tol = tolerance(bounds)
        self.tol_n = self.tol / self.size

    def norm(self, pts: np.ndarray) -> np.ndarray:
        return (pts - self.origin) / self.size


def _vertex_list(source: str, where: str, raw: Any) -> list:
    """The obstacle's vertex list after the structural checks (count, types)."""
    if not isinstance(raw, list):
        raise SceneError(f"{source}: {where} must be a list of [x, y] vertices, got {kind_of(raw)}")
    if len(raw) < 3:
        raise SceneError(f"{source}: {where} has {len(raw)} vertices, a polygon needs at least 3")
    if len(raw) > MAX_VERTICES:
        raise SceneError(f"{source}: {where} has {len(raw)} vertices, more than the limit of "
                         f"{MAX_VERTICES}")
    if not all(type(v) is list and len(v) == 2 and type(v[0]) in NUMBER
               and type(v[1]) in NUMBER for v in raw):
        for j, v in enumerate(raw, 1):  # slow path: name the bad vertex
            check_numbers(source, f"{where}, vertex {j}", v, 2)
    return raw


def _obstacles(source: str, raw: list, frame: _Frame) -> tuple[Polygon, ...]:
    """Validate every obstacle, rule by rule over all of them at once (numpy and shapely's
    vectorised functions), and report the first obstacle that breaks the first rule broken."""
    if not raw:
        return ()
    rings = [_vertex_list(source, f"obstacle {i}", o) for i, o in enumerate(raw, 1)]
    counts = np.array([len(r) for r in rings])
    offsets = np.concatenate([[0], np.cumsum(counts)[:-1]])
    owner = np.repeat(np.arange(len(rings)), counts)
    pts = np.array([v for r in rings for v in r], dtype=float)

    def where(j: int) -> str:
        i = int(owner[j])
        return f"obstacle {i + 1}, vertex {j - offsets[i] + 1}"

    bad = ~(np.isfinite(pts).all(axis=1) & (np.abs(pts) <= MAX_COORD).all(axis=1))
    if bad.any():
        j = int(np.argmax(bad))
        i = int(owner[j])
        check_numbers(source, where(j), raw[i][j - offsets[i]], 2)
    xmin, ymin, xmax, ymax = frame.bounds
    outside = ((pts[:, 0] < xmin) | (pts[:, 0] > xmax) | (pts[:, 1] < ymin)
               | (pts[:, 1] > ymax))
    if outside.any():
        j = int(np.argmax(outside))
        raise SceneError(f"{source}: {where(j)} {fmt_point(pts[j])} lies outside the bounds "
                         f"{fmt_list(frame.bounds)}")
    _check_repeats(source, pts, owner)

    norm_rings = shapely.linearrings(frame.norm(pts), indices=owner)
    hull = shapely.convex_hull(norm_rings)
    flat = 2.0 * shapely.area(hull) <= frame.tol_n * shapely.length(hull)
    if flat.any():
        raise SceneError(f"{source}: obstacle {int(np.argmax(flat)) + 1} has zero area "
                         f"(its vertices are collinear, within the scene's tolerance "
                         f"{frame.tol:g})")
    polys = shapely.polygons(shapely.linearrings(pts, indices=owner))
    valid = shapely.is_valid(polys)
    if not valid.all():
        i = int(np.argmin(valid))
        ring = pts[offsets[i]:offsets[i] + counts[i]]
        raise SceneError(f"{source}: obstacle {i + 1} is not a simple polygon: "
                         f"{_explain(shapely.is_valid_reason(polys[i]), ring, frame)}")
    norm_polys = shapely.polygons(norm_rings)
    # mean width 2 A / P below the tolerance: a sliver the geometry would treat as a line
    sliver = 2.0 * shapely.area(norm_polys) < frame.tol_n * shapely.length(norm_polys)
    if sliver.any():
        raise SceneError(f"{source}: obstacle {int(np.argmax(sliver)) + 1} has zero area (a "
                         f"sliver thinner than the scene's tolerance {frame.tol:g})")
    # Counter-clockwise, keeping the first vertex first (as shapely's orient does).
    order = np.arange(len(pts))
    for i in np.flatnonzero(~shapely.is_ccw(norm_rings)).tolist():
        a, n = int(offsets[i]), int(counts[i])
        order[a + 1:a + n] = order[a + 1:a + n][::-1]
    return tuple(shapely.polygons(shapely.linearrings(pts[order], indices=owner)).tolist())


def _check_repeats(source: str, pts: np.ndarray, owner: np.ndarray) -> None:
    """No vertex may appear twice in one obstacle (exact repeats; -0.0 equals 0.0)."""
    order = np.lexsort((pts[:, 1], pts[:, 0], owner))
    same = ((owner[order][1:] == owner[order][:-1])
            & (pts[order][1:] == pts[order][:-1]).all(axis=1))
    if not same.any():
        return
    i = int(owner[order][1:][same].min())
    seen: dict[tuple[float, float], int] = {}
    ring = pts[owner == i]
    for j, p in enumerate(map(tuple, ring.tolist()), 1):
        first = seen.setdefault(p, j)
        if first != j:
            hint = " (do not repeat the first vertex at the end)" \
                if j == len(ring) and first == 1 else ""
            raise SceneError(f"{source}: obstacle {i + 1}, vertex {j} {fmt_point(p)} repeats "
                             f"vertex {first}{hint}")


_AT = re.compile(r"\[\s*([-+0-9.eE]+|nan|inf)\s+([-+0-9.eE]+|nan|inf)\s*\]")


def _explain(reason: str, pts: np.ndarray, frame: _Frame) -> str:
    """Turn GEOS's ``Self-intersection[x y]`` into the edges (and vertex) that meet there."""
    m = _AT.search(reason)
    if m is None:
        return reason
    at = np.array([float(m.group(1)), float(m.group(2))])
    n = len(pts)
    a, b = frame.norm(pts), frame.norm(np.roll(pts, -1, axis=0))
    q = frame.norm(at)
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", q - a, ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
    dist = np.hypot(*(a + t[:, None] * ab - q).T)
    near = [int(k) for k in np.argsort(dist, kind="stable") if dist[k] <= 10 * frame.tol_n]

    def edge(k: int) -> str:
        return f"{k + 1}-{(k + 1) % n + 1}"

    vdist = np.hypot(*(a - q).T)
    vertex = int(np.argmin(vdist))
    if vdist[vertex] <= 10 * frame.tol_n:
        # a vertex on the ring elsewhere: name it and an edge not incident to it
        incident = {vertex, (vertex - 1) % n}
        others = [k for k in near if k not in incident]
        if others:
            return f"vertex {vertex + 1} {fmt_point(pts[vertex])} touches edge {edge(others[0])}"
        return (f"edges {edge((vertex - 1) % n)} and {edge(vertex)} overlap "
                f"(the boundary folds back at vertex {vertex + 1})")
    for x in near:
        for y in near:
            if x < y and (y - x) % n not in (1, n - 1):
                return f"edge {edge(x)} crosses edge {edge(y)} at {fmt_point(at)}"
    if len(near) >= 2:
        x, y = sorted(near[:2])
        return f"edges {edge(x)} and {edge(y)} overlap near {fmt_point(at)}"
    return reason  # pragma: no cover - GEOS names a point on two edges


_BATCH = 32
"""Query geometries per STRtree query. One query of all 10 000 obstacles of a file that repeats
one square returns 10**8 pairs (1.6 GB of indices); batch by batch, in file order, the first
problem stops the scan after a few thousand."""
_CHUNK = 1024
"""Candidate pairs per vectorised predicate call, for the same reason."""


def _pair_chunks(tree: shapely.STRtree, queries: np.ndarray, lower: bool = False
                 ) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Yield (left, right) index arrays of intersecting pairs in (left, right) order, a chunk
    at a time: ``right > left``, or ``right < left`` with ``lower``."""
    for start in range(0, len(queries), _BATCH):
        left, right = tree.query(queries[start:start + _BATCH], predicate="intersects")
        left = left + start
        keep = right < left if lower else right > left
        left, right = left[keep], right[keep]
        order = np.lexsort((right, left))
        left, right = left[order], right[order]
        for c in range(0, len(left), _CHUNK):
            yield left[c:c + _CHUNK], right[c:c + _CHUNK]


def _check_disjoint(source: str, obstacles: tuple[Polygon, ...]) -> None:
    if len(obstacles) < 2:
        return
    geoms = np.array(obstacles, dtype=object)
    for left, right in _pair_chunks(shapely.STRtree(geoms), geoms):
        overlap = shapely.relate_pattern(geoms[left], geoms[right], "T********")
        for a, b, over in zip(left.tolist(), right.tolist(), overlap.tolist()):
            if over:
                raise SceneError(f"{source}: obstacles {a + 1} and {b + 1} overlap")
            touch = obstacles[a].intersection(obstacles[b])
            points = [g for g in shapely.get_parts(touch) if g.geom_type == "Point"]
            if points:
                pt = points[0]
                raise SceneError(f"{source}: obstacles {a + 1} and {b + 1} touch at the single "
                                 f"point {fmt_point((pt.x, pt.y))}, a zero-width gap: separate "
                                 f"them or let them share an edge")


def _links(source: str, raw: Any, bounds: tuple[float, ...],
           obstacles: tuple[Polygon, ...]) -> tuple[Link, ...]:
    if not isinstance(raw, list):
        raise SceneError(f"{source}: field 'links' must be a list of [[x, y], [x, y]], "
                         f"got {kind_of(raw)}")
    if len(raw) > MAX_LINKS:
        raise SceneError(f"{source}: {len(raw)} links, more than the limit of {MAX_LINKS}")
    field = box(*bounds)
    tol = tolerance(bounds)
    out: list[Link] = []
    for k, item in enumerate(raw, 1):
        where = f"link {k}"
        if not isinstance(item, list) or len(item) != 2:
            raise SceneError(f"{source}: {where} must be [[x, y], [x, y]]")
        a = tuple(check_numbers(source, f"{where}, end A", item[0], 2))
        b = tuple(check_numbers(source, f"{where}, end B", item[1], 2))
        if math.dist(a, b) <= tol:
            raise SceneError(f"{source}: {where} has zero length")
        out.append((a, b))  # type: ignore[arg-type]
    if not out:
        return ()
    ends = np.array(out, dtype=float)  # (L, 2, 2)
    flat = ends.reshape(-1, 2)
    xmin, ymin, xmax, ymax = bounds
    outside = ((flat[:, 0] < xmin) | (flat[:, 0] > xmax) | (flat[:, 1] < ymin)
               | (flat[:, 1] > ymax))
    points = shapely.points(flat)
    on_wall = shapely.distance(field.exterior, points) <= tol
    on_obstacle = np.zeros(len(flat), dtype=bool)
    if obstacles:
        tree = shapely.STRtree(np.array([o.exterior for o in obstacles], dtype=object))
        hit, _ = tree.query(points, predicate="dwithin", distance=tol)
        on_obstacle[hit] = True
    bad_end = outside | ~(on_wall | on_obstacle)
    segs = shapely.linestrings(ends)
    along_wall = ~shapely.relate_pattern(segs, field, "T********")
    obst = np.array(obstacles, dtype=object)
    obst_tree = shapely.STRtree(obst) if obstacles else None
    link_tree = shapely.STRtree(segs)
    # Report the first problem in file order, as a sequential check would, a batch of links at
    # a time (a file of identical links stops at link 2, not after 10**8 pairs).
    for start in range(0, len(out), _BATCH):
        crosses = _first_bad(obst_tree, obst, segs, ends, start, CLEAR_OF)
        crossing = _first_bad(link_tree, segs, segs, ends, start, ENDS_ONLY, lower=True)
        for k in range(start, min(len(out), start + _BATCH)):
            for e in (0, 1):
                j = 2 * k + e
                if bad_end[j]:
                    p = flat[j]
                    end = "AB"[e]
                    if outside[j]:
                        raise SceneError(f"{source}: link {k + 1}, end {end} {fmt_point(p)} lies "
                                         f"outside the bounds")
                    raise SceneError(f"{source}: link {k + 1}, end {end} {fmt_point(p)} is neither "
                                     f"on an obstacle nor on a wall")
            if k in crosses:
                a, b = out[k]
                raise SceneError(f"{source}: link {k + 1} {fmt_point(a)}-{fmt_point(b)} crosses "
                                 f"obstacle {crosses[k] + 1}")
            if along_wall[k]:
                raise SceneError(f"{source}: link {k + 1} runs along a wall")
            if k in crossing:
                raise SceneError(f"{source}: link {k + 1} crosses link {crossing[k] + 1}")
    return tuple(out)


def _first_bad(tree: shapely.STRtree | None, others: np.ndarray, segs: np.ndarray,
               ends: np.ndarray, start: int, pattern: str, lower: bool = False
               ) -> dict[int, int]:
    """For each link of the batch at ``start``, the first of ``others`` (by index) it meets
    without matching the DE-9IM ``pattern``; with ``lower`` (``others`` are the links) only
    earlier links count."""
    if tree is None:
        return {}
    # Links that share an end (a fan) have overlapping boxes by the thousand: for them the
    # plain box query and the shared-end filter below are far cheaper than GEOS predicates.
    left, right = tree.query(segs[start:start + _BATCH],
                             predicate=None if lower else "intersects")
    left = left + start
    if lower:
        keep = right < left
        left, right = left[keep], right[keep]
        # Two links from one common end that are not collinear meet only there: skip GEOS.
        a, b = ends[left], ends[right]
        shared = np.zeros(len(left), dtype=bool)
        for i in (0, 1):
            for j in (0, 1):
                shared |= (a[:, i] == b[:, j]).all(axis=1)
        da, db = a[:, 1] - a[:, 0], b[:, 1] - b[:, 0]
        collinear = da[:, 0] * db[:, 1] - da[:, 1] * db[:, 0] == 0
        keep = ~shared | collinear
        left, right = left[keep], right[keep]
    bad = ~shapely.relate_pattern(segs[left], others[right], pattern)
    out: dict[int, int] = {}
    for k, j in zip(left[bad].tolist(), right[bad].tolist()):
        if k not in out or j < out[k]:
            out[k] = j
    return out


def _scene_dir() -> Path:
    if _SCENE_DIR.is_dir():
        return _SCENE_DIR
    try:  # installed as a package: scenes ship as the antlink_scenes package data
        from importlib.resources import files

        return Path(str(files("antlink_scenes")))
    except ModuleNotFoundError:  # pragma: no cover - broken install
        return _SCENE_DIR
