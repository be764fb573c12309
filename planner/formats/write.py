"""A scene written as a file of one of ``WRITABLE`` (antlink JSON, GeoJSON, WKT and its
sidecar); a ROS map is written by :func:`planner.formats.rosmap.write_map`.

The GeoJSON and WKT writers are imported when a scene is written, not with this module: the
command line imports it to build ``antlink convert``, whose ``--help`` must not load shapely.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from planner.formats.detect import WRITABLE, sidecar_path

__all__ = ["scene_text", "scene_files"]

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
