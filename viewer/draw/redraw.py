"""Redrawing a scene after an edit without re-adding its nodes (``Drawing.build_scene(keep=True)``).

An edit changes the obstacles, the link lines, their midpoints and labels and the cells; the
ground, the border, the S/T gizmos and every route and colony node stay. Re-adding all of a
scene's nodes costs about 0.1 s on the paper scene (viser validates every prop of a new node),
so an edit only replaces the meshes of obstacles that changed and assigns the rest in place.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import shapely

from viewer.draw import colors
from viewer.draw.drawing import MAX_AUTO_LABELS, ROOT
from viewer.draw.labels import set_label_target
from viewer.draw.primitives import dash_segments, lift, polygon_edges


def update_obstacles(d: Any, scene: Any, free_space: Any) -> bool:
    """Redraw what depends on the obstacles of ``d`` (a Drawing) in place; True when done."""
    u, api = d.unit, d.api
    links = np.asarray(free_space.links, dtype=np.float64).reshape(-1, 2, 2)
    mids = np.asarray(free_space.midpoints, dtype=np.float64).reshape(-1, 2)
    marker = d._marker(links)
    if marker != d.marker:  # the markers' sizes follow the links' median length
        d.marker = marker
        for key, size in (("midpoints", 2.2), ("dijkstra/nodes", 2.4), ("pheromone", 1.6),
                          ("ant_heads", 2.4)):
            d.nodes[key].point_size = size * marker * u
    old, new = getattr(d, "_obstacles", ()), tuple(scene.obstacles)
    # Meshes are kept by shape, not by index: deleting obstacle 5 of 120 renumbers the 115
    # after it but re-extrudes none of them. New meshes get fresh node names, so a kept mesh
    # never shares a name with a new one.
    pool: dict[bytes, list[Any]] = {}
    held = getattr(d, "_obstacle_keys", None)  # (the obstacles, their keys) of the last edit
    old_keys = held[1] if held is not None and held[0] is old else _shape_keys(old)
    new_keys = _shape_keys(new)
    for i, shape in enumerate(old_keys):
        handle = d.nodes.pop(f"obstacles/{i}", None)
        if handle is not None:
            pool.setdefault(shape, []).append(handle)
    import trimesh  # lazily, as in viewer.drawing (imported by the first drawing already)

    for i, poly in enumerate(new):
        key = f"obstacles/{i}"
        kept = pool.get(new_keys[i])
        if kept:
            d.nodes[key] = kept.pop()
            continue
        mesh = trimesh.creation.extrude_polygon(poly, d.wall)
        d.mesh_serial = getattr(d, "mesh_serial", 0) + 1
        d.nodes[key] = api.add_mesh_simple(
            f"{ROOT}/obstacles/e{d.mesh_serial}", np.asarray(mesh.vertices, np.float32),
            np.asarray(mesh.faces, np.uint32), color=colors.OBSTACLE, flat_shading=True,
            visible=d._shown("obstacles", key))
    for handles in pool.values():
        for handle in handles:
            handle.remove()
    d._obstacles, d._obstacle_keys = new, (new, new_keys)
    _relist(d, "obstacles", [f"obstacles/{i}" for i in range(len(new))])
    mk = d.marker * u
    d.set_segments("links", dash_segments(links, 2.5 * u, 1.8 * u), colors.LINK, 0.4 * u)
    d.nodes["midpoints"].points = lift(mids, 1.2 * mk + 0.1 * u)
    was = d._shown("labels", "labels")
    if not d._labels_chosen:
        d.visible["labels"] = len(mids) <= MAX_AUTO_LABELS
    set_label_target(d, mids)  # moved now only while shown (viewer.draw.labels)
    shown = d._shown("labels", "labels")
    if shown != was:
        for h in d.layers["labels"]:
            h.visible = shown
    d.set_segments("cells", polygon_edges(getattr(free_space, "cells", ())),
                   colors.CELL_EDGE, 0.2 * u)
    d.set_segments("visibility/edges", np.zeros((0, 2, 2)), colors.VISIBILITY, 0.25 * u)
    return True


def _shape_keys(polys: tuple) -> list[bytes]:
    """Each polygon's WKB: equal bytes, equal shape (one vectorised call for all)."""
    return shapely.to_wkb(np.array(polys, dtype=object)).tolist() if polys else []


def _relist(d: Any, layer: str, keys: list[str]) -> None:
    """A layer's nodes are now ``keys`` (after nodes of it were added or removed)."""
    d.layer_keys[layer] = keys
    d.layers[layer] = [d.nodes[k] for k in keys]
