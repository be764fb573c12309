"""Loading a scene: a file path or a shipped scene's name (or standard input) read in its
format, validated into a :class:`~planner.scene.model.Scene`.

Every format is read into the antlink JSON form (a dict) and validated by
:func:`planner.scene.validate.scene_from_dict`, so one set of checks, limits and one-line
messages serves all of them; a message that names an obstacle or a link also names where it
came from (the GeoJSON feature, the WKT geometry or line: :func:`relabel`). The format is
chosen by the file's extension and, for any other name or standard input (``-``), by its
content (:func:`planner.formats.detect.format_of`). A caller's start, target and radius
(``--start/--target/--radius``) reach every reader, so a file without S and T (plain GeoJSON or
WKT polygons, a SLAM map) is a scene once they are given. The shipped scenes are the checkout's
``scenes/`` or, installed, the ``antlink_scenes`` package data.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Sequence
from pathlib import Path

from planner.formats.common import SceneData
from planner.formats.detect import STDIN, format_of, sidecar_path
from planner.formats.geojson import is_geojson, scene_data_from_geojson
from planner.jsonfile import JSONFileError, decode_text, parse_json, quote, read_limited
from planner.scene.errors import MAX_DEPTH, MAX_FILE_BYTES, MAX_VALUES, SceneError
from planner.scene.model import Scene
from planner.scene.validate import scene_from_dict

__all__ = ["SCENE_SUFFIXES", "load_scene", "scene_path", "list_scenes", "read_scene_data",
           "read_scene_bytes", "read_stdin", "relabel"]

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


_SCENE_DIR = Path(__file__).resolve().parents[2] / "scenes"
"""A checkout's scenes/ (this file is planner/formats/load.py)."""


def _scene_dir() -> Path:
    if _SCENE_DIR.is_dir():
        return _SCENE_DIR
    try:  # installed as a package: scenes ship as the antlink_scenes package data
        from importlib.resources import files

        return Path(str(files("antlink_scenes")))
    except ModuleNotFoundError:  # pragma: no cover - broken install
        return _SCENE_DIR


def read_scene_data(path: str | Path, *, unknown: str | None = None,
                    start: Sequence[float] | None = None,
                    target: Sequence[float] | None = None,
                    radius: float | None = None, max_cells: int | None = None) -> SceneData:
    """Read a scene file of any supported format into the JSON form.

    ``unknown`` (``"occupied"``, the default, or ``"free"``) says what a ROS map's unknown
    cells are and ``max_cells`` bounds its image; ``start``/``target``/``radius`` are the
    caller's (they replace the file's: a file may then lack S and T, and a map's outlines
    keep clear of them).

    Raises:
        SceneError: one line naming the file and the problem.
    """
    src = str(path)
    try:
        fmt = format_of(path)
        raw = b""
        if fmt is None:  # by content: JSON by default
            raw = read_limited(path, MAX_FILE_BYTES)
            fmt = format_of(path, raw[:4096]) or "json"
        if fmt == "rosmap":  # the map reader (and its image decoding) only for a map
            from planner.formats.rosmap import MAX_CELLS, read_map

            return read_map(path, unknown=unknown, start=start, target=target, radius=radius,
                            max_cells=MAX_CELLS if max_cells is None else max_cells)
        if not raw:
            raw = read_limited(path, MAX_FILE_BYTES, "WKT file" if fmt == "wkt" else
                               "JSON file")
    except JSONFileError as exc:
        raise SceneError(str(exc)) from None
    return read_scene_bytes(src, raw, fmt, unknown=unknown, start=start, target=target,
                            sidecar=sidecar_path(path) if fmt == "wkt" else None)


def read_stdin(*, unknown: str | None = None, start: Sequence[float] | None = None,
               target: Sequence[float] | None = None) -> SceneData:
    """A scene from standard input (``antlink solve -``): JSON, GeoJSON or WKT by content,
    within the file limits; a ROS map cannot come this way (its image is another file).

    Raises:
        SceneError: one line (source ``<stdin>``).
    """
    try:
        stream = sys.stdin.buffer
        raw = stream.read(MAX_FILE_BYTES + 1)
    except (AttributeError, OSError, ValueError) as exc:
        raise SceneError(f"{STDIN}: cannot read standard input "
                         f"({getattr(exc, 'strerror', None) or exc})") from None
    if len(raw) > MAX_FILE_BYTES:
        raise SceneError(f"{STDIN}: more than the {MAX_FILE_BYTES // 2**20} MiB limit of a "
                         f"scene file")
    fmt = format_of("-", raw[:4096])
    if fmt == "rosmap":
        raise SceneError(f"{STDIN}: a ROS map cannot be read from standard input (its image "
                         f"is a separate file): give the path of its YAML")
    return read_scene_bytes(STDIN, raw, fmt or "json", unknown=unknown, start=start,
                            target=target)


def read_scene_bytes(src: str, raw: bytes, fmt: str, *, unknown: str | None = None,
                     start: Sequence[float] | None = None,
                     target: Sequence[float] | None = None,
                     sidecar: Path | None = None) -> SceneData:
    """The JSON form of a JSON, GeoJSON or WKT scene's bytes (``src`` names them).

    Raises:
        SceneError: one line naming ``src`` and the problem.
    """
    if unknown is not None:
        raise SceneError(f"{src}: unknown cells are a ROS map's ('--unknown'); this is "
                         f"a {fmt.upper() if fmt == 'wkt' else 'JSON'} scene")
    given = {"start": start, "target": target}
    try:
        if fmt == "wkt":
            from planner.formats.wkt import read_sidecar, scene_data_from_wkt

            extra = read_sidecar(sidecar) if sidecar is not None else None
            return scene_data_from_wkt(decode_text(src, raw, "WKT"), src, given, extra)
        data = parse_json(src, raw, max_depth=MAX_DEPTH, max_values=MAX_VALUES)
    except JSONFileError as exc:
        raise SceneError(str(exc)) from None
    if is_geojson(data):
        return scene_data_from_geojson(data, src, given)
    if fmt == "geojson":
        raise SceneError(f"{src}: not GeoJSON: expected an object with a GeoJSON \"type\" "
                         f"(FeatureCollection, Feature, Polygon, MultiPolygon)")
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
