"""ROS map_server maps: a YAML file and an occupancy-grid image (PGM, PNG, ...) -> a scene.

The YAML holds the map_server keys ``image`` (relative to the YAML), ``resolution`` (metres
per cell), ``origin`` ([x, y, yaw] of the lower-left cell; yaw must be 0), ``negate``,
``occupied_thresh``, ``free_thresh`` and ``mode`` (``trinary``, the default, or ``scale``,
which classify cells alike; ``raw`` is refused). A cell's occupancy is ``p = (255 - v) / 255``
for pixel value ``v`` (``v / 255`` with ``negate``; colour pixels are averaged, 16-bit images
scaled): occupied if ``p > occupied_thresh``, free if ``p < free_thresh``, unknown otherwise.
antlink's extra keys: ``start`` and ``target`` ([x, y] in metres, else ``--start/--target``),
``radius``, ``name``, ``description`` and ``unknown`` (``occupied``, the default, or ``free``).

Occupied cells (and unknown ones, by default) are *blocked*; they become polygon obstacles that
cover every blocked cell entirely, simplified outward only (:mod:`planner.formats.outlines`),
scaled to metres from ``origin`` and ``resolution``. Everything then goes through the loader's
checks. The bounds are the image's extent from ``origin``. A scene is written as a map by
:func:`write_map` (a cell is occupied when an obstacle covers part of it).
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

from planner.atomic import write_files
from planner.formats.common import SceneData
from planner.formats.outlines import grid_polygons
from planner.jsonfile import JSONFileError, read_limited
from planner.scene.errors import MAX_MAP_CELLS, MapTooBig, MissingEndpoints, SceneError

__all__ = ["read_map", "map_grid", "MapGrid", "parse_map_yaml", "write_map", "map_resolution",
           "MAX_CELLS", "MAX_YAML_BYTES", "MAX_IMAGE_BYTES", "occupancy_grid"]

MAX_YAML_BYTES = 64 * 1024
"""A map's YAML is a dozen lines."""
MAX_IMAGE_BYTES = 32 * 1024 * 1024
"""Largest image file read by default (raised with ``max_cells``: 4 bytes a cell)."""
MAX_CELLS = MAX_MAP_CELLS
"""Largest map read or written by default (``planner.scene.errors.MAX_MAP_CELLS``)."""

_DEFAULTS = {"negate": 0, "occupied_thresh": 0.65, "free_thresh": 0.196, "mode": "trinary"}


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
