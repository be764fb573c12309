"""The convex free cells: faces of the arrangement of walls, obstacle rings and link lines.

``decompose`` nodes every line and polygonizes (forest: ~8 ms of an edit's link build). After
an edit most cells are still faces of the new arrangement, so ``decompose_again`` redoes only
a region around what changed, with the same result:

* an old cell whose closure meets no changed line (a link added or gone, a ring of an obstacle
  added, moved or deleted) is a face of the new arrangement: every line bounding it is still
  there and no new line touches it, so no new node lies on its boundary either;
* the rest of the free space lies in ``R``, the union of the other old cells and of the
  changed obstacles' old and new shapes. Every face inside ``R`` is bounded by lines that
  meet ``R``'s closure, so polygonizing just those lines gives the faces inside ``R`` exactly
  (faces of that smaller arrangement outside ``R`` are dropped: ``R``'s boundary consists of
  lines of the new arrangement, so no face straddles it).

The cells are normalised and sorted the same way in both, so the tuples are equal
(``tests/test_incremental.py`` checks it over random edit chains).
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Polygon

from planner.freespace.linkmemo import segment_keys
from planner.scene.model import Scene

Cells = tuple[Polygon, ...]


def decompose(scene: Scene, links: np.ndarray) -> Cells:
    """The free cells cut by obstacle edges, walls and link lines (shapely polygonize)."""
    return _ordered(_faces(scene, _lines(scene, links)))


def decompose_again(scene: Scene, links: np.ndarray, base: tuple[np.ndarray, Cells],
                    changed: list[Polygon], tol: float) -> Cells:
    """``decompose(scene, links)`` from the cells ``base`` = (links, cells) of a scene that
    differs from this one in the obstacles ``changed`` (old and new shapes) and in links."""
    b_links, b_cells = base
    keys, b_keys = segment_keys(links), segment_keys(b_links)
    moved = np.concatenate([links[~np.isin(keys, b_keys)].reshape(-1, 2, 2),
                            b_links[~np.isin(b_keys, keys)].reshape(-1, 2, 2)])
    dirty = list(shapely.linestrings(moved)) if len(moved) else []
    if changed:
        dirty += list(shapely.get_rings(np.asarray(changed, dtype=object)))
    if not dirty:
        return b_cells
    cells = np.asarray(b_cells, dtype=object)
    # Within tol, not only touching: a margin only makes the region bigger, never wrong.
    _, hit = shapely.STRtree(cells).query(np.asarray(dirty, dtype=object),
                                          predicate="dwithin", distance=tol)
    touched = np.zeros(len(cells), dtype=bool)
    touched[hit] = True
    region = shapely.union_all(np.concatenate([cells[touched],
                                               np.asarray(changed, dtype=object)]))
    lines = _lines(scene, links)
    near = shapely.STRtree(lines).query(region, predicate="intersects") \
        if not region.is_empty else np.zeros(0, dtype=int)
    faces = _faces(scene, lines[np.sort(near)])
    if len(faces):
        shapely.prepare(region)
        faces = faces[shapely.covered_by(shapely.point_on_surface(faces), region)]
    return _ordered(np.concatenate([cells[~touched], faces]))


def _lines(scene: Scene, links: np.ndarray) -> np.ndarray:
    """The field's boundary, every obstacle ring and every link, as line geometries."""
    lines = [np.array([scene.field.exterior], dtype=object)]
    if scene.obstacles:
        lines.append(shapely.get_rings(np.asarray(scene.obstacles, dtype=object)))
    if len(links):
        lines.append(shapely.linestrings(links))
    return np.concatenate(lines)


def _faces(scene: Scene, lines: np.ndarray) -> np.ndarray:
    """The faces of the lines' arrangement outside every obstacle, normalised."""
    if not len(lines):
        return np.zeros(0, dtype=object)
    noded = shapely.unary_union(lines)
    faces = shapely.get_parts(shapely.polygonize(shapely.get_parts(noded)))
    keep = np.ones(len(faces), dtype=bool)
    if scene.obstacles and len(faces):
        reps = shapely.point_on_surface(faces)
        inside, _ = shapely.STRtree(scene.obstacles).query(reps, predicate="covered_by")
        keep[inside] = False
    return shapely.normalize(faces[keep])


def _ordered(cells: np.ndarray) -> Cells:
    """Cells sorted by their centroids (y, then x, rounded: a deterministic order)."""
    cxy = shapely.get_coordinates(shapely.centroid(cells)).tolist() if len(cells) else []
    order = sorted(range(len(cells)), key=lambda i: (round(cxy[i][1], 9), round(cxy[i][0], 9)))
    return tuple(cells[order].tolist()) if len(cells) else ()
