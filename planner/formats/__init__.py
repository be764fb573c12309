"""Scene file formats: antlink JSON, GeoJSON, WKT and ROS map_server maps (docs/scene-format.md).

Every format is read into the antlink JSON form (a dict) and validated by
:func:`planner.scene.model.scene_from_dict`, so one set of checks, limits and one-line
messages serves all of them; a message that names an obstacle or a link also names where it
came from (the GeoJSON feature, the WKT geometry or line). The format is chosen by the file's
extension (``.json``, ``.geojson``, ``.wkt``, ``.yaml``/``.yml`` for a ROS map) and, for any other
name or standard input (``-``), by its content (a JSON object, GeoJSON by its ``"type"``; a YAML map
with ``image:``; else WKT). A caller's start, target and radius (``--start/--target/--radius``)
reach every reader, so a file without S and T (plain GeoJSON or WKT polygons, a SLAM map) is a scene
once they are given.
"""

from __future__ import annotations

import json
import re
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from planner.atomic import write_files  # re-exported: rosmap and older callers import it here
from planner.jsonfile import JSONFileError, decode_text, parse_json, read_limited
from planner.scene.errors import MAX_DEPTH, MAX_FILE_BYTES, MAX_VALUES, SceneError

__all__ = ["FORMATS", "WRITABLE", "STDIN", "SceneData", "format_of", "read_scene_data",
           "read_scene_bytes", "read_stdin", "scene_text", "scene_files", "sidecar_path",
           "write_files", "relabel"]

FORMATS = ("json", "geojson", "wkt", "rosmap")
WRITABLE = ("json", "geojson", "wkt")
STDIN = "<stdin>"
"""The source name of a scene read from standard input (``-``)."""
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
    fmt = _BY_EXTENSION.get(Path(path).suffix.lower()) if str(path) != "-" else None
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
        if fmt == "rosmap":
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
    from planner.formats.geojson import is_geojson, scene_data_from_geojson

    if is_geojson(data):
        return scene_data_from_geojson(data, src, given)
    if fmt == "geojson":
        raise SceneError(f"{src}: not GeoJSON: expected an object with a GeoJSON \"type\" "
                         f"(FeatureCollection, Feature, Polygon, MultiPolygon)")
    return SceneData(data, "json")


def sidecar_path(path: str | Path) -> Path:
    """Where a WKT scene's antlink fields are kept: ``FILE.wkt.json`` beside ``FILE.wkt``."""
    p = Path(path)
    return p.with_name(p.name + ".json")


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
    """A scene written in one of ``WRITABLE``: the text of the file itself (for WKT, the
    standard WKT geometry; its name, description, bounds and radius are the sidecar's,
    :func:`scene_files`)."""
    if fmt == "json":
        return _json_text(scene.to_dict())
    if fmt == "geojson":
        from planner.formats.geojson import geojson_from_scene

        return json.dumps(geojson_from_scene(scene), indent=1) + "\n"
    if fmt == "wkt":
        from planner.formats.wkt import wkt_from_scene

        return wkt_from_scene(scene)
    raise ValueError(f"cannot write format {fmt!r} (writable: {', '.join(WRITABLE)})")


def scene_files(scene: Any, path: str | Path, fmt: str) -> dict[Path, bytes]:
    """The files a scene is written as (exact: reading ``path`` back gives the same scene):
    ``path`` itself and, for WKT, the sidecar ``FILE.wkt.json`` beside it."""
    out = {Path(path): scene_text(scene, fmt).encode("utf-8")}
    if fmt == "wkt":
        from planner.formats.wkt import sidecar_text

        out[sidecar_path(path)] = sidecar_text(scene).encode("utf-8")
    return out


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


def finish(src: str, out: dict[str, Any], fmt: str, points: list, obstacles: list,
           labels: list[str], links: list, link_labels: list[str],
           given: Mapping[str, Any] | None = None,
           hints: Mapping[str, str] | None = None) -> SceneData:
    """The JSON form of a GeoJSON/WKT scene once its geometries are read: the caller's
    start/target (``given``) in place of the file's, which may then be missing (else one line
    naming what is missing, from ``hints``, and the flags); bounds around every vertex, S and
    T when the file has none; obstacles and links in file order."""
    given = given or {}
    hints = hints or {}
    missing = [r for r in ("start", "target") if given.get(r) is None and r not in out]
    if missing:
        flags = " and ".join(f"--{r} X Y" for r in missing)
        what = hints.get(missing[0] if len(missing) == 1 else "both", " or ".join(missing))
        raise SceneError(f"{src}: no {what}: {'add one or ' if len(missing) == 1 else ''}"
                         f"give {flags}")
    for role in ("start", "target"):
        if given.get(role) is not None:
            out[role] = list(given[role])
        points.append(out[role])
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
