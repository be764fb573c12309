"""Camera presets: the 3D overview and the top-down "2D" plan view."""

from __future__ import annotations

import math
from typing import Any

PANEL_SHIFT = 0.16
"""Horizontal offset of the camera target, in field extents (room for the GUI panel)."""


def camera_preset(bounds: tuple[float, float, float, float], mode: str, nudge: int = 0
                  ) -> tuple[tuple[float, float, float], tuple[float, float, float],
                             float, float, float]:
    """(position, look_at, fov, near, far) of the "3D" or "2D" preset for a field."""
    xmin, ymin, xmax, ymax = bounds
    extent = max(xmax - xmin, ymax - ymin, 1e-9)
    # Aim a little right of the field's centre: the control panel covers the right side.
    cx, cy = (xmin + xmax) / 2.0 + PANEL_SHIFT * extent, (ymin + ymax) / 2.0
    stretch = 1.0 + 1e-4 * (nudge % 7 + 1)  # nudge along the view ray: no roll, no tilt
    if mode == "2D":
        fov = math.radians(10.0)
        dist = 0.62 * extent / math.tan(fov / 2.0) * stretch
        pos = (cx, cy - dist * 1e-3, dist)
        return pos, (cx, cy, 0.0), fov, dist * 0.5, dist * 2.0
    fov = math.radians(50.0)
    # Look at a point a little in front of the centre from closer and higher up: the field
    # fills the view (the upper third used to be empty sky).
    look = (cx, cy - 0.06 * extent, 0.0)
    pos = (cx, look[1] - 0.95 * extent * stretch, 1.0 * extent * stretch)
    return pos, look, fov, extent * 0.005, extent * 20.0


def set_view(client: Any, bounds: tuple[float, float, float, float], mode: str,
             nudge: int = 0) -> None:
    """Move a client's camera to the 3D preset or to the top-down "2D" plan view.

    viser has no orthographic camera: the plan view is a 10 degree field of view from far
    above, which is nearly undistorted. The near plane moves out with it, or the depth
    buffer could no longer separate the flat layers. Each preset is nudged by a different
    tiny amount every time, because viser skips camera writes close to its (one echo late)
    cached pose, which would make a quick 3D -> 2D -> 3D toggle do nothing.
    """
    pos, look, fov, near, far = camera_preset(bounds, mode, nudge)
    cam = client.camera
    cam.fov = fov
    cam.near = near
    cam.far = far
    cam.up_direction = (0.0, 0.0, 1.0)
    cam.position = pos
    cam.look_at = look
