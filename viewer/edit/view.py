"""Scene nodes of editing: the polygon being drawn, the selection, a drag's ghost, the gizmo
that moves an obstacle or a vertex, and the robot's inflated obstacles.

They live under ``/edit``, outside the ``/antlink`` tree that :class:`viewer.draw.drawing.Drawing`
rebuilds on every scene change, so they are created once per session and afterwards only
assigned (viser sends the changed props, not the node). Only the session's worker calls in.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from viewer.draw import colors
from viewer.draw.primitives import lift, polyline_segments, set_cloud

ROOT = "/edit"


def ring_segments(ring: np.ndarray, closed: bool) -> np.ndarray:
    """(k, 2) vertices -> (k-1 or k, 2, 2) segments (``closed`` joins the last to the first)."""
    p = np.asarray(ring, dtype=np.float64).reshape(-1, 2)
    if closed and len(p) >= 3:
        p = np.vstack([p, p[:1]])
    return polyline_segments(p)


def flat_mesh(polygons: Sequence[Any], z: float) -> tuple[np.ndarray, np.ndarray]:
    """One triangle mesh of flat shapely polygons at height ``z`` (vertices, faces)."""
    import trimesh  # lazily, as in viewer.drawing

    verts: list[np.ndarray] = []
    faces: list[np.ndarray] = []
    n = 0
    for poly in polygons:
        if poly.is_empty or poly.area <= 0:
            continue
        v2, f = trimesh.creation.triangulate_polygon(poly)
        verts.append(lift(v2, z))
        faces.append(np.asarray(f, np.uint32) + n)
        n += len(v2)
    if not verts:
        return np.zeros((3, 3), np.float32), np.array([[0, 1, 2]], np.uint32)
    return np.concatenate(verts), np.concatenate(faces)


class EditView:
    """The editing nodes of one session (``client.scene`` or ``server.scene``)."""

    def __init__(self, api: Any) -> None:
        self.api = api
        self.unit = 1.0
        self.wall = 0.0
        # Empty nodes get per-segment colour arrays, as Drawing's do: created with a single
        # colour, a line-segments node ignored the colours assigned later (drawn pale grey).
        z, c = np.zeros((0, 2, 3), np.float32), np.zeros((0, 2, 3), np.uint8)
        self.draft = api.add_line_segments(f"{ROOT}/draft", z, c, thickness=4.0,
                                           thickness_units="screen")
        self.draft_points = api.add_point_cloud(
            f"{ROOT}/draft_points", np.zeros((0, 3), np.float32), colors.DRAFT,
            point_size=1.0, point_shape="circle", precision="float32")
        self.selected = api.add_line_segments(f"{ROOT}/selected", z, c, thickness=5.0,
                                              thickness_units="screen")
        self.corners = api.add_point_cloud(
            f"{ROOT}/corners", np.zeros((0, 3), np.float32), colors.SELECTED,
            point_size=1.0, point_shape="circle", precision="float32")
        self.ghost = api.add_line_segments(f"{ROOT}/ghost", z, c, thickness=3.0,
                                           thickness_units="screen")
        self.inflated: Any = None
        self.gizmo: Any = None
        self._bounds: tuple[float, ...] = ()

    def build(self, bounds: Sequence[float], unit: float, wall: float) -> bool:
        """A new scene: sizes follow its extent; the gizmo gets the field's limits. True when
        the gizmo was created anew (its callback must be registered again)."""
        self.unit, self.wall = float(unit), float(wall)
        xmin, ymin, xmax, ymax = (float(v) for v in bounds)
        extent = max(xmax - xmin, ymax - ymin)
        if self.gizmo is not None and self._bounds == (xmin, ymin, xmax, ymax):
            self.clear()  # an edit of the same field: the nodes fit as they are
            self.place_gizmo(None)
            return False
        self._bounds = (xmin, ymin, xmax, ymax)
        self.draft_points.point_size = 2.4 * self.unit
        self.corners.point_size = 2.0 * self.unit
        if self.gizmo is not None:
            self.gizmo.remove()
        self.gizmo = self.api.add_transform_controls(
            f"{ROOT}/gizmo", scale=0.07 * extent, position=(xmin, ymin, 0.0),
            active_axes=(True, True, False), disable_rotations=True,
            translation_limits=((xmin, xmax), (ymin, ymax), (0.0, 0.0)), depth_test=False,
            visible=False)
        self.clear()
        return True

    def clear(self) -> None:
        """Nothing drawn, nothing selected."""
        self.show_draft(np.zeros((0, 2)))
        self.show_selection(None)
        self.show_ghost(None)

    def show_draft(self, ring: np.ndarray, refused: bool = False) -> None:
        """The polygon being drawn (open), or a refused one (closed, magenta)."""
        ring = np.asarray(ring, dtype=np.float64).reshape(-1, 2)
        rgb = colors.DRAFT_REFUSED if refused else colors.DRAFT
        segs = ring_segments(ring, closed=refused)
        z = 0.3 * self.unit
        self.draft.points = lift(segs, z)
        self.draft.colors = np.broadcast_to(np.asarray(rgb, np.uint8), (len(segs), 2, 3)).copy()
        cols = np.broadcast_to(np.asarray(rgb, np.uint8), (len(ring), 3)).copy()
        if len(ring):
            cols[0] = colors.SELECTED  # the first vertex: click it to close
        # Raised by their radius: camera-facing discs half under the ground read as domes.
        set_cloud(self.draft_points, lift(ring, z + 1.3 * self.unit), cols)

    def show_selection(self, ring: np.ndarray | None, vertex: int | None = None) -> None:
        """Outline and corners of the selected obstacle (``vertex``: the one being moved)."""
        ring = np.zeros((0, 2)) if ring is None else np.asarray(ring, np.float64).reshape(-1, 2)
        segs = ring_segments(ring, closed=True)
        z = self.wall + 0.2 * self.unit
        self.selected.points = lift(segs, z)
        self.selected.colors = np.broadcast_to(np.asarray(colors.SELECTED, np.uint8),
                                               (len(segs), 2, 3)).copy()
        cols = np.broadcast_to(np.asarray(colors.SELECTED, np.uint8), (len(ring), 3)).copy()
        if vertex is not None and 0 <= vertex < len(ring):
            cols[vertex] = colors.DRAFT
        set_cloud(self.corners, lift(ring, z + 1.1 * self.unit), cols)

    def show_ghost(self, ring: np.ndarray | None) -> None:
        """Where a dragged obstacle would go (None: no drag)."""
        segs = np.zeros((0, 2, 2)) if ring is None else ring_segments(ring, closed=True)
        self.ghost.points = lift(segs, self.wall + 0.4 * self.unit)
        self.ghost.colors = np.broadcast_to(np.asarray(colors.GHOST, np.uint8),
                                            (len(segs), 2, 3)).copy()

    def place_gizmo(self, xy: Sequence[float] | np.ndarray | None) -> None:
        """Put the move gizmo at ``xy`` (None hides it). Does not fire its callback."""
        if self.gizmo is None:
            return
        if xy is None:
            self.gizmo.visible = False
            return
        self.gizmo.position = (float(xy[0]), float(xy[1]), 0.0)
        self.gizmo.visible = True

    def show_inflated(self, polygons: Sequence[Any]) -> None:
        """The robot's configuration-space obstacles, translucent, just above the ground."""
        if self.inflated is not None:
            self.inflated.remove()
            self.inflated = None
        if not polygons:
            return
        v, f = flat_mesh(polygons, 0.15 * self.unit)
        self.inflated = self.api.add_mesh_simple(
            f"{ROOT}/inflated", v, f, color=colors.INFLATED, opacity=0.45, side="double",
            cast_shadow=False, receive_shadow=False)
