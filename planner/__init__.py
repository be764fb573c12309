"""antlink's planner core: scenes, MAKLINK free space, Dijkstra, exact references, ant colony.

Pure algorithms; nothing here imports the viewer. The library face (docs/api.md)::

    import planner
    r = planner.plan("paper")          # a shipped scene's name, a scene file or a Scene
    r.length, r.path, r.optimum.global_length
    r.save("path.yaml")                # or r.to_geojson(), r.to_csv(), r.to_nav_path()

The names are imported on first use (PEP 562), so ``import planner`` stays light: the
``antlink`` command imports this package before it knows whether it needs numpy.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from planner._version import __version__

if TYPE_CHECKING:
    from planner.api import Optima, Result, plan
    from planner.formats.load import load_scene
    from planner.runs.paths import clean_path
    from planner.scene.errors import SceneError
    from planner.scene.model import Scene

__all__ = ["__version__", "plan", "Result", "Optima", "load_scene", "Scene", "SceneError",
           "clean_path"]

_LAZY = {
    "plan": "planner.api",
    "Result": "planner.api",
    "Optima": "planner.api",
    "load_scene": "planner.formats.load",
    "Scene": "planner.scene.model",
    "SceneError": "planner.scene.errors",
    "clean_path": "planner.runs.paths",
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'planner' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # the next access is a plain module attribute
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
