"""Scene nodes of one session: created once per scene, then updated in place.

Why this shape: viser re-sends a whole node when it is re-added (about 1 ms for 2000 segments)
but only the changed props when a handle is assigned (about 0.2 ms), and many small nodes do not
scale. So every layer is a handful of nodes (all ant tours are ONE line-segments node), built
when the scene changes and afterwards only assigned. Only the session's worker thread calls
into a ``Drawing`` (viser does not lock concurrent writes to one handle).

A ``Drawing`` draws the field, the free space, the route and Dijkstra's search itself and owns
the views that keep nodes of their own, as viser's ``ViserUrdf`` does (given the scene API,
they make their nodes under ``/antlink``, keep the handles and update them in place): the
obstacle meshes (:mod:`viewer.draw.obstacles`), the labels (:mod:`viewer.draw.labels`), one
colony layer per race lane (:mod:`viewer.draw.colony`) and the competing corridors
(:mod:`viewer.draw.corridors`). They share one :class:`~viewer.draw.layers.Visibility`.

The field lives in the z = 0 plane; flat layers are lifted by small, distinct heights so they
never z-fight with the ground or with each other.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np

from viewer.draw import colors
from viewer.draw.colony import LANES, ColonyLayer
from viewer.draw.corridors import CorridorsView
from viewer.draw.labels import Labels
from viewer.draw.layers import (
    HIDDEN_UNTIL_REVEALED,
    LAYERS,
    MAX_AUTO_LABELS,
    ROOT,
    WALL_HEIGHT,
    Visibility,
    node_name,
)
from viewer.draw.nodes import NodeGroup
from viewer.draw.obstacles import ObstacleMeshes
from viewer.draw.primitives import dash_segments, lift, polygon_edges, polyline_segments, set_cloud


class Drawing:
    """All scene nodes of one session, under ``/antlink`` of one viser ``SceneApi``.

    ``api`` is ``server.scene`` for a shared session or ``client.scene`` for a per-tab one;
    nothing here cares which.
    """

    def __init__(self, api: Any) -> None:
        self.api = api
        self.visibility = Visibility()
        self.static = NodeGroup(api, self.visibility)
        """The field, free space, route and Dijkstra nodes, and the S/T gizmos."""
        self.obstacles = ObstacleMeshes(api, self.visibility)
        self.labels = Labels(api, self.visibility)
        self.lanes: dict[str, ColonyLayer] = {}
        """The colony layer of each lane drawn now: "A" once a scene is, "B" during a race."""
        self.corridors = CorridorsView(api, self.visibility)
        self.unit = 1.0
        self.marker = 1.0  # marker scale (<= 1) for dense scenes
        self.bounds = (0.0, 0.0, 1.0, 1.0)
        self.gizmos: dict[str, Any] = {}
        self.wall = 0.0
        self.route: Any = None
        """The route drawn last (its global optimum is drawn once revealed)."""
        self.settled: set[int] = set()
        """The nodes Dijkstra has settled at the step drawn last."""

    # ------------------------------------------------------------------ what is drawn
    @property
    def visible(self) -> dict[str, bool]:
        """Layer -> shown (the checkboxes; remembered across scene rebuilds)."""
        return self.visibility.layers

    @property
    def revealed(self) -> bool:
        """Whether the optima's ghosts may be shown."""
        return self.visibility.revealed

    def _groups(self) -> Iterator[NodeGroup]:
        yield self.static
        yield self.obstacles.group
        yield self.labels.group
        for lane in self.lanes.values():
            yield lane.group
        yield self.corridors.group

    @property
    def nodes(self) -> dict[str, Any]:
        """Every node's handle by key (``"ants"``, ``"labels/V3"``, ``"obstacles/0"``, ...)."""
        return {k: h for group in self._groups() for k, h in group.handles.items()}

    @property
    def layer_keys(self) -> dict[str, list[str]]:
        """Layer -> the keys of its nodes."""
        out: dict[str, list[str]] = {layer: [] for layer in LAYERS}
        for group in self._groups():
            for key, layer in group.layer_of.items():
                if layer is not None:
                    out[layer].append(key)
        return out

    @property
    def layers(self) -> dict[str, list[Any]]:
        """Layer -> the handles of its nodes (``layers["obstacles"]``: the meshes in order)."""
        nodes = self.nodes
        return {layer: [nodes[k] for k in keys] for layer, keys in self.layer_keys.items()}

    @property
    def dist_labels(self) -> list[Any]:
        """Dijkstra's distance labels, one per graph node (none on big graphs)."""
        return self.labels.dist_labels

    def set_revealed(self, revealed: bool) -> None:
        """Show or hide the optima's ghosts (their layers' checkboxes still apply)."""
        self.visibility.revealed = bool(revealed)
        route = self.route  # its global optimum is computed when revealed
        if self.revealed and route is not None and route.global_opt is not None:
            self.static.set_segments("visibility/path", polyline_segments(route.global_opt.path),
                                     colors.GLOBAL_OPT, 1.6 * self.unit)
        for key in HIDDEN_UNTIL_REVEALED:
            layer = "corridor" if key == "corridor" else "visibility"
            if key in self.static:
                self.static[key].visible = self.visibility.shown(layer, key)

    # ------------------------------------------------------------------ static scene
    def build_scene(self, scene: Any, free_space: Any, keep: bool = False) -> bool:
        """(Re)create every node for a scene (True); with ``keep`` (an edit: same field) only
        redraw what the obstacles change (:meth:`redraw_obstacles`; False)."""
        if (keep and len(self.static) and tuple(float(v) for v in scene.bounds) == self.bounds):
            self.redraw_obstacles(scene, free_space)
            return False
        if len(self.static):
            self.api.remove_by_name(ROOT)
        for group in self._groups():
            group.forget()
        self.lanes = {}
        self.gizmos = {}
        xmin, ymin, xmax, ymax = (float(v) for v in scene.bounds)
        self.bounds = (xmin, ymin, xmax, ymax)
        extent = max(xmax - xmin, ymax - ymin)
        u = extent / 200.0
        self.unit = u
        api, static = self.api, self.static
        empty = np.zeros((0, 2, 2))

        # Ground: a quad slightly below z=0, and a dark border around the field.
        ground_v = np.array([[xmin, ymin, -0.05 * u], [xmax, ymin, -0.05 * u],
                             [xmax, ymax, -0.05 * u], [xmin, ymax, -0.05 * u]], np.float32)
        static.add(None, "ground", api.add_mesh_simple(
            node_name("ground"), ground_v, np.array([[0, 1, 2], [0, 2, 3]], np.uint32),
            color=colors.GROUND, side="double", cast_shadow=False))
        corners = np.array([[xmin, ymin], [xmax, ymin], [xmax, ymax], [xmin, ymax], [xmin, ymin]])
        static.segments(None, "border", polyline_segments(corners), colors.BORDER, 0.1 * u, 2.0)

        height = WALL_HEIGHT * extent
        self.wall = height
        self.obstacles.build(scene.obstacles, height)

        # Free link lines, dashed, with their midpoints and V labels.
        links = np.asarray(free_space.links, dtype=np.float64).reshape(-1, 2, 2)
        mids = np.asarray(free_space.midpoints, dtype=np.float64).reshape(-1, 2)
        # Markers must stay smaller than the gaps between links: on a dense scene (forest)
        # field-sized markers would bury it. Cap them by the median link length.
        self.marker = self._marker(links)
        mk = self.marker * u
        static.segments("links", "links", dash_segments(links, 2.5 * u, 1.8 * u),
                        colors.LINK, 0.4 * u, 2.0)
        static.cloud("links", "midpoints", colors.MIDPOINT, 2.2 * mk,
                     lift(mids, 1.2 * mk + 0.1 * u))
        self.labels.build(height + 0.5 * u)
        if not self.visibility.labels_chosen:  # hundreds of labels hide a scene: opt in there
            self.visible["labels"] = len(mids) <= MAX_AUTO_LABELS
        self.labels.set_target(mids)  # made when first shown

        # Optional layers: convex cells (outlines) and the visibility graph (filled per route).
        static.segments("cells", "cells", polygon_edges(getattr(free_space, "cells", ())),
                        colors.CELL_EDGE, 0.2 * u, 1.5)
        static.segments("visibility", "visibility/edges", empty, colors.VISIBILITY, 0.25 * u, 1.0)
        static.segments("visibility", "visibility/path", empty, colors.GLOBAL_OPT, 1.6 * u, 3.0)

        # Route layers (filled by set_route / set_dijkstra).
        static.segments("graph", "graph", empty, colors.GRAPH_EDGE, 0.5 * u, 1.0)
        static.segments("dijkstra", "dijkstra/tree", empty, colors.DIJKSTRA_TREE, 0.7 * u, 3.0)
        static.segments("dijkstra", "dijkstra/path", empty, colors.INITIAL_PATH, 1.1 * u, 4.0)
        static.cloud("dijkstra", "dijkstra/nodes", colors.DIJKSTRA_N, 2.4 * mk)
        static.segments("corridor", "corridor", empty, colors.CORRIDOR_GHOST, 1.0 * u, 9.0)

        # Colony lane A (filled by set_snapshot); lane B comes with a race's first iteration.
        self.lanes["A"] = ColonyLayer(api, self.visibility, LANES["A"], u, self.marker)
        static.segments(None, "inspect", empty, colors.DIJKSTRA_CURRENT, 1.5 * u, 7.0)
        self.corridors.build(u, height)

        # Start and target: a gizmo held on the ground plane, with a ball and a label.
        limits = ((xmin, xmax), (ymin, ymax), (0.0, 0.0))
        for key, pos, rgb in (("S", scene.start, colors.START), ("T", scene.target, colors.TARGET)):
            gizmo = api.add_transform_controls(
                node_name(key), scale=0.09 * extent,
                position=(float(pos[0]), float(pos[1]), 0.0),
                active_axes=(True, True, False), disable_rotations=True,
                translation_limits=limits, depth_test=False)
            self.gizmos[key] = static.keep(None, key, gizmo)
            static.keep(None, f"{key}/ball", api.add_icosphere(
                node_name(f"{key}/ball"), radius=2.6 * u, color=rgb, position=(0.0, 0.0, 2.6 * u)))
            static.keep(None, f"{key}/label", api.add_label(
                node_name(f"{key}/label"), key, position=(0.0, 0.0, height + 3.0 * u),
                anchor="bottom-center"))
        return True

    def redraw_obstacles(self, scene: Any, free_space: Any) -> None:
        """Redraw what an edit of the obstacles changes, in place: the meshes that changed,
        the link lines, their midpoints and labels, the cells. The ground, the border, the
        S/T gizmos and every route and colony node stay (re-adding all of a scene's nodes
        costs about 0.1 s on the paper scene: viser validates every prop of a new node)."""
        u, static = self.unit, self.static
        links = np.asarray(free_space.links, dtype=np.float64).reshape(-1, 2, 2)
        mids = np.asarray(free_space.midpoints, dtype=np.float64).reshape(-1, 2)
        marker = self._marker(links)
        if marker != self.marker:  # the markers' sizes follow the links' median length
            self.marker = marker
            for key, size in (("midpoints", 2.2), ("dijkstra/nodes", 2.4)):
                static[key].point_size = size * marker * u
            self.lanes["A"].set_marker(marker)
        self.obstacles.update(scene.obstacles)
        mk = self.marker * u
        static.set_segments("links", dash_segments(links, 2.5 * u, 1.8 * u), colors.LINK, 0.4 * u)
        static["midpoints"].points = lift(mids, 1.2 * mk + 0.1 * u)
        was = self.labels.shown
        if not self.visibility.labels_chosen:
            self.visible["labels"] = len(mids) <= MAX_AUTO_LABELS
        self.labels.set_target(mids)  # moved now only while shown (viewer.draw.labels)
        shown = self.labels.shown
        if shown != was:
            self.labels.show_all(shown)
        static.set_segments("cells", polygon_edges(getattr(free_space, "cells", ())),
                            colors.CELL_EDGE, 0.2 * u)
        static.set_segments("visibility/edges", np.zeros((0, 2, 2)), colors.VISIBILITY, 0.25 * u)

    def _marker(self, links: np.ndarray) -> float:
        """Marker scale: markers stay smaller than the gaps between links (dense scenes)."""
        if not len(links):
            return 1.0
        med = float(np.median(np.hypot(*(links[:, 1] - links[:, 0]).T)))
        return min(1.0, max(med, 1e-9) / (20.0 * self.unit))

    def set_visibility_edges(self, edges: np.ndarray) -> None:
        """Draw the visibility graph's corner-to-corner edges (a per-scene layer)."""
        self.static.set_segments("visibility/edges", edges, colors.VISIBILITY, 0.25 * self.unit)

    def set_route(self, route: Any, revealed: bool | None = None) -> None:
        """Draw what depends on S/T but not on the animation: graph, optima."""
        if revealed is not None:
            self.set_revealed(revealed)
        u, static = self.unit, self.static
        graph = route.graph
        pts = np.asarray(graph.points, dtype=np.float64).reshape(-1, 2)
        edges = np.asarray(graph.edges, dtype=np.int64).reshape(-1, 2)
        static.set_segments("graph", pts[edges] if len(edges) else np.zeros((0, 2, 2)),
                            colors.GRAPH_EDGE, 0.5 * u)
        corridor = route.corridor.path if route.corridor is not None else None
        static.set_segments("corridor", polyline_segments(corridor), colors.CORRIDOR_GHOST,
                            1.0 * u)
        self.route = route  # the global optimum (seconds on big scenes) only once revealed
        glob = route.global_opt.path if self.revealed and route.global_opt is not None else None
        static.set_segments("visibility/path", polyline_segments(glob), colors.GLOBAL_OPT,
                            1.6 * u)
        self.labels.set_graph_points(pts)
        self.clear_colony()

    def set_dijkstra(self, route: Any, step: Any | None, finished: bool) -> None:
        """Colour the midpoint-graph nodes by Dijkstra's sets after ``step``.

        N (tentative) pale blue, M (settled) navy, the node just moved gold, the predecessor
        tree of M; once ``finished`` only the initial path (the tree would look like ant
        tours under the colony).
        """
        u, static = self.unit, self.static
        pts = np.asarray(route.graph.points, dtype=np.float64).reshape(-1, 2)
        cols = np.broadcast_to(np.asarray(colors.DIJKSTRA_N, np.uint8), (len(pts), 3)).copy()
        tree = np.zeros((0, 2, 2))
        self.settled = set() if step is None else {int(i) for i in step.order}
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
        set_cloud(static["dijkstra/nodes"], lift(pts, 1.3 * self.marker * u), cols)
        if finished:
            tree = np.zeros((0, 2, 2))
        static.set_segments("dijkstra/tree", tree, colors.DIJKSTRA_TREE, 0.7 * u)
        self.labels.show_distances(step, self.settled, finished)
        path = route.dijkstra.path if finished and route.dijkstra.reachable else None
        static.set_segments("dijkstra/path", polyline_segments(path), colors.INITIAL_PATH,
                            1.1 * u)

    # ------------------------------------------------------------------ per iteration
    def clear_colony(self) -> None:
        """Empty the colony layers (new route, reset, or no path); lane B goes."""
        self._drop_lane("B")
        self.lanes["A"].clear()

    def _drop_lane(self, lane: str) -> None:
        layer = self.lanes.pop(lane, None)
        if layer is not None:
            layer.remove()

    def set_snapshot(self, snap: Any, portals: np.ndarray, snap_b: Any = None
                     ) -> tuple[float, float]:
        """Draw one colony iteration (and colony B's in a race: its lane is made with the
        race's first iteration and removed without one); returns the pheromone (min, max) of
        colony A for the colour bar."""
        heat = self.lanes["A"].show(snap, portals)
        if snap_b is None:
            self._drop_lane("B")
        else:
            lane_b = self.lanes.get("B")
            if lane_b is None:
                lane_b = self.lanes["B"] = ColonyLayer(self.api, self.visibility, LANES["B"],
                                                       self.unit, self.marker)
            lane_b.show(snap_b, portals)
        return heat

    def set_walk(self, snap: Any, fraction: float) -> None:
        """Ants part-way along this iteration's tours (slow speeds): each ant has walked
        ``fraction`` of its own tour; the pheromone is not touched until they arrive."""
        self.lanes["A"].walk(snap, fraction)

    def clear_walk(self) -> None:
        """No ant heads (the ants have arrived)."""
        self.lanes["A"].stop_walk()

    def set_corridors(self, state: Any) -> None:
        """Draw ``state.corridors`` (a run with K > 1), or clear that layer."""
        self.corridors.update(state)

    def set_inspected(self, link: np.ndarray | None) -> None:
        """Highlight the link of the probability inspector (None: none)."""
        segs = np.zeros((0, 2, 2)) if link is None else np.asarray(link).reshape(1, 2, 2)
        if len(self.static["inspect"].points) or len(segs):
            self.static.set_segments("inspect", segs, colors.DIJKSTRA_CURRENT, 1.5 * self.unit)

    # ------------------------------------------------------------------ misc
    def set_layer(self, layer: str, visible: bool) -> None:
        """Show or hide every node of a layer (remembered across scene rebuilds)."""
        self.visible[layer] = bool(visible)
        if layer == "labels":
            self.visibility.labels_chosen = True
            if visible:
                self.labels.sync()
        for group in self._groups():
            group.show_layer(layer)

    def set_endpoint(self, key: str, pos: Sequence[float], valid: bool = True) -> None:
        """Move the S/T gizmo (does not fire its callbacks) and colour its ball."""
        self.gizmos[key].position = (float(pos[0]), float(pos[1]), 0.0)
        self.mark_endpoint(key, valid)

    def mark_endpoint(self, key: str, valid: bool) -> None:
        """Colour the S/T ball: its own colour when valid, magenta while invalid."""
        rgb = (colors.START if key == "S" else colors.TARGET) if valid else colors.INVALID
        self.static[f"{key}/ball"].color = rgb
