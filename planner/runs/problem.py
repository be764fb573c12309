"""Scenes and their free spaces, built once per process and shared.

Building the free space of a big scene takes seconds (forest: about 1-3 s) and every tab of a
class opens the same scenes, so the viewer's sessions share one immutable Scene/FreeSpace per
scene. Keys are scene *names* (the viewer only offers the shipped scenes) or, for a Scene
object, its content (its JSON form), never ``id()``: an edited scene must not reuse the
entry of a freed one.
"""

from __future__ import annotations

import hashlib
import json
import logging
import threading
from dataclasses import dataclass

import numpy as np
import shapely

from planner.formats.load import list_scenes, load_scene
from planner.freespace.build import FreeSpace
from planner.runs.pipeline import free_space_for
from planner.scene.model import Scene

log = logging.getLogger("antlink")

MAX_CACHED = 16
"""Problems kept; beyond it the cache starts afresh (the shipped scenes are 8)."""


@dataclass(frozen=True)
class Problem:
    """A scene and its MAKLINK free space (both immutable). ``scene.start``/``target`` are
    those of the first scene that built it: a query brings its own S and T. The free space
    is ``planner.runs.pipeline.free_space_for(scene)``, built on
    ``planner.scene.cspace.configuration_scene(scene)`` (the same object for radius 0):
    ``free_space.scene`` is the configuration scene, ``scene`` the user's."""

    scene: Scene
    free_space: FreeSpace


_CACHE: dict[str, Problem] = {}
_LOCK = threading.Lock()


def _key(scene: Scene | str) -> str:
    if isinstance(scene, str):
        return "name:" + scene
    # The content, S and T left out (a query, not the problem: the free space does not depend
    # on them): the obstacles as WKB (every coordinate's bits, holes too), hashed; a JSON
    # form of forest cost ~2.5 ms an edit.
    h = hashlib.blake2b(json.dumps([scene.name, scene.description, list(scene.bounds),
                                    scene.links, scene.radius]).encode(), digest_size=20)
    if scene.obstacles:
        for wkb in shapely.to_wkb(np.asarray(scene.obstacles, dtype=object)).tolist():
            h.update(len(wkb).to_bytes(8, "little"))
            h.update(wkb)
    return "scene:" + h.hexdigest()


def problem_for(scene: Scene | str, base: Problem | None = None) -> Problem:
    """The shared Problem for a scene name (loaded from ``scenes/``) or a Scene.

    ``base``: the Problem of the scene this one was edited from (an obstacle added, moved or
    deleted, a vertex moved). Its free space lends the link build the answers the edit cannot
    have changed (``planner.freespace.linkmemo``), so only the links around the edit cost time; the
    result equals ``problem_for(scene)`` built from scratch.

    Raises:
        SceneError: for an unknown or invalid scene.
    """
    key = _key(scene)
    with _LOCK:
        hit = _CACHE.get(key)
    if hit is not None:
        return hit
    loaded = load_scene(scene) if isinstance(scene, str) else scene
    content = _key(loaded) if isinstance(scene, str) else key
    with _LOCK:
        hit = _CACHE.get(content)  # the same scene reached by name and by object
    if hit is None:
        # the pipeline's scene -> configuration scene -> free space step (planner/pipeline)
        hit = Problem(loaded, free_space_for(
            loaded, base=base.free_space if base is not None else None))
    with _LOCK:
        if len(_CACHE) >= 2 * MAX_CACHED:
            _CACHE.clear()
        hit = _CACHE.setdefault(content, hit)
        _CACHE.setdefault(key, hit)
        return hit


def scene_names() -> list[str]:
    """Names of the shipped scenes (file stems), for a scene picker."""
    try:
        return [p.stem for p in list_scenes()]
    except Exception:  # a broken install must not stop a front end
        log.exception("listing scenes failed")
        return []
