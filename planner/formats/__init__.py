"""Scene file formats: antlink JSON, GeoJSON, WKT and ROS map_server maps (docs/scene-format.md).

Every format is read into the antlink JSON form (a dict) and validated by
:func:`planner.scene.scene_from_dict`, so the same one-line errors and limits apply to all.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from planner.jsonfile import JSONFileError, read_json_file

__all__ = ["read_scene_data"]


def read_scene_data(path: str | Path) -> Any:
    """The decoded scene data of a file, within the loader's limits.

    Raises:
        SceneError: one line naming the file and the problem.
    """
    from planner.scene import MAX_DEPTH, MAX_FILE_BYTES, MAX_VALUES, SceneError

    try:
        return read_json_file(path, max_bytes=MAX_FILE_BYTES, max_depth=MAX_DEPTH,
                              max_values=MAX_VALUES)
    except JSONFileError as exc:
        raise SceneError(str(exc)) from None
