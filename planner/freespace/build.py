"""The MAKLINK free-space model: free link lines, the convex cells they cut, the link graph.

Link lines either come from the scene file (the paper's hand-drawn 20) or are built:
shortest candidates first (obstacle vertex to obstacle vertex, and vertex to the foot of its
perpendicular on each wall), each kept only if it crosses no obstacle and no kept line; then the
lines that are not needed are pruned, longest first: a line may go if, at both of its ends, no
free angle then exceeds 180 degrees. With every corner of every cell at most 180 degrees (and
no cell wrapping an obstacle, which the same rule excludes) each cell is convex.

The link lines are built in ``planner.freespace.links`` (candidates, clearance, no crossings) and
pruned in ``planner.freespace.prune`` (the 180-degree rule); this module turns them into cells.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from itertools import combinations

import numpy as np
import shapely
from shapely.geometry import Point, Polygon

from planner.freespace.cells import decompose, decompose_again
from planner.freespace.frame import LocalScene, local_scene
from planner.freespace.linkmemo import LinkMemo
from planner.freespace.links import automatic_links
from planner.freespace.rings import ring_points
from planner.geometry import frozen
from planner.scene.errors import SceneError
from planner.scene.model import Scene


@dataclass(frozen=True)
class FreeSpace:
    """The free space of a scene cut into convex cells by link lines.

    ``links[k]`` is link line k+1 (end A = lambda 0, end B = lambda 1); ``cell_links[c]`` the
    0-based links on cell c's boundary; ``link_edges`` the link pairs that share a cell. All in
    world coordinates; ``local`` holds the scene in the normalised frame it was built in.
    """

    scene: Scene
    links: np.ndarray
    midpoints: np.ndarray
    cells: tuple[Polygon, ...]
    cell_links: tuple[tuple[int, ...], ...]
    link_cells: tuple[tuple[int, ...], ...]
    link_edges: tuple[tuple[int, int], ...]
    automatic: bool

    cell_tree: shapely.STRtree = field(repr=False, compare=False)
    local: LocalScene = field(repr=False, compare=False)
    # The automatic link build's local answers, for an edited copy of the scene
    # (``build_free_space(edited, base=this)``); None for the file's own links.
    memo: LinkMemo | None = field(default=None, repr=False, compare=False)

    def cells_at(self, point: Sequence[float]) -> tuple[int, ...]:
        """Indices of the cells whose closure holds the point (several on a shared edge)."""
        q = self.local.frame.local(point)
        hits = self.cell_tree.query(Point(q), predicate="dwithin", distance=self.local.tol)
        return tuple(sorted(int(i) for i in hits))


def build_free_space(scene: Scene, base: FreeSpace | None = None) -> FreeSpace:
    """Build link lines (or take the scene's), the convex cells and the link adjacency.

    The work happens in the scene's normalised frame (``planner.freespace.frame``), where too-narrow
    gaps are closed; the results are mapped back to world coordinates. ``base``, the free
    space of a scene this one was edited from, lends the answers its edit cannot have changed
    (``planner.freespace.linkmemo``): the result is the same as without it, only faster.
    """
    loc = local_scene(scene)
    ls = loc.scene
    memo = None
    if ls.links is not None:
        links = np.array(ls.links, dtype=float).reshape(-1, 2, 2)
        automatic = False
    else:
        if base is not None and base.memo is not None:
            memo = base.memo.reuse(loc)
        memo = memo if memo is not None else LinkMemo(loc)
        links = automatic_links(loc, memo)
        automatic = True
    if memo is not None and memo.base_cells is not None:
        cells = decompose_again(ls, links, memo.base_cells, memo.changed, loc.tol)
    else:
        cells = decompose(ls, links)
    if memo is not None:
        memo.cells = (np.array(links), cells)
    bad = _first_non_convex(cells, loc.tol)
    if bad is not None:
        x, y = loc.frame.world(cells[bad].representative_point().coords[0])
        if automatic:  # a bug, not the user's fault: say so plainly
            raise RuntimeError(f"{scene.source}: automatic link lines left a non-convex cell "
                               f"near ({x:g}, {y:g})")
        raise SceneError(f"{scene.source}: the link lines leave a non-convex free cell near "
                         f"({x:g}, {y:g}); add a link line there")
    return _assemble(scene, loc, links, cells, automatic, memo)


def _world_links(scene: Scene, loc: LocalScene, links: np.ndarray) -> np.ndarray:
    """Local link lines in world coordinates, ends exactly on the file's vertices and walls."""
    if scene.links is not None:
        return np.array(scene.links, dtype=float).reshape(-1, 2, 2)
    out = loc.frame.world(links)
    # Every obstacle vertex, local -> world (a later obstacle's wins a tie, as before).
    exact: dict[tuple[float, float], tuple[float, float]] = {}
    if scene.obstacles:
        w = ring_points(scene.obstacles, holes=False)
        exact = dict(zip(map(tuple, loc.frame.local(w).tolist()), map(tuple, w.tolist())))
    flat = out.reshape(-1, 2)
    for i, q in enumerate(links.reshape(-1, 2).tolist()):
        hit = exact.get(tuple(q))
        if hit is not None:
            flat[i] = hit
    xmin, ymin, xmax, ymax = scene.bounds
    lx, ly = links.reshape(-1, 2).T
    lb = loc.scene.bounds
    flat[lx == lb[0], 0], flat[lx == lb[2], 0] = xmin, xmax
    flat[ly == lb[1], 1], flat[ly == lb[3], 1] = ymin, ymax
    return flat.reshape(-1, 2, 2)


def _assemble(scene: Scene, loc: LocalScene, links: np.ndarray, cells: tuple[Polygon, ...],
              automatic: bool, memo: LinkMemo | None = None) -> FreeSpace:
    tol = loc.tol
    mids = links.mean(axis=1) if len(links) else np.zeros((0, 2))
    tree = shapely.STRtree(cells)
    mi, ci = tree.query(shapely.points(mids), predicate="dwithin", distance=tol) \
        if len(mids) else (np.zeros(0, int), np.zeros(0, int))
    found: list[list[int]] = [[] for _ in range(len(links))]
    for m, c in sorted(zip(mi.tolist(), ci.tolist())):
        found[m].append(c)
    link_cells: list[tuple[int, ...]] = []
    for k, hits in enumerate(found):
        if len(hits) != 2:
            raise SceneError(f"{scene.source}: link {k + 1} does not separate two free cells "
                             f"(it borders {len(hits)})")
        link_cells.append(tuple(hits))
    per_cell: list[list[int]] = [[] for _ in cells]
    for k, (a, b) in enumerate(link_cells):
        per_cell[a].append(k)
        per_cell[b].append(k)
    edges = sorted({(i, j) for ks in per_cell for i, j in combinations(sorted(ks), 2)})
    world = _world_links(scene, loc, links)
    wmids = world.mean(axis=1) if len(world) else np.zeros((0, 2))
    wcells = tuple(loc.frame.world_geom(np.array(cells, dtype=object)).tolist()) \
        if cells else ()
    return FreeSpace(scene=scene, links=frozen(world, float), midpoints=frozen(wmids, float),
                     cells=wcells, cell_links=tuple(tuple(ks) for ks in per_cell),
                     link_cells=tuple(link_cells), link_edges=tuple(edges),
                     automatic=automatic, cell_tree=tree, local=loc, memo=memo)


def _first_non_convex(cells: Sequence[Polygon], tol: float) -> int | None:
    """The first cell with a hole or a dent deeper than tol (a vertex that far inside its
    convex hull), or None.

    A depth, not an area: a narrow notch of small area but many tol deep is not convex, and
    the 180-degree rule that builds the links bounds the depth of what it lets through.
    """
    if not cells:
        return None
    arr = np.array(cells, dtype=object)
    hulls = shapely.convex_hull(arr)
    bad = shapely.get_num_interior_rings(arr) > 0
    dented = np.flatnonzero(~bad & (shapely.area(hulls) > shapely.area(arr)))
    if len(dented):
        # Every hull vertex is a cell vertex: the discrete Hausdorff distance is the depth.
        depth = shapely.hausdorff_distance(shapely.get_exterior_ring(arr[dented]),
                                           shapely.boundary(hulls[dented]))
        bad[dented[depth > tol]] = True
    hits = np.flatnonzero(bad)
    return int(hits[0]) if len(hits) else None
