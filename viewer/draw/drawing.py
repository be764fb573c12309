"""Scene nodes of one session: created once per scene, then updated in place.

Why this shape: viser re-sends a whole node when it is re-added (about 1 ms for 2000 segments)
but only the changed props when a handle is assigned (about 0.2 ms), and many small nodes do not
scale. So every layer is a handful of nodes (all ant tours are ONE line-segments node), built
when the scene changes and afterwards only assigned. Only the session's worker thread calls
into a ``Drawing`` (viser does not lock concurrent writes to one handle).

The field lives in the z = 0 plane; flat layers are lifted by small, distinct heights so they
never z-fight with the ground or with each other.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from viewer.draw import colors, labels
from viewer.draw.primitives import (
    dash_segments,
    lift,
    pheromone_bars,
    pheromone_points,
    polygon_edges,
    polyline_segments,
    set_cloud,
    tour_segments,
    walked_segments,
)

ROOT = "/antlink"

# Layer name -> label shown on its checkbox. Order is the order of the checkboxes.
LAYERS: dict[str, str] = {
    "obstacles": "obstacles",
    "links": "free link lines",
    "labels": "V labels",
    "graph": "midpoint graph",
    "cells": "convex cells",
    "visibility": "visibility graph / global optimum",
    "dijkstra": "Dijkstra (N/M, tree, initial path)",
    "ants": "ant tours",
    "pheromone": "pheromone",
    "best": "best path",
    "corridor": "corridor optimum (ghost, once revealed)",
    "corridors": "competing corridors (K > 1)",
}
HIDDEN_UNTIL_REVEALED = frozenset({"corridor", "visibility/path"})
"""Nodes that give the answer away: shown only after "Reveal optimum"."""
DEFAULT_HIDDEN = frozenset({"cells", "visibility", "graph"})
WALL_HEIGHT = 0.03
"""Obstacle height in field extents; labels float just above it so walls never hide them."""
BAR_HEIGHT = 0.12
"""Tallest pheromone bar, in field extents."""
MAX_AUTO_LABELS = 80
"""Scenes with more link lines start with their V labels hidden."""


def _seg_colors(n: int, rgb: colors.Rgb) -> np.ndarray:
    return np.broadcast_to(np.asarray(rgb, dtype=np.uint8), (n, 2, 3)).copy()


class Drawing:
    """All scene nodes of one session, under ``/antlink`` of one viser ``SceneApi``.

    ``api`` is ``server.scene`` for a shared session or ``client.scene`` for a per-tab one;
    nothing here cares which.
    """

    def __init__(self, api: Any) -> None:
        self.api = api
        self.visible: dict[str, bool] = {k: k not in DEFAULT_HIDDEN for k in LAYERS}
        self.layers: dict[str, list[Any]] = {k: [] for k in LAYERS}
        self.layer_keys: dict[str, list[str]] = {k: [] for k in LAYERS}
        self.nodes: dict[str, Any] = {}
        self.unit = 1.0
        self.marker = 1.0  # marker scale (<= 1) for dense scenes
        self.bounds = (0.0, 0.0, 1.0, 1.0)
        self.gizmos: dict[str, Any] = {}
        self._const_colors: dict[str, colors.Rgb] = {}
        self._labels_chosen = False  # the user toggled the labels layer: respect their choice
        self.revealed = False
        self.wall = 0.0
        self.dist_labels: list[Any] = []
        self._settled: set[int] = set()

    # ------------------------------------------------------------------ helpers
    def _add(self, layer: str | None, key: str, handle: Any) -> Any:
        self.nodes[key] = handle
        if layer is not None:
            self.layers[layer].append(handle)
            self.layer_keys[layer].append(key)
            handle.visible = self._shown(layer, key)
        return handle

    def _shown(self, layer: str, key: str) -> bool:
        return self.visible[layer] and (self.revealed or key not in HIDDEN_UNTIL_REVEALED)

    def set_revealed(self, revealed: bool) -> None:
        """Show or hide the optima's ghosts (their layers' checkboxes still apply)."""
        self.revealed = bool(revealed)
        route = getattr(self, "route", None)  # its global optimum is computed when revealed
        if self.revealed and route is not None and route.global_opt is not None:
            self.set_segments("visibility/path", polyline_segments(route.global_opt.path),
                              colors.GLOBAL_OPT, 1.6 * self.unit)
        for key in HIDDEN_UNTIL_REVEALED:
            layer = "corridor" if key == "corridor" else "visibility"
            if key in self.nodes:
                self.nodes[key].visible = self._shown(layer, key)

    def _segments(self, layer: str | None, key: str, segs: np.ndarray, rgb: colors.Rgb,
                  z: float, px: float) -> Any:
        segs = np.asarray(segs, dtype=np.float64).reshape(-1, 2, 2)
        self._const_colors[key] = rgb
        return self._add(layer, key, self.api.add_line_segments(
            f"{ROOT}/{key}", lift(segs, z), _seg_colors(len(segs), rgb),
            thickness=px, thickness_units="screen"))

    def set_segments(self, key: str, segs: np.ndarray, rgb: colors.Rgb | np.ndarray,
                     z: float) -> None:
        """Replace the segments of an existing line-segments node in place."""
        segs = np.asarray(segs, dtype=np.float64).reshape(-1, 2, 2)
        handle = self.nodes[key]
        n_before = len(handle.points)
        handle.points = lift(segs, z)
        if isinstance(rgb, tuple):
            # A constant colour only needs sending when it or the segment count changes.
            if n_before != len(segs) or self._const_colors.get(key) != rgb:
                handle.colors = _seg_colors(len(segs), rgb)
                self._const_colors[key] = rgb
        else:
            handle.colors = np.asarray(rgb, dtype=np.uint8).reshape(len(segs), 2, 3)
            self._const_colors.pop(key, None)

    # ------------------------------------------------------------------ static scene
    def build_scene(self, scene: Any, free_space: Any, keep: bool = False) -> bool:
        """(Re)create every node for a scene (True); with ``keep`` (an edit: same field) only
        redraw what the obstacles change (:mod:`viewer.draw.redraw`; False)."""
        import trimesh  # ~0.5 s to import (it pulls in scipy): at the first drawing, not at start

        from viewer.draw import redraw as edit_redraw  # (it imports this module)
        if (keep and self.nodes and tuple(float(v) for v in scene.bounds) == self.bounds
                and edit_redraw.update_obstacles(self, scene, free_space)):
            return False
        if self.nodes:
            self.api.remove_by_name(ROOT)
        self.layers = {k: [] for k in LAYERS}
        self.layer_keys = {k: [] for k in LAYERS}
        self.nodes = {}
        self.gizmos = {}
        self._const_colors = {}
        xmin, ymin, xmax, ymax = (float(v) for v in scene.bounds)
        self.bounds = (xmin, ymin, xmax, ymax)
        extent = max(xmax - xmin, ymax - ymin)
        u = extent / 200.0
        self.unit = u
        api = self.api

        # Ground: a quad slightly below z=0, and a dark border around the field.
        ground_v = np.array([[xmin, ymin, -0.05 * u], [xmax, ymin, -0.05 * u],
                             [xmax, ymax, -0.05 * u], [xmin, ymax, -0.05 * u]], np.float32)
        self._add(None, "ground", api.add_mesh_simple(
            f"{ROOT}/ground", ground_v, np.array([[0, 1, 2], [0, 2, 3]], np.uint32),
            color=colors.GROUND, side="double", cast_shadow=False))
        corners = np.array([[xmin, ymin], [xmax, ymin], [xmax, ymax], [xmin, ymax], [xmin, ymin]])
        self._segments(None, "border", polyline_segments(corners), colors.BORDER, 0.1 * u, 2.0)

        # Obstacles extruded from their shapely polygons. Low: thin walls (maze, concave) of
        # the 3D view's height would hide the links, labels and T behind them.
        height = WALL_HEIGHT * extent
        self.wall = height
        self._obstacles = tuple(scene.obstacles)
        for i, poly in enumerate(scene.obstacles):
            mesh = trimesh.creation.extrude_polygon(poly, height)
            self._add("obstacles", f"obstacles/{i}", api.add_mesh_simple(
                f"{ROOT}/obstacles/{i}", np.asarray(mesh.vertices, np.float32),
                np.asarray(mesh.faces, np.uint32), color=colors.OBSTACLE, flat_shading=True))

        # Free link lines, dashed, with their midpoints and V labels.
        links = np.asarray(free_space.links, dtype=np.float64).reshape(-1, 2, 2)
        mids = np.asarray(free_space.midpoints, dtype=np.float64).reshape(-1, 2)
        # Markers must stay smaller than the gaps between links: on a dense scene (forest)
        # field-sized markers would bury it. Cap them by the median link length.
        self.marker = self._marker(links)
        mk = self.marker * u
        self._segments("links", "links", dash_segments(links, 2.5 * u, 1.8 * u),
                       colors.LINK, 0.4 * u, 2.0)
        self._add("links", "midpoints", api.add_point_cloud(
            f"{ROOT}/midpoints", lift(mids, 1.2 * mk + 0.1 * u), colors.MIDPOINT,
            point_size=2.2 * mk, point_shape="circle", precision="float32"))
        self.label_points = np.zeros((0, 2))  # where the V label nodes are (none yet)
        if not self._labels_chosen:  # hundreds of labels hide a scene: opt in there
            self.visible["labels"] = len(mids) <= MAX_AUTO_LABELS
        labels.set_label_target(self, mids)  # made when first shown

        # Optional layers: convex cells (outlines) and the visibility graph (filled per route).
        self._segments("cells", "cells", polygon_edges(getattr(free_space, "cells", ())),
                       colors.CELL_EDGE, 0.2 * u, 1.5)
        self._segments("visibility", "visibility/edges", np.zeros((0, 2, 2)),
                       colors.VISIBILITY, 0.25 * u, 1.0)
        self._segments("visibility", "visibility/path", np.zeros((0, 2, 2)),
                       colors.GLOBAL_OPT, 1.6 * u, 3.0)

        # Route layers (filled by set_route / set_dijkstra).
        self._segments("graph", "graph", np.zeros((0, 2, 2)), colors.GRAPH_EDGE, 0.5 * u, 1.0)
        self._segments("dijkstra", "dijkstra/tree", np.zeros((0, 2, 2)),
                       colors.DIJKSTRA_TREE, 0.7 * u, 3.0)
        self._segments("dijkstra", "dijkstra/path", np.zeros((0, 2, 2)),
                       colors.INITIAL_PATH, 1.1 * u, 4.0)
        self._add("dijkstra", "dijkstra/nodes", api.add_point_cloud(
            f"{ROOT}/dijkstra/nodes", np.zeros((0, 3), np.float32), colors.DIJKSTRA_N,
            point_size=2.4 * mk, point_shape="circle", precision="float32"))
        self._segments("corridor", "corridor", np.zeros((0, 2, 2)),
                       colors.CORRIDOR_GHOST, 1.0 * u, 9.0)

        # Colony layers (filled by set_snapshot).
        self._segments("ants", "ants", np.zeros((0, 2, 2)), colors.ANT_LONG, 0.9 * u, 1.0)
        self._add("pheromone", "pheromone", api.add_point_cloud(
            f"{ROOT}/pheromone", np.zeros((0, 3), np.float32), colors.ANT_SHORT,
            point_size=1.6 * mk, point_shape="circle", precision="float32"))
        self._add("ants", "ant_heads", api.add_point_cloud(
            f"{ROOT}/ant_heads", np.zeros((0, 3), np.float32), colors.ANT_SHORT,
            point_size=2.4 * mk, point_shape="circle", precision="float32"))
        # Pheromone bars: one vertical segment per candidate point, as tall as its pheromone
        # (the third dimension put to use; from above, the 2D view, they are the dots' colours).
        self._add("pheromone", "pheromone/bars", api.add_line_segments(
            f"{ROOT}/pheromone_bars", np.zeros((0, 2, 3), np.float32),
            np.zeros((0, 2, 3), np.uint8), thickness=4.0, thickness_units="screen"))
        self._segments("best", "best", np.zeros((0, 2, 2)), colors.BEST_PATH, 1.4 * u, 4.0)
        self._segments(None, "inspect", np.zeros((0, 2, 2)), colors.DIJKSTRA_CURRENT, 1.5 * u,
                       7.0)
        # Colony B of a race: its tours and best path in cool colours, beside A's warm ones.
        self._segments("ants", "ants_b", np.zeros((0, 2, 2)), colors.RACE_B_ITER, 0.95 * u, 1.0)
        self._segments("best", "best_b", np.zeros((0, 2, 2)), colors.RACE_B, 1.45 * u, 4.0)

        # Start and target: a gizmo held on the ground plane, with a ball and a label.
        limits = ((xmin, xmax), (ymin, ymax), (0.0, 0.0))
        for key, pos, rgb in (("S", scene.start, colors.START), ("T", scene.target, colors.TARGET)):
            g = api.add_transform_controls(
                f"{ROOT}/{key}", scale=0.09 * extent, position=(float(pos[0]), float(pos[1]), 0.0),
                active_axes=(True, True, False), disable_rotations=True,
                translation_limits=limits, depth_test=False)
            self.gizmos[key] = g
            self.nodes[key] = g
            self.nodes[f"{key}/ball"] = api.add_icosphere(
                f"{ROOT}/{key}/ball", radius=2.6 * u, color=rgb, position=(0.0, 0.0, 2.6 * u))
            self.nodes[f"{key}/label"] = api.add_label(
                f"{ROOT}/{key}/label", key, position=(0.0, 0.0, height + 3.0 * u),
                anchor="bottom-center")
        return True

    def _marker(self, links: np.ndarray) -> float:
        """Marker scale: markers stay smaller than the gaps between links (dense scenes)."""
        if not len(links):
            return 1.0
        med = float(np.median(np.hypot(*(links[:, 1] - links[:, 0]).T)))
        return min(1.0, max(med, 1e-9) / (20.0 * self.unit))

    def set_visibility_edges(self, edges: np.ndarray) -> None:
        """Draw the visibility graph's corner-to-corner edges (a per-scene layer)."""
        self.set_segments("visibility/edges", edges, colors.VISIBILITY, 0.25 * self.unit)

    def set_route(self, route: Any, revealed: bool | None = None) -> None:
        """Draw what depends on S/T but not on the animation: graph, optima."""
        if revealed is not None:
            self.set_revealed(revealed)
        u = self.unit
        g = route.graph
        pts = np.asarray(g.points, dtype=np.float64).reshape(-1, 2)
        edges = np.asarray(g.edges, dtype=np.int64).reshape(-1, 2)
        self.set_segments("graph", pts[edges] if len(edges) else np.zeros((0, 2, 2)),
                          colors.GRAPH_EDGE, 0.5 * u)
        corridor = route.corridor.path if route.corridor is not None else None
        self.set_segments("corridor", polyline_segments(corridor), colors.CORRIDOR_GHOST, 1.0 * u)
        self.route = route  # the global optimum (seconds on big scenes) only once revealed
        glob = route.global_opt.path if self.revealed and route.global_opt is not None else None
        self.set_segments("visibility/path", polyline_segments(glob), colors.GLOBAL_OPT, 1.6 * u)
        labels.set_distance_labels(self, pts)
        self.clear_colony()

    def set_dijkstra(self, route: Any, step: Any | None, finished: bool) -> None:
        """Colour the midpoint-graph nodes by Dijkstra's sets after ``step``.

        N (tentative) pale blue, M (settled) navy, the node just moved gold, the predecessor
        tree of M; once ``finished`` only the initial path (the tree would look like ant
        tours under the colony).
        """
        u = self.unit
        g = route.graph
        pts = np.asarray(g.points, dtype=np.float64).reshape(-1, 2)
        cols = np.broadcast_to(np.asarray(colors.DIJKSTRA_N, np.uint8), (len(pts), 3)).copy()
        tree = np.zeros((0, 2, 2))
        self._settled = set() if step is None else {int(i) for i in step.order}
        if step is not None:
            order = [int(i) for i in step.order]
            cols[order] = colors.DIJKSTRA_M_DONE if finished else colors.DIJKSTRA_M
            if not finished:
                cols[int(step.settled)] = colors.DIJKSTRA_CURRENT
            pred = list(step.pred)
            pairs = [(pred[i], i) for i in order if 0 <= int(pred[i]) < len(pts)]
            if pairs:
                idx = np.asarray(pairs, dtype=np.int64)
                tree = pts[idx]
        # Raised by their radius: camera-facing discs half under the ground read as domes.
        set_cloud(self.nodes["dijkstra/nodes"], lift(pts, 1.3 * self.marker * u), cols)
        if finished:
            tree = np.zeros((0, 2, 2))
        self.set_segments("dijkstra/tree", tree, colors.DIJKSTRA_TREE, 0.7 * u)
        labels.show_distances(self, step, finished)
        path = route.dijkstra.path if finished and route.dijkstra.reachable else None
        self.set_segments("dijkstra/path", polyline_segments(path), colors.INITIAL_PATH, 1.1 * u)

    # ------------------------------------------------------------------ per iteration
    def clear_colony(self) -> None:
        """Empty the colony layers (new route, reset, or no path)."""
        u = self.unit
        self.set_segments("ants", np.zeros((0, 2, 2)), colors.ANT_LONG, 0.9 * u)
        self.set_segments("best", np.zeros((0, 2, 2)), colors.BEST_PATH, 1.4 * u)
        self.set_segments("ants_b", np.zeros((0, 2, 2)), colors.RACE_B_ITER, 0.95 * u)
        self.set_segments("best_b", np.zeros((0, 2, 2)), colors.RACE_B, 1.45 * u)
        set_cloud(self.nodes["pheromone"], np.zeros((0, 3), np.float32),
                  np.zeros((0, 3), np.uint8))
        bars = self.nodes["pheromone/bars"]
        bars.points = np.zeros((0, 2, 3), np.float32)
        bars.colors = np.zeros((0, 2, 3), np.uint8)

    def set_snapshot(self, snap: Any, portals: np.ndarray, snap_b: Any = None
                     ) -> tuple[float, float]:
        """Draw one colony iteration (and colony B's in a race); returns the pheromone
        (min, max) of colony A for the colour bar."""
        u = self.unit
        segs, seg_cols = tour_segments(snap, colors.ANT_SHORT, colors.ANT_LONG)
        self.set_segments("ants", segs, seg_cols, 0.9 * u)
        self.set_segments("best", polyline_segments(snap.best_path), colors.BEST_PATH, 1.4 * u)
        if snap_b is not None:
            segs, seg_cols = tour_segments(snap_b, colors.RACE_B, colors.RACE_B_ITER)
            self.set_segments("ants_b", segs, seg_cols, 0.95 * u)
            self.set_segments("best_b", polyline_segments(snap_b.best_path), colors.RACE_B,
                              1.45 * u)
        else:
            self.set_segments("ants_b", np.zeros((0, 2, 2)), colors.RACE_B_ITER, 0.95 * u)
            self.set_segments("best_b", np.zeros((0, 2, 2)), colors.RACE_B, 1.45 * u)
        pts, values = pheromone_points(snap, portals)
        if len(values):
            vlo, vhi = float(values.min()), float(values.max())
            norm = (values - vlo) / (vhi - vlo) if vhi > vlo else np.full_like(values, 0.5)
        else:
            vlo = vhi = 0.0
            norm = values
        heat = colors.heat(norm)
        set_cloud(self.nodes["pheromone"], lift(pts, 1.2 * u), heat)
        bars = self.nodes["pheromone/bars"]
        bars.points = pheromone_bars(pts, norm, 1.2 * u, BAR_HEIGHT * 200.0 * u)
        bars.colors = np.repeat(heat[:, None, :], 2, axis=1)
        return vlo, vhi

    def set_walk(self, snap: Any, fraction: float) -> None:
        """Ants part-way along this iteration's tours (slow speeds): each ant has walked
        ``fraction`` of its own tour; the pheromone is not touched until they arrive."""
        u = self.unit
        segs, heads = walked_segments(np.asarray(snap.tours, dtype=np.float64), fraction)
        _, cols = tour_segments(snap, colors.ANT_SHORT, colors.ANT_LONG)
        self.set_segments("ants", segs, cols if len(cols) == len(segs) else colors.ANT_SHORT,
                          0.9 * u)
        head_cols = np.broadcast_to(np.asarray(colors.ANT_SHORT, np.uint8), (len(heads), 3))
        set_cloud(self.nodes["ant_heads"], lift(heads, 1.0 * u), head_cols.copy())

    def clear_walk(self) -> None:
        """No ant heads (the ants have arrived)."""
        if len(self.nodes["ant_heads"].points):
            set_cloud(self.nodes["ant_heads"], np.zeros((0, 3), np.float32),
                      np.zeros((0, 3), np.uint8))

    def set_inspected(self, link: np.ndarray | None) -> None:
        """Highlight the link of the probability inspector (None: none)."""
        segs = np.zeros((0, 2, 2)) if link is None else np.asarray(link).reshape(1, 2, 2)
        if len(self.nodes["inspect"].points) or len(segs):
            self.set_segments("inspect", segs, colors.DIJKSTRA_CURRENT, 1.5 * self.unit)

    # ------------------------------------------------------------------ misc
    def set_layer(self, layer: str, visible: bool) -> None:
        """Show or hide every node of a layer (remembered across scene rebuilds)."""
        self.visible[layer] = bool(visible)
        if layer == "labels":
            self._labels_chosen = True
            if visible:
                labels.sync_labels(self)
        for key in self.layer_keys.get(layer, []):
            self.nodes[key].visible = self._shown(layer, key)

    def set_endpoint(self, key: str, pos: Sequence[float], valid: bool = True) -> None:
        """Move the S/T gizmo (does not fire its callbacks) and colour its ball."""
        self.gizmos[key].position = (float(pos[0]), float(pos[1]), 0.0)
        self.mark_endpoint(key, valid)

    def mark_endpoint(self, key: str, valid: bool) -> None:
        """Colour the S/T ball: its own colour when valid, magenta while invalid."""
        rgb = (colors.START if key == "S" else colors.TARGET) if valid else colors.INVALID
        self.nodes[f"{key}/ball"].color = rgb


__all__ = ["Drawing", "LAYERS", "ROOT", "dash_segments", "lift", "pheromone_points",
           "polyline_segments"]
