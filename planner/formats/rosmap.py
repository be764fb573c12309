"""ROS map_server maps: a YAML file and an occupancy-grid image (PGM, PNG, ...) -> a scene.

The YAML holds the map_server keys ``image`` (relative to the YAML), ``resolution`` (metres
per cell), ``origin`` ([x, y, yaw] of the lower-left cell; yaw must be 0), ``negate``,
``occupied_thresh``, ``free_thresh`` and ``mode`` (``trinary``, the default, or ``scale``,
which classify cells alike; ``raw`` is refused). A cell's occupancy is ``p = (255 - v) / 255``
for pixel value ``v`` (``v / 255`` with ``negate``; colour pixels are averaged, 16-bit images
scaled): occupied if ``p > occupied_thresh``, free if ``p < free_thresh``, unknown otherwise.
antlink's extra keys: ``start`` and ``target`` ([x, y] in metres, else ``--start/--target``),
``radius``, ``name``, ``description`` and ``unknown`` (``occupied``, the default, or ``free``).

Occupied cells (and unknown ones, by default) become polygon obstacles: cells that touch only
at a corner are first joined by one more cell (a zero-width gap is no passage), every row's
runs of cells become boxes merged with ``unary_union``, holes (free pockets inside an
obstacle, out of reach) are filled, and each outline is simplified with a tolerance of one
cell (the staircase of a slanted wall becomes one edge). A simplified outline that would reach
another obstacle, S or T is kept unsimplified, and everything then goes through the loader's
checks. The bounds are the image's extent from ``origin``.
"""

from __future__ import annotations

import io
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import shapely

from planner.cspace import cut_holes
from planner.formats import SceneData
from planner.jsonfile import JSONFileError, read_limited

__all__ = ["read_map", "write_map", "MAX_CELLS", "MAX_YAML_BYTES", "MAX_IMAGE_BYTES",
           "occupancy_grid", "grid_polygons"]

MAX_YAML_BYTES = 64 * 1024
"""A map's YAML is a dozen lines."""
MAX_IMAGE_BYTES = 32 * 1024 * 1024
MAX_CELLS = 4_000_000
"""Largest map read (2000 x 2000 cells; checked from the image header before decoding)."""

_DEFAULTS = {"negate": 0, "occupied_thresh": 0.65, "free_thresh": 0.196, "mode": "trinary"}


def _error(msg: str) -> Exception:
    from planner.scene import SceneError

    return SceneError(msg)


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
        raise _error(f"{src}: '{key}' must be a number in {rng}, got {_show(value)}")
    return float(value)


def _read_yaml(src: str, path: Path) -> dict[str, Any]:
    import yaml

    try:
        raw = read_limited(path, MAX_YAML_BYTES, "YAML file")
    except JSONFileError as exc:
        raise _error(str(exc)) from None
    try:
        data = yaml.safe_load(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise _error(f"{src}: not UTF-8 text (byte offset {exc.start})") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1} column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise _error(f"{src}: invalid YAML{where}: {' '.join(str(problem).split())}") from None
    if not isinstance(data, dict):
        raise _error(f"{src}: a ROS map YAML must be a mapping of keys (image, resolution, "
                     f"origin, ...), got {type(data).__name__}")
    return data


def occupancy_grid(src: str, image: Path, negate: bool, occupied: float, free: float,
                   unknown_blocked: bool) -> np.ndarray:
    """The blocked cells of a map image (row 0 at the top, as in the image)."""
    from PIL import Image, UnidentifiedImageError

    try:
        raw = read_limited(image, MAX_IMAGE_BYTES, "map image")
    except JSONFileError as exc:
        raise _error(f"{src}: image: {exc}") from None
    try:
        with Image.open(io.BytesIO(raw)) as im:
            w, h = im.size
            if w * h > MAX_CELLS:
                raise _error(f"{src}: image {image.name} is {w} x {h} cells, more than the "
                             f"limit of {MAX_CELLS} cells")
            if w == 0 or h == 0:
                raise _error(f"{src}: image {image.name} is empty ({w} x {h})")
            if im.mode in ("I;16", "I;16B", "I;16L", "I"):
                v = np.asarray(im, dtype=float) / (65535.0 if im.mode != "I" else
                                                   max(1.0, float(np.asarray(im).max())))
            elif im.mode in ("L", "1", "P", "LA", "PA"):
                v = np.asarray(im.convert("L"), dtype=float) / 255.0
            else:  # colour: the channels' mean, as map_server does
                v = np.asarray(im.convert("RGB"), dtype=float).mean(axis=2) / 255.0
    except (UnidentifiedImageError, Image.DecompressionBombError) as exc:
        raise _error(f"{src}: image {image.name}: not a readable image "
                     f"({' '.join(str(exc).split())[:120]})") from None
    except (OSError, SyntaxError, ValueError) as exc:  # truncated or corrupt pixel data
        if type(exc).__name__ == "SceneError":  # the size check above
            raise
        raise _error(f"{src}: image {image.name}: cannot decode "
                     f"({' '.join(str(exc).split())[:120]})") from None
    p = v if negate else 1.0 - v
    blocked = p > occupied
    if unknown_blocked:
        blocked |= p >= free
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


def grid_polygons(blocked: np.ndarray, keep: Sequence[shapely.Point] = ()
                  ) -> list[shapely.Polygon]:
    """Blocked cells as simplified polygons without holes, in cell units with y up (cell
    (i, j) of an image of H rows covers x in [j, j + 1], y in [H - 1 - i, H - i]).

    A hole (free cells enclosed by blocked ones) is filled unless one of the ``keep`` points
    (S, T) lies in it; an obstacle keeping a hole (the walls around a room) is cut into
    pieces that share edges, as scenes have no holes.
    """
    h, w = blocked.shape
    b = _join_diagonals(blocked)
    padded = np.zeros((h, w + 2), dtype=np.int8)
    padded[:, 1:-1] = b
    edges = np.diff(padded, axis=1)
    rows, starts = np.nonzero(edges == 1)
    _, ends = np.nonzero(edges == -1)  # same row order: one end per start
    if not len(rows):
        return []
    y0 = (h - 1 - rows).astype(float)
    boxes = shapely.box(starts.astype(float), y0, ends.astype(float), y0 + 1.0)
    merged = shapely.union_all(boxes)
    parts = []
    for g in shapely.get_parts(merged).tolist():
        if g.geom_type != "Polygon":
            continue
        holes = [r for r in g.interiors
                 if any(shapely.Polygon(r).contains(p) for p in keep)]
        # simplify(0) drops the collinear corners of the staircase along straight runs
        parts.append(shapely.simplify(shapely.Polygon(g.exterior, holes), 0.0))
    parts = _simplified(parts, keep)
    return [piece for poly in parts for piece in cut_holes(poly)]


def _simplified(parts: list[shapely.Polygon], keep_clear: Sequence[shapely.Point]
                ) -> list[shapely.Polygon]:
    """Each outline simplified by one cell unless that reaches another obstacle or S/T."""
    if not parts:
        return parts
    orig = np.array(parts, dtype=object)
    simple = shapely.simplify(orig, 1.0, preserve_topology=True)
    ok = shapely.is_valid(simple) & (shapely.area(simple) > 0)
    ok &= np.array([len(a.interiors) == len(b.interiors) for a, b in zip(simple, orig)])
    tree = shapely.STRtree(orig)
    left, right = tree.query(simple, predicate="intersects")
    clash = left != right
    ok[left[clash]] = False
    for p in keep_clear:
        ok &= ~shapely.intersects(simple, p)
    return list(np.where(ok, simple, orig).tolist())


def read_map(path: str | Path, *, unknown: str | None = None,
             start: Sequence[float] | None = None,
             target: Sequence[float] | None = None) -> SceneData:
    """A ROS map_server YAML (and its image) as the JSON form of a scene.

    Raises:
        SceneError: one line naming the file and the key, image or cell problem.
    """
    src = str(path)
    path = Path(path)
    y = _read_yaml(src, path)
    if "image" not in y or not isinstance(y["image"], str) or not y["image"].strip():
        raise _error(f"{src}: missing 'image' (the occupancy grid's file name)")
    for key in ("resolution", "origin"):
        if key not in y:
            raise _error(f"{src}: missing '{key}'")
    res = _number(src, "resolution", y["resolution"], 0.0, 1e9, open_lo=True)
    origin = y["origin"]
    if not isinstance(origin, list) or len(origin) not in (2, 3):
        shown = f"{len(origin)} values" if isinstance(origin, list) else _show(origin)
        raise _error(f"{src}: 'origin' must be [x, y, yaw], got {shown}")
    ox = _number(src, "origin x", origin[0], -1e12, 1e12)
    oy = _number(src, "origin y", origin[1], -1e12, 1e12)
    if len(origin) == 3 and _number(src, "origin yaw", origin[2], -10, 10) != 0.0:
        raise _error(f"{src}: 'origin' yaw {origin[2]} is not supported (only unrotated "
                     f"maps, yaw 0)")
    opts = {**_DEFAULTS, **{k: y[k] for k in _DEFAULTS if k in y}}
    if opts["mode"] not in ("trinary", "scale"):
        raise _error(f"{src}: 'mode' {_show(opts['mode'])} is not supported (trinary or scale)")
    if opts["negate"] not in (0, 1, True, False):
        raise _error(f"{src}: 'negate' must be 0 or 1, got {_show(opts['negate'])}")
    occupied = _number(src, "occupied_thresh", opts["occupied_thresh"], 0.0, 1.0)
    free = _number(src, "free_thresh", opts["free_thresh"], 0.0, 1.0)
    if free > occupied:
        raise _error(f"{src}: 'free_thresh' {free:g} is above 'occupied_thresh' {occupied:g}")
    mode = unknown if unknown is not None else y.get("unknown", "occupied")
    if mode not in ("occupied", "free"):
        raise _error(f"{src}: 'unknown' must be occupied or free, got {_show(mode)}")
    image = (path.parent / y["image"]).resolve() if not Path(y["image"]).is_absolute() \
        else Path(y["image"])
    blocked = occupancy_grid(src, image, bool(opts["negate"]), occupied, free,
                             mode == "occupied")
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
                raise _error(f"{src}: '{key}' must be [x, y] (two numbers, metres), got "
                             f"{_show(p)}")
            out[key] = list(p)
    for key, kinds in (("radius", (int, float)), ("name", (str,)), ("description", (str,))):
        if key in y:
            if isinstance(y[key], bool) or not isinstance(y[key], kinds):
                raise _error(f"{src}: '{key}' must be a {'number' if key == 'radius' else 'string'}"
                             f", got {_show(y[key])}")
            out[key] = y[key]
    clear = []
    for key, given in (("start", start), ("target", target)):
        p = list(given) if given is not None else y.get(key)
        if isinstance(p, list) and len(p) == 2 and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in p):
            clear.append(shapely.Point((p[0] - ox) / res, (p[1] - oy) / res))
    polys = grid_polygons(blocked, clear)
    rings = []
    for poly in polys:
        c = np.asarray(poly.exterior.coords[:-1])
        rings.append(np.column_stack([ox + c[:, 0] * res, oy + c[:, 1] * res]).tolist())
    out["obstacles"] = rings
    return SceneData(out, "rosmap", [f"occupied region {k}" for k in range(1, len(rings) + 1)])


def write_map(scene: Any, yaml_path: str | Path, resolution: float | None = None) -> Path:
    """Write a scene as a ROS map_server map: ``yaml_path`` and a PGM image beside it.

    A cell is occupied (0) when an obstacle covers part of it (so a map planner keeps at
    least the scene's clearance), free (254) otherwise; cells past the field's right or top
    edge (when its size is not a whole number of cells) are occupied. ``resolution``
    defaults to the field's longer side / 400. S, T and the radius go into antlink's keys.

    Raises:
        SceneError: a resolution out of range or a map larger than ``MAX_CELLS``.
    """
    from PIL import Image

    yaml_path = Path(yaml_path)
    xmin, ymin, xmax, ymax = scene.bounds
    res = max(xmax - xmin, ymax - ymin) / 400 if resolution is None else float(resolution)
    if not (math.isfinite(res) and res > 0):
        raise _error(f"{yaml_path}: the map resolution must be a number > 0, got {res:g}")
    w, h = math.ceil((xmax - xmin) / res - 1e-9), math.ceil((ymax - ymin) / res - 1e-9)
    if w * h > MAX_CELLS:
        raise _error(f"{yaml_path}: {w} x {h} cells at resolution {res:g}, more than the "
                     f"limit of {MAX_CELLS} cells; use a coarser --resolution")
    cols, rows = np.meshgrid(np.arange(w), np.arange(h))
    x0 = xmin + cols.ravel() * res
    y0 = ymin + (h - 1 - rows.ravel()) * res
    cells = shapely.box(x0, y0, x0 + res, y0 + res)
    blocked = np.zeros(w * h, dtype=bool)
    if scene.obstacles:
        obstacles = np.array(scene.obstacles, dtype=object)
        ci, oi = shapely.STRtree(obstacles).query(cells, predicate="intersects")
        # covering part of the cell, not only touching its edge or corner
        inside = shapely.area(shapely.intersection(cells[ci], obstacles[oi])) > 0
        blocked[ci[inside]] = True
    blocked |= (x0 + res > xmax + 1e-9 * res) | (y0 + res > ymax + 1e-9 * res)
    img = np.where(blocked.reshape(h, w), 0, 254).astype(np.uint8)
    image = yaml_path.with_suffix(".pgm")
    Image.fromarray(img, mode="L").save(image)
    lines = [f"image: {image.name}", f"resolution: {res!r}", f"origin: [{xmin!r}, {ymin!r}, 0.0]",
             "negate: 0", "occupied_thresh: 0.65", "free_thresh: 0.196", "mode: trinary",
             f"name: {json.dumps(scene.name)}",
             f"description: {json.dumps(scene.description)}",
             f"start: [{scene.start[0]!r}, {scene.start[1]!r}]",
             f"target: [{scene.target[0]!r}, {scene.target[1]!r}]"]
    if scene.radius:
        lines.append(f"radius: {scene.radius!r}")
    yaml_path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return image
