"""The obstacle meshes of a drawing: each polygon extruded, made once, kept across edits by
shape.

Low walls (:data:`~viewer.draw.layers.WALL_HEIGHT`): thin walls (maze, concave) of the 3D
view's height would hide the links, labels and T behind them. An edit replaces only the
meshes of obstacles that changed: re-adding all of a scene's nodes costs about 0.1 s on the
paper scene (viser validates every prop of a new node).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import shapely

from viewer.draw import colors
from viewer.draw.layers import Visibility, node_name
from viewer.draw.nodes import NodeGroup

LAYER = "obstacles"


def _shape_keys(polys: tuple) -> list[bytes]:
    """Each polygon's WKB: equal bytes, equal shape (one vectorised call for all)."""
    return shapely.to_wkb(np.array(polys, dtype=object)).tolist() if polys else []


class ObstacleMeshes:
    """``obstacles/0 ..`` under ``/antlink`` of ``api``, in the "obstacles" layer."""

    def __init__(self, api: Any, visibility: Visibility) -> None:
        self.group = NodeGroup(api, visibility)
        self.height = 0.0
        self.polygons: tuple = ()
        self._shapes: tuple[tuple, list[bytes]] | None = None  # (polygons, their WKB)
        self._serial = 0  # an edit's new meshes get fresh names: e1, e2, ... per drawing

    @property
    def meshes(self) -> list[Any]:
        """The mesh handles, obstacle by obstacle (what edit mode makes draggable)."""
        return [self.group[k] for k in self.group]

    def build(self, polygons: Any, height: float) -> None:
        """A new scene (its nodes already removed with the whole tree): one mesh per polygon,
        ``height`` high."""
        import trimesh  # ~0.5 s to import (it pulls in scipy): at the first drawing, not at start

        self.group.forget()
        self.height = height
        self.polygons = tuple(polygons)
        self._shapes = None
        for i, poly in enumerate(self.polygons):
            mesh = trimesh.creation.extrude_polygon(poly, height)
            self.group.add(LAYER, f"{LAYER}/{i}", self.group.api.add_mesh_simple(
                node_name(f"{LAYER}/{i}"), np.asarray(mesh.vertices, np.float32),
                np.asarray(mesh.faces, np.uint32), color=colors.OBSTACLE, flat_shading=True))

    def update(self, polygons: Any) -> None:
        """The scene's obstacles are now ``polygons`` (an edit): keep the meshes of shapes
        that stay, extrude the new ones, remove the rest."""
        group = self.group
        old, new = self.polygons, tuple(polygons)
        # Meshes are kept by shape, not by index: deleting obstacle 5 of 120 renumbers the 115
        # after it but re-extrudes none of them. New meshes get fresh node names, so a kept
        # mesh never shares a name with a new one.
        pool: dict[bytes, list[Any]] = {}
        held = self._shapes
        old_keys = held[1] if held is not None and held[0] is old else _shape_keys(old)
        new_keys = _shape_keys(new)
        for i, shape in enumerate(old_keys):
            key = f"{LAYER}/{i}"
            if key in group:
                pool.setdefault(shape, []).append(group.pop(key))
        import trimesh  # lazily, as in build (imported by the first drawing already)

        for i, poly in enumerate(new):
            key = f"{LAYER}/{i}"
            kept = pool.get(new_keys[i])
            if kept:
                group.keep(LAYER, key, kept.pop())
                continue
            mesh = trimesh.creation.extrude_polygon(poly, self.height)
            self._serial += 1
            group.keep(LAYER, key, group.api.add_mesh_simple(
                node_name(f"{LAYER}/e{self._serial}"), np.asarray(mesh.vertices, np.float32),
                np.asarray(mesh.faces, np.uint32), color=colors.OBSTACLE, flat_shading=True,
                visible=group.visibility.shown(LAYER, key)))
        for handles in pool.values():
            for handle in handles:
                handle.remove()
        self.polygons, self._shapes = new, (new, new_keys)
