"""ROS map_server maps: a YAML file and an occupancy-grid image (PGM, PNG, ...) -> a scene.

The YAML holds the map_server keys ``image`` (relative to the YAML), ``resolution`` (metres
per cell), ``origin`` ([x, y, yaw] of the lower-left cell; yaw must be 0), ``negate``,
``occupied_thresh``, ``free_thresh`` and ``mode`` (``trinary``, the default, or ``scale``,
which classify cells alike; ``raw`` is refused). A cell's occupancy is ``p = (255 - v) / 255``
for pixel value ``v`` (``v / 255`` with ``negate``; colour pixels are averaged, 16-bit images
scaled): occupied if ``p > occupied_thresh``, free if ``p < free_thresh``, unknown otherwise.
antlink's extra keys: ``start`` and ``target`` ([x, y] in metres, else ``--start/--target``),
``radius``, ``name``, ``description`` and ``unknown`` (``occupied``, the default, or ``free``).

Occupied cells (and unknown ones, by default) are *blocked* and become polygon obstacles that
**cover every blocked cell entirely** (the whole square, not just its centre), so a path
keeping the robot radius R from the obstacles keeps R + half a cell from every blocked cell's
centre, as a costmap built from the same grid sees it. Cells that touch only at a corner are
first joined by one more cell (a zero-width gap is no passage), every row's runs of cells
become boxes merged with ``unary_union``, holes (free pockets inside an obstacle, out of reach)
are filled unless S or T is inside, and each outline is simplified *outward only*
(:func:`cover_outline`): a run of outline vertices is replaced by one straight edge only when
every vertex it drops lies on the obstacle's side of that edge, at most ``TOLERANCE`` (one
cell) from it, so the new edge runs through free cells and never into a blocked one (the
staircase of a slanted wall becomes the edge along its outer corners). A new edge may not
come closer than ``GAP`` (one cell) to another outline, a field wall, or to S/T closer than
the radius plus a cell, unless the outline it replaces was already that close: every gap
between obstacles stays at least one cell wide (it was, in cells) and S/T lose no clearance.
Everything then goes through the loader's checks. The bounds are the image's extent from
``origin``.
"""

from __future__ import annotations

import io
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from shapely.geometry.polygon import orient

from planner.atomic import write_files
from planner.formats.common import SceneData
from planner.geometry import cut_holes
from planner.jsonfile import JSONFileError, read_limited
from planner.scene.errors import MAX_MAP_CELLS, MapTooBig, MissingEndpoints, SceneError

__all__ = ["read_map", "map_grid", "MapGrid", "parse_map_yaml", "write_map", "map_resolution",
           "MAX_CELLS", "MAX_YAML_BYTES", "MAX_IMAGE_BYTES", "TOLERANCE", "GAP", "occupancy_grid",
           "grid_polygons", "cover_outline", "blocked_runs"]

MAX_YAML_BYTES = 64 * 1024
"""A map's YAML is a dozen lines."""
MAX_IMAGE_BYTES = 32 * 1024 * 1024
"""Largest image file read by default (raised with ``max_cells``: 4 bytes a cell)."""
MAX_CELLS = MAX_MAP_CELLS
"""Largest map read or written by default (``planner.scene.errors.MAX_MAP_CELLS``)."""
TOLERANCE = 1.0
"""Cells: how far a simplified outline may run outside the blocked cells it covers."""
GAP = 1.0
"""Cells: how close a simplified edge may come to another outline or wall (if the outline it
replaces was not already closer)."""

_DEFAULTS = {"negate": 0, "occupied_thresh": 0.65, "free_thresh": 0.196, "mode": "trinary"}
_EPS = 1e-9  # cell units: outlines are on the integer lattice, so this is only rounding


def _show(value: Any) -> str:
    """A YAML value in a message: scalars as written, containers by kind (a YAML file can
    alias one list into an exponentially large tree that repr would walk)."""
    if value is None or isinstance(value, (bool, int, float, str)):
        return repr(value)[:60]
    return f"a {type(value).__name__}"


def _number(src: str, key: str, value: Any, lo: float, hi: float, open_lo: bool = False
            ) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(
            value) or value < lo or value > hi or (open_lo and value == lo):
        rng = f"{'(' if open_lo else '['}{lo:g}, {hi:g}]"
        raise SceneError(f"{src}: '{key}' must be a number in {rng}, got {_show(value)}")
    return float(value)


def _read_yaml(src: str, path: Path) -> dict[str, Any]:
    try:
        raw = read_limited(path, MAX_YAML_BYTES, "YAML file")
    except JSONFileError as exc:
        raise SceneError(str(exc)) from None
    return parse_map_yaml(src, raw)


def parse_map_yaml(src: str, raw: bytes) -> dict[str, Any]:
    """A map YAML's bytes (at most ``MAX_YAML_BYTES``) as its mapping of keys; ``src`` names
    it in messages.

    Raises:
        SceneError: too long, not UTF-8, invalid YAML, or not a mapping.
    """
    import yaml

    if len(raw) > MAX_YAML_BYTES:
        raise SceneError(f"{src}: {len(raw)} bytes, more than the limit of {MAX_YAML_BYTES} "
                         f"bytes for a map YAML")
    try:
        data = yaml.safe_load(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise SceneError(f"{src}: not UTF-8 text (byte offset {exc.start})") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1} column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise SceneError(f"{src}: invalid YAML{where}: {' '.join(str(problem).split())}") from None
    if not isinstance(data, dict):
        raise SceneError(f"{src}: a ROS map YAML must be a mapping of keys (image, resolution, "
                         f"origin, ...), got {type(data).__name__}")
    return data


def _check_max_cells(max_cells: Any) -> int:
    if isinstance(max_cells, bool) or not isinstance(max_cells, int) or max_cells < 1:
        raise SceneError(f"--max-cells must be a whole number >= 1, got {_show(max_cells)}")
    return max_cells


def occupancy_grid(src: str, image: Path, negate: bool, occupied: float, free: float,
                   unknown_blocked: bool, max_cells: int = MAX_CELLS) -> np.ndarray:
    """The blocked cells of a map image (row 0 at the top, as in the image); an image of
    more than ``max_cells`` cells is refused from its header, before its pixels are read."""
    from PIL import Image, UnidentifiedImageError

    max_cells = _check_max_cells(max_cells)
    try:
        raw = read_limited(image, max(MAX_IMAGE_BYTES, 4 * max_cells), "map image")
    except JSONFileError as exc:
        raise SceneError(f"{src}: image: {exc}") from None
    try:
        with Image.open(io.BytesIO(raw)) as im:
            w, h = im.size
            if w * h > max_cells:
                raise MapTooBig(f"{src}: image {image.name} is {w} x {h} cells, more than "
                                f"the limit of {max_cells} cells (raise it with --max-cells "
                                f"{w * h})", (w, h), max_cells)
            if w == 0 or h == 0:
                raise SceneError(f"{src}: image {image.name} is empty ({w} x {h})")
            if im.mode in ("I;16", "I;16B", "I;16L", "I"):
                v = np.asarray(im, dtype=np.float32) / (65535.0 if im.mode != "I" else
                                                        max(1.0, float(np.asarray(im).max())))
            elif im.mode in ("L", "1", "P", "LA", "PA"):
                v = np.asarray(im.convert("L"), dtype=np.float32) / 255.0
            else:  # colour: the channels' mean, as map_server does
                v = np.asarray(im.convert("RGB"), dtype=np.float32).mean(axis=2) / 255.0
    except (UnidentifiedImageError, Image.DecompressionBombError) as exc:
        raise SceneError(f"{src}: image {image.name}: not a readable image "
                         f"({' '.join(str(exc).split())[:120]})") from None
    except SceneError:  # the size check above (a ValueError too)
        raise
    except (OSError, SyntaxError, ValueError) as exc:  # truncated or corrupt pixel data
        raise SceneError(f"{src}: image {image.name}: cannot decode "
                         f"({' '.join(str(exc).split())[:120]})") from None
    p = v if negate else 1.0 - v
    # the thresholds as float32 too, so a pixel exactly at a threshold classifies as in float
    blocked = p > np.float32(occupied)
    if unknown_blocked:
        blocked |= p >= np.float32(free)
    return blocked


def _join_diagonals(blocked: np.ndarray) -> np.ndarray:
    """Cells touching only at a corner get a shared neighbour blocked (no zero-width gaps)."""
    b = blocked.copy()
    for _ in range(b.size):
        a, r = b[:-1, :-1], b[:-1, 1:]
        c, d = b[1:, :-1], b[1:, 1:]
        main = a & d & ~r & ~c
        anti = r & c & ~a & ~d
        if not (main.any() or anti.any()):
            return b
        b[:-1, 1:] |= main  # block the top-right cell of the 2 x 2 window
        b[:-1, :-1] |= anti
    return b  # pragma: no cover - each round blocks a cell


def blocked_runs(blocked: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The runs of blocked cells, row by row: (row, first column, column past the last) of
    each, in row order (the boxes the outlines are unioned from)."""
    h, w = blocked.shape
    padded = np.zeros((h, w + 2), dtype=np.int8)
    padded[:, 1:-1] = blocked
    edges = np.diff(padded, axis=1)
    rows, starts = np.nonzero(edges == 1)
    _, ends = np.nonzero(edges == -1)  # same row order: one end per start
    return rows, starts, ends


def _cell_polygons(blocked: np.ndarray, keep: Sequence[shapely.Point]) -> list[shapely.Polygon]:
    """The blocked cells merged into polygons (cell units, y up), holes filled unless a keep
    point lies in one, collinear staircase corners dropped; exterior CCW, holes CW."""
    h, _ = blocked.shape
    rows, starts, ends = blocked_runs(blocked)
    if not len(rows):
        return []
    y0 = (h - 1 - rows).astype(float)
    boxes = shapely.box(starts.astype(float), y0, ends.astype(float), y0 + 1.0)
    parts = []
    for g in shapely.get_parts(shapely.union_all(boxes)).tolist():
        if g.geom_type != "Polygon":
            continue
        holes = [r for r in g.interiors
                 if any(shapely.Polygon(r).contains(p) for p in keep)]
        # simplify(0) drops the collinear corners of the staircase along straight runs
        parts.append(orient(shapely.simplify(shapely.Polygon(g.exterior, holes), 0.0), 1.0))
    if len(parts) > 1:  # blocked cells inside a filled pocket are part of its filling now
        polys = np.array(parts, dtype=object)
        inner, outer = shapely.STRtree(polys).query(polys, predicate="within")
        inside = np.zeros(len(parts), dtype=bool)
        inside[inner[inner != outer]] = True
        parts = [p for p, drop in zip(parts, inside.tolist()) if not drop]
    return parts


def grid_polygons(blocked: np.ndarray, keep: Sequence[shapely.Point] = (),
                  clear: float = 0.0) -> list[shapely.Polygon]:
    """Blocked cells as simplified polygons without holes that cover every blocked cell, in
    cell units with y up (cell (i, j) of an image of H rows covers x in [j, j + 1], y in
    [H - 1 - i, H - i]).

    A hole (free cells enclosed by blocked ones) is filled unless one of the ``keep`` points
    (S, T) lies in it; an obstacle keeping a hole (the walls around a room) is cut into
    pieces that share edges, as scenes have no holes. Outlines are simplified outward only
    (:func:`cover_outline`), keeping ``GAP`` from each other and the image's edges, and
    ``clear + GAP`` (``clear``: the robot radius in cells) from the keep points unless they
    were closer already.
    """
    h, w = blocked.shape
    parts = _cell_polygons(_join_diagonals(blocked), keep)
    parts = cover_outline(parts, (float(w), float(h)), keep, clear)
    return [piece for poly in parts for piece in cut_holes(poly)]


class _Outlines:
    """Every ring's edges (the cells' outlines) and the edges that replace runs of them, for
    the clearance checks of :func:`cover_outline`."""

    def __init__(self, rings: list[np.ndarray], size: tuple[float, float]) -> None:
        ends = [np.stack([r, np.roll(r, -1, axis=0)], axis=1) for r in rings]
        self.ring = np.concatenate([np.full(len(e), k) for k, e in enumerate(ends)])
        self.index = np.concatenate([np.arange(len(e)) for e in ends])
        self.segs = shapely.linestrings(np.concatenate(ends))
        self.replaced = np.zeros(len(self.segs), dtype=bool)
        self.first = np.concatenate([[0], np.cumsum([len(e) for e in ends])[:-1]])
        self.tree = shapely.STRtree(self.segs)
        w, h = size
        self.walls = shapely.linestrings([[(0, 0), (w, 0)], [(w, 0), (w, h)],
                                          [(w, h), (0, h)], [(0, h), (0, 0)]])
        self.chords: list[tuple[shapely.LineString, int, int, int]] = []  # earlier rings
        self.chord_tree: shapely.STRtree | None = None
        self.ring_chords: list[tuple[shapely.LineString, int, int, int]] = []  # this ring

    def replace(self, ring: int, i: int, j: int, n: int, chord: shapely.LineString) -> None:
        """Edges i .. j - 1 of a ring (of n edges) are replaced by ``chord``."""
        k = self.first[ring] + np.arange(i, j) % n
        self.replaced[k] = True
        self.ring_chords.append((chord, ring, i, j))

    def end_ring(self) -> None:
        if self.ring_chords:
            self.chords += self.ring_chords
            self.ring_chords = []
            self.chord_tree = shapely.STRtree([c[0] for c in self.chords])

    def near(self, ring: int, i: int, j: int, n: int, chord: shapely.LineString,
             reach: float) -> np.ndarray:
        """The other outline pieces within ``reach`` of a candidate edge replacing edges
        i .. j - 1 of a ring: the edges before and after it (which meet it at its ends),
        those it replaces and those already replaced are left out."""
        idx = self.tree.query(chord, predicate="dwithin", distance=reach)
        idx = idx[~self.replaced[idx]]
        same = self.ring[idx] == ring
        rel = (self.index[idx] - (i - 1)) % n  # edge i - 1 is 0, edge j is j - i + 1
        idx = idx[~same | (rel > j - i + 1)]
        out = list(self.segs[idx])
        if self.chord_tree is not None:
            for c in self.chord_tree.query(chord, predicate="dwithin", distance=reach).tolist():
                out.append(self.chords[c][0])
        if self.ring_chords:  # earlier edges of this ring, but not the one ending at i
            geoms = np.array([c[0] for c in self.ring_chords], dtype=object)
            ci = np.array([c[2] for c in self.ring_chords])
            cj = np.array([c[3] for c in self.ring_chords])
            hit = shapely.dwithin(geoms, chord, reach) & (cj != i) & ~((ci == 0) & (j == n))
            out += list(geoms[hit])
        walls = self.walls[shapely.dwithin(self.walls, chord, reach)]
        return np.array(out + list(walls), dtype=object)


def _fits(v: np.ndarray, i: int, j: int, n: int) -> bool:
    """Vertices i + 1 .. j - 1 all on the obstacle's side of the edge i -> j (left of it, or
    on it) and within ``TOLERANCE`` of it: the new edge only adds free area, at most a cell
    deep."""
    a, b = v[i], v[j % n]
    mid = v[np.arange(i + 1, j) % n]
    d = b - a
    length = math.hypot(*d)
    rel = mid - a
    cross = d[0] * rel[:, 1] - d[1] * rel[:, 0]
    if (cross < -_EPS * length).any():
        return False
    t = np.clip(rel @ d / (length * length), 0.0, 1.0)
    dist = np.hypot(*(rel - t[:, None] * d).T)
    return bool((dist <= TOLERANCE + _EPS).all())


def _candidates(v: np.ndarray, i: int, n: int) -> list[int]:
    """The ends j > i + 1 for which the edge i -> j may replace vertices i + 1 .. j - 1, by
    the cone of directions that keeps them on its left within the tolerance (a necessary
    condition; :func:`_fits` decides). In increasing order; j = n is vertex 0 again."""
    x0, y0 = v[i]
    rx, ry = v[(i + 1) % n] - v[i]
    lo, hi = -math.inf, math.inf
    out = []
    for j in range(i + 1, n + 1):
        px, py = v[j % n][0] - x0, v[j % n][1] - y0
        a = math.atan2(rx * py - ry * px, rx * px + ry * py)
        if j > i + 1 and lo - 1e-12 <= a <= hi + 1e-12 and (i > 0 or j < n):
            out.append(j)
        length = math.hypot(px, py)
        hi = min(hi, a)
        lo = max(lo, a - (math.asin(TOLERANCE / length) if length > TOLERANCE else math.pi / 2))
        if lo > hi + 1e-12 or abs(a) > 3.0:
            break
    return out


def _clear(v: np.ndarray, i: int, j: int, n: int, ring: int, outlines: _Outlines,
           keep: Sequence[shapely.Point], keep_reach: float) -> bool:
    """The edge i -> j comes no closer than ``GAP`` to other outlines and walls (and than
    ``keep_reach`` to S/T) where the vertices it replaces were not already that close, and
    its pocket (the free area it adds) holds neither S nor T."""
    chain_pts = v[np.arange(i, j + 1) % n]
    chord = shapely.LineString([chain_pts[0], chain_pts[-1]])
    chain = shapely.LineString(chain_pts)
    others = outlines.near(ring, i, j, n, chord, GAP)
    if len(others):
        new = shapely.distance(chord, others)
        close = new < GAP - _EPS
        if close.any() and (new[close] < shapely.distance(chain, others[close]) - _EPS).any():
            return False
    if keep:
        pocket = shapely.Polygon(chain_pts)
        for p in keep:
            new_d = chord.distance(p)
            if new_d < keep_reach - _EPS and new_d < chain.distance(p) - _EPS:
                return False
            if pocket.is_valid and pocket.covers(p):
                return False
    return True


def _cover_ring(v: np.ndarray, ring: int, outlines: _Outlines, keep: Sequence[shapely.Point],
                keep_reach: float) -> np.ndarray:
    """The vertices kept of one ring (interior on the left, vertex 0 a corner of its convex
    hull): greedily the longest edge from each kept vertex that fits and keeps clear."""
    n = len(v)
    kept = [0]
    i = 0
    while i < n:
        j = i + 1
        for cand in reversed(_candidates(v, i, n)[-24:]):  # longest first, a bounded search
            if _fits(v, i, cand, n) and _clear(v, i, cand, n, ring, outlines, keep,
                                               keep_reach):
                j = cand
                outlines.replace(ring, i, j, n,
                                 shapely.LineString([v[i], v[j % n]]))
                break
        if j < n:
            kept.append(j)
        i = j
    outlines.end_ring()
    return v[kept]


def cover_outline(parts: list[shapely.Polygon], size: tuple[float, float],
                  keep: Sequence[shapely.Point] = (), clear: float = 0.0
                  ) -> list[shapely.Polygon]:
    """Simplify cell polygons (cell units, exterior CCW and holes CW, vertices on the
    lattice) outward only, so each result *covers* its polygon: a run of vertices becomes
    one edge when they all lie on the obstacle's side of it within ``TOLERANCE``, and the
    edge keeps ``GAP`` from every other outline and the walls of a field of ``size`` cells
    (and ``clear + GAP`` from the ``keep`` points) unless the run was already closer. A
    result that is not a valid polygon covering the original, or that meets another result
    or holds a keep point, is replaced by the original (never seen on a test map)."""
    if not parts:
        return parts
    rings = []
    for poly in parts:
        for r in (poly.exterior, *poly.interiors):
            c = np.asarray(r.coords)[:-1]
            rings.append(np.roll(c, -int(np.lexsort((c[:, 1], c[:, 0]))[0]), axis=0))
    outlines = _Outlines(rings, size)
    simple = [_cover_ring(r, k, outlines, keep, clear + GAP) for k, r in enumerate(rings)]
    out: list[shapely.Polygon] = []
    k = 0
    for poly in parts:
        m = 1 + len(poly.interiors)
        out.append(shapely.Polygon(simple[k], simple[k + 1:k + m]))
        k += m
    orig = np.array(parts, dtype=object)
    new = np.array(out, dtype=object)
    ok = shapely.is_valid(new) & shapely.covers(new, orig)
    left, right = shapely.STRtree(new).query(new, predicate="intersects")
    ok[left[left != right]] = False
    for p in keep:
        ok &= ~shapely.intersects(new, p) | shapely.intersects(orig, p)
    return list(np.where(ok, new, orig).tolist())


def _map_keys(src: str, y: dict[str, Any]) -> tuple[float, float, float]:
    """resolution, origin x, origin y of a map YAML (validated)."""
    for key in ("resolution", "origin"):
        if key not in y:
            raise SceneError(f"{src}: missing '{key}'")
    res = _number(src, "resolution", y["resolution"], 0.0, 1e9, open_lo=True)
    origin = y["origin"]
    if not isinstance(origin, list) or len(origin) not in (2, 3):
        shown = f"{len(origin)} values" if isinstance(origin, list) else _show(origin)
        raise SceneError(f"{src}: 'origin' must be [x, y, yaw], got {shown}")
    ox = _number(src, "origin x", origin[0], -1e12, 1e12)
    oy = _number(src, "origin y", origin[1], -1e12, 1e12)
    if len(origin) == 3 and _number(src, "origin yaw", origin[2], -10, 10) != 0.0:
        raise SceneError(f"{src}: 'origin' yaw {origin[2]} is not supported (only unrotated "
                         f"maps, yaw 0)")
    return res, ox, oy


def map_resolution(path: str | Path) -> float:
    """The resolution (metres per cell) a map's YAML declares (what ``antlink convert``
    writes a map read from a map with, unless ``--resolution`` says otherwise)."""
    src = str(path)
    y = _read_yaml(src, Path(path))
    return _map_keys(src, y)[0]


def _is_xy(p: Any) -> bool:
    return isinstance(p, list) and len(p) == 2 and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
        for v in p)


@dataclass(frozen=True)
class MapGrid:
    """A ROS map's cells as map_server classifies them, with the YAML they were read by."""

    yaml: dict[str, Any]
    blocked: np.ndarray
    """(h, w) bool, row 0 at the image's top: occupied, or unknown when those count as blocked"""
    resolution: float
    origin: tuple[float, float]


def map_grid(path: str | Path, *, unknown: str | None = None,
             max_cells: int = MAX_CELLS) -> MapGrid:
    """A ROS map's YAML checked and its image classified into blocked cells (no outlines:
    what the loader and the viewer's upload limits both start from).

    Raises:
        SceneError: one line naming the file and the key, image or cell problem.
    """
    src = str(path)
    path = Path(path)
    y = _read_yaml(src, path)
    if "image" not in y or not isinstance(y["image"], str) or not y["image"].strip():
        raise SceneError(f"{src}: missing 'image' (the occupancy grid's file name)")
    res, ox, oy = _map_keys(src, y)
    opts = {**_DEFAULTS, **{k: y[k] for k in _DEFAULTS if k in y}}
    if opts["mode"] not in ("trinary", "scale"):
        raise SceneError(f"{src}: 'mode' {_show(opts['mode'])} is not supported (trinary or scale)")
    if opts["negate"] not in (0, 1, True, False):
        raise SceneError(f"{src}: 'negate' must be 0 or 1, got {_show(opts['negate'])}")
    occupied = _number(src, "occupied_thresh", opts["occupied_thresh"], 0.0, 1.0)
    free = _number(src, "free_thresh", opts["free_thresh"], 0.0, 1.0)
    if free > occupied:
        raise SceneError(f"{src}: 'free_thresh' {free:g} is above 'occupied_thresh' {occupied:g}")
    mode = unknown if unknown is not None else y.get("unknown", "occupied")
    if mode not in ("occupied", "free"):
        raise SceneError(f"{src}: 'unknown' must be occupied or free, got {_show(mode)}")
    image = (path.parent / y["image"]).resolve() if not Path(y["image"]).is_absolute() \
        else Path(y["image"])
    blocked = occupancy_grid(src, image, bool(opts["negate"]), occupied, free,
                             mode == "occupied", max_cells)
    return MapGrid(y, blocked, res, (ox, oy))


def read_map(path: str | Path, *, unknown: str | None = None,
             start: Sequence[float] | None = None, target: Sequence[float] | None = None,
             radius: float | None = None, max_cells: int = MAX_CELLS) -> SceneData:
    """A ROS map_server YAML (and its image) as the JSON form of a scene.

    ``start``/``target``/``radius`` (the caller's, replacing the YAML's) keep the outlines'
    simplification from taking clearance from S and T; ``max_cells`` bounds the image.

    Raises:
        SceneError: one line naming the file and the key, image or cell problem.
    """
    src = str(path)
    path = Path(path)
    grid = map_grid(path, unknown=unknown, max_cells=max_cells)
    y, blocked, res = grid.yaml, grid.blocked, grid.resolution
    ox, oy = grid.origin
    h, w = blocked.shape
    out: dict[str, Any] = {
        "name": path.stem,
        "description": f"ROS map {y['image']}: {w} x {h} cells of {res:g} m",
        "bounds": [ox, oy, ox + w * res, oy + h * res],
    }
    # Only plain values go on to the loader: a YAML alias can make one list an exponentially
    # large tree, which the loader's messages would print.
    for key in ("start", "target"):
        if key in y:
            p = y[key]
            if not (isinstance(p, list) and len(p) == 2 and all(
                    isinstance(v, (int, float)) and not isinstance(v, bool) for v in p)):
                raise SceneError(f"{src}: '{key}' must be [x, y] (two numbers, metres), got "
                                 f"{_show(p)}")
            out[key] = list(p)
    for key, kinds in (("radius", (int, float)), ("name", (str,)), ("description", (str,))):
        if key in y:
            if isinstance(y[key], bool) or not isinstance(y[key], kinds):
                kind = "number" if key == "radius" else "string"
                raise SceneError(f"{src}: '{key}' must be a {kind}, got {_show(y[key])}")
            out[key] = y[key]
    missing = tuple(k for k, given in (("start", start), ("target", target))
                    if given is None and k not in out)
    if missing:  # before the outlines: a front end placing S and T starts from the grid
        keys = " and ".join(f"'{k}: [x, y]'" for k in missing)
        flags = " ".join(f"--{k} X Y" for k in missing)
        raise MissingEndpoints(f"{src}: the map has no {' and no '.join(missing)}: add {keys} "
                               f"to its YAML or give {flags}", missing, out, grid)
    keep = []
    for key, given in (("start", start), ("target", target)):
        xy: Any = list(given) if given is not None else y.get(key)
        if _is_xy(xy):
            keep.append(shapely.Point((xy[0] - ox) / res, (xy[1] - oy) / res))
    r = radius if radius is not None else out.get("radius", 0.0)
    clear = float(r) / res if isinstance(r, (int, float)) and math.isfinite(r) and r > 0 else 0.0
    polys = grid_polygons(blocked, keep, min(clear, float(w + h)))
    rings = []
    for poly in polys:
        c = np.asarray(poly.exterior.coords[:-1])
        rings.append(np.column_stack([ox + c[:, 0] * res, oy + c[:, 1] * res]).tolist())
    out["obstacles"] = rings
    return SceneData(out, "rosmap", [f"occupied region {k}" for k in range(1, len(rings) + 1)])


def _raster(obstacles: Sequence[shapely.Polygon], x0: float, top: float, w: int, h: int,
            res: float) -> np.ndarray:
    """Which of the w x h cells (row 0 at ``top``) an obstacle covers part of (positive
    area). Pillow fills the polygons (pixel centres, to within a pixel of rounding); every
    cell within a pixel or two of an outline is then decided exactly with shapely, so the
    cells come out as if each were intersected with the obstacles."""
    from PIL import Image, ImageDraw

    out = np.zeros((h, w), dtype=bool)
    if not obstacles:
        return out
    im = Image.new("L", (w, h), 0)
    draw = ImageDraw.Draw(im)

    def pixels(ring: Any) -> np.ndarray:  # cell units, x right and y down from the top left
        c = np.asarray(ring.coords)
        return np.column_stack([(c[:, 0] - x0) / res, (top - c[:, 1]) / res])

    boundary = []
    for o in obstacles:
        ext = pixels(o.exterior)
        draw.polygon([tuple(p) for p in ext - 0.5], fill=255)
        boundary.append(ext)
        if o.interiors:  # scene obstacles have none; the holes of other polygons are free
            hole = Image.new("L", (w, h), 0)
            hole_draw = ImageDraw.Draw(hole)
            for r in o.interiors:
                ring = pixels(r)
                hole_draw.polygon([tuple(p) for p in ring - 0.5], fill=255)
                boundary.append(ring)
            own = Image.new("L", (w, h), 0)
            ImageDraw.Draw(own).polygon([tuple(p) for p in ext - 0.5], fill=255)
            mask = (np.asarray(own) > 0) & (np.asarray(hole) > 0)
            arr = np.asarray(im).copy()
            arr[mask] = 0
            im = Image.fromarray(arr)
            draw = ImageDraw.Draw(im)
    out = np.asarray(im) > 0
    # Cells near an outline: points every half pixel along each edge, and the 5 x 5 cells
    # around each (every cell within a pixel of an edge), then intersected exactly.
    samples = []
    for ring in boundary:
        a, b = ring[:-1], ring[1:]
        steps = np.maximum(1, np.ceil(np.hypot(*(b - a).T) / 0.5)).astype(int)
        t = np.concatenate([np.arange(s + 1) / s for s in steps])
        e = np.repeat(np.arange(len(a)), steps + 1)
        samples.append(a[e] + t[:, None] * (b[e] - a[e]))
    pts = np.floor(np.concatenate(samples)).astype(np.int64)
    off = np.stack(np.meshgrid(np.arange(-2, 3), np.arange(-2, 3)), axis=-1).reshape(-1, 2)
    cells = (pts[:, None, :] + off[None, :, :]).reshape(-1, 2)
    cells = cells[(cells[:, 0] >= 0) & (cells[:, 0] < w) & (cells[:, 1] >= 0) & (cells[:, 1] < h)]
    flat = np.unique(cells[:, 1] * w + cells[:, 0])
    rows, cols = np.divmod(flat, w)
    bx = x0 + cols * res
    by = top - (rows + 1) * res
    boxes = shapely.box(bx, by, bx + res, by + res)
    geoms = np.array(obstacles, dtype=object)
    shapely.prepare(geoms)
    bi, oi = shapely.STRtree(geoms).query(boxes, predicate="intersects")
    inside = ~shapely.touches(geoms[oi], boxes[bi])  # interiors meet (prepared: fast)
    exact = np.zeros(len(flat), dtype=bool)
    exact[bi[inside]] = True
    out[rows, cols] = exact
    return out


def write_map(scene: Any, yaml_path: str | Path, resolution: float | None = None, *,
              max_cells: int = MAX_CELLS) -> Path:
    """Write a scene as a ROS map_server map: ``yaml_path`` and a PGM image beside it, each
    written whole or not at all (a temporary file beside it, then renamed).

    A cell is occupied (0) when an obstacle covers part of it (so a map planner keeps at
    least the scene's clearance), free (254) otherwise. ``resolution`` (default: the field's
    longer side / 400) is written exactly as given; the image has ceil(side / resolution)
    cells a side, so the map's extent may be up to a cell wider and taller than the field:
    cells past the field's right or top edge are occupied. S, T and the radius go into
    antlink's keys.

    Raises:
        SceneError: a resolution out of range or a map larger than ``max_cells``.
        OSError: a file that cannot be written.
    """
    from PIL import Image

    yaml_path = Path(yaml_path)
    max_cells = _check_max_cells(max_cells)
    xmin, ymin, xmax, ymax = scene.bounds
    res = max(xmax - xmin, ymax - ymin) / 400 if resolution is None else float(resolution)
    if not (math.isfinite(res) and res > 0):
        raise SceneError(f"{yaml_path}: the map resolution must be a number > 0, got {res:g}")
    w, h = math.ceil((xmax - xmin) / res - 1e-9), math.ceil((ymax - ymin) / res - 1e-9)
    if w * h > max_cells:
        raise SceneError(f"{yaml_path}: {w} x {h} cells at resolution {res:g}, more than the "
                         f"limit of {max_cells} cells; use a coarser --resolution (or raise "
                         f"--max-cells)")
    top = ymin + h * res
    blocked = _raster(scene.obstacles, xmin, top, w, h, res)
    blocked[:, (xmin + (np.arange(w) + 1) * res) > xmax + 1e-9 * res] = True
    blocked[(top - (np.arange(h)) * res) > ymax + 1e-9 * res, :] = True
    img = np.where(blocked, 0, 254).astype(np.uint8)
    image = yaml_path.with_suffix(".pgm")
    buf = io.BytesIO()
    Image.fromarray(img, mode="L").save(buf, format="PPM")
    lines = [f"image: {image.name}", f"resolution: {res!r}", f"origin: [{xmin!r}, {ymin!r}, 0.0]",
             "negate: 0", "occupied_thresh: 0.65", "free_thresh: 0.196", "mode: trinary",
             f"name: {json.dumps(scene.name)}",
             f"description: {json.dumps(scene.description)}",
             f"start: [{scene.start[0]!r}, {scene.start[1]!r}]",
             f"target: [{scene.target[0]!r}, {scene.target[1]!r}]"]
    if scene.radius:
        lines.append(f"radius: {scene.radius!r}")
    write_files({image: buf.getvalue(), yaml_path: ("\n".join(lines) + "\n").encode()})
    return image
