"""The handles one view made, by key, each in a layer (or none): :class:`NodeGroup`.

Every view of the drawing (the static scene, the obstacle meshes, the labels, a colony lane,
the corridors) keeps its nodes in a group of its own: it makes them under
:data:`~viewer.draw.layers.ROOT`, updates them in place afterwards, and removes only its own.
The group applies the shared :class:`~viewer.draw.layers.Visibility` when a node is added and
when its layer's checkbox changes.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np

from viewer.draw import colors
from viewer.draw.layers import Visibility, node_name
from viewer.draw.primitives import lift


def segment_colors(n: int, rgb: colors.Rgb) -> np.ndarray:
    """One colour for both ends of ``n`` segments: (n, 2, 3) uint8."""
    return np.broadcast_to(np.asarray(rgb, dtype=np.uint8), (n, 2, 3)).copy()


class NodeGroup:
    """Scene nodes of one view of one ``SceneApi`` (``server.scene`` or ``client.scene``)."""

    def __init__(self, api: Any, visibility: Visibility) -> None:
        self.api = api
        self.visibility = visibility
        self.handles: dict[str, Any] = {}
        self.layer_of: dict[str, str | None] = {}
        self.const_colors: dict[str, colors.Rgb] = {}
        """The one colour a line-segments node has now (re-sent only when it changes)."""

    def __getitem__(self, key: str) -> Any:
        return self.handles[key]

    def __contains__(self, key: str) -> bool:
        return key in self.handles

    def __iter__(self) -> Iterator[str]:
        return iter(self.handles)

    def __len__(self) -> int:
        return len(self.handles)

    def add(self, layer: str | None, key: str, handle: Any) -> Any:
        """Keep ``handle`` as ``key`` in ``layer`` (shown as that layer is, if it has one)."""
        self.handles[key] = handle
        self.layer_of[key] = layer
        if layer is not None:
            handle.visible = self.visibility.shown(layer, key)
        return handle

    def keep(self, layer: str | None, key: str, handle: Any) -> Any:
        """Keep ``handle`` as ``key`` in ``layer`` as it is (made with its visibility, or
        moved over from another key)."""
        self.handles[key] = handle
        self.layer_of[key] = layer
        return handle

    def segments(self, layer: str | None, key: str, segs: np.ndarray, rgb: colors.Rgb,
                 z: float, px: float) -> Any:
        """Make a line-segments node of one colour at height ``z``, ``px`` pixels thick."""
        segs = np.asarray(segs, dtype=np.float64).reshape(-1, 2, 2)
        self.const_colors[key] = rgb
        return self.add(layer, key, self.api.add_line_segments(
            node_name(key), lift(segs, z), segment_colors(len(segs), rgb),
            thickness=px, thickness_units="screen"))

    def cloud(self, layer: str | None, key: str, rgb: colors.Rgb, size: float,
              points: np.ndarray | None = None) -> Any:
        """Make a point cloud of round points ``size`` wide, empty unless ``points`` (N, 3)
        are given (float32: viser's default float16 would round 123.4 to 123.375)."""
        return self.add(layer, key, self.api.add_point_cloud(
            node_name(key), np.zeros((0, 3), np.float32) if points is None else points, rgb,
            point_size=size, point_shape="circle", precision="float32"))

    def set_segments(self, key: str, segs: np.ndarray, rgb: colors.Rgb | np.ndarray,
                     z: float) -> None:
        """Replace the segments of an existing line-segments node in place."""
        segs = np.asarray(segs, dtype=np.float64).reshape(-1, 2, 2)
        handle = self.handles[key]
        n_before = len(handle.points)
        handle.points = lift(segs, z)
        if isinstance(rgb, tuple):
            # A constant colour only needs sending when it or the segment count changes.
            if n_before != len(segs) or self.const_colors.get(key) != rgb:
                handle.colors = segment_colors(len(segs), rgb)
                self.const_colors[key] = rgb
        else:
            handle.colors = np.asarray(rgb, dtype=np.uint8).reshape(len(segs), 2, 3)
            self.const_colors.pop(key, None)

    def keys_in(self, layer: str) -> list[str]:
        """The keys of ``layer``'s nodes, in the order they were added."""
        return [k for k, v in self.layer_of.items() if v == layer]

    def show_layer(self, layer: str) -> None:
        """Assign each node of ``layer`` the visibility it has now."""
        for key in self.keys_in(layer):
            self.handles[key].visible = self.visibility.shown(layer, key)

    def pop(self, key: str) -> Any:
        """Stop keeping ``key`` (the caller removes or re-keeps its handle)."""
        self.layer_of.pop(key, None)
        self.const_colors.pop(key, None)
        return self.handles.pop(key)

    def remove(self, key: str) -> None:
        """Remove one node from the scene."""
        self.pop(key).remove()

    def remove_all(self) -> None:
        """Remove every node of this group from the scene."""
        for key in list(self.handles):
            self.remove(key)

    def forget(self) -> None:
        """Drop every handle without sending anything (the Drawing removed the whole tree)."""
        self.handles.clear()
        self.layer_of.clear()
        self.const_colors.clear()
