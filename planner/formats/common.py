"""What the readers of GeoJSON, WKT and ROS maps share: the decoded form they return
(:class:`SceneData`) and how a file's geometries become it (:func:`finish`: the caller's start
and target, default bounds). Imports only the scene's errors.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from planner.scene.errors import SceneError

__all__ = ["SceneData", "finish", "default_bounds"]

@dataclass
class SceneData:
    """A scene file decoded into the JSON form, with where each obstacle and link came from
    (``"feature 3"``, ``"line 7"``; empty for antlink JSON, whose numbers are the file's)."""

    data: Any
    format: str
    obstacles: list[str] = field(default_factory=list)
    links: list[str] = field(default_factory=list)


def finish(src: str, out: dict[str, Any], fmt: str, points: list, obstacles: list,
           labels: list[str], links: list, link_labels: list[str],
           given: Mapping[str, Any] | None = None,
           hints: Mapping[str, str] | None = None) -> SceneData:
    """The JSON form of a GeoJSON/WKT scene once its geometries are read: the caller's
    start/target (``given``) in place of the file's, which may then be missing (else one line
    naming what is missing, from ``hints``, and the flags); bounds around every vertex, S and
    T when the file has none; obstacles and links in file order."""
    given = given or {}
    hints = hints or {}
    missing = [r for r in ("start", "target") if given.get(r) is None and r not in out]
    if missing:
        flags = " and ".join(f"--{r} X Y" for r in missing)
        what = hints.get(missing[0] if len(missing) == 1 else "both", " or ".join(missing))
        raise SceneError(f"{src}: no {what}: {'add one or ' if len(missing) == 1 else ''}"
                         f"give {flags}")
    for role in ("start", "target"):
        if given.get(role) is not None:
            out[role] = list(given[role])
        points.append(out[role])
    if "bounds" not in out:
        found = default_bounds(points)
        if found is not None:
            out["bounds"] = found
    out["obstacles"] = obstacles
    if links:
        out["links"] = links
    return SceneData(out, fmt, labels, link_labels)


def default_bounds(points: Sequence[Sequence[float]]) -> list[float] | None:
    """Bounds for a file without them: the box around every vertex, S and T, grown by 5 % of
    its longer side on each side (so obstacles at the edge do not become walls)."""
    xs, ys = [], []
    for p in points:
        try:
            x, y = float(p[0]), float(p[1])
        except (TypeError, ValueError, IndexError):
            continue
        if x == x and y == y and abs(x) != float("inf") and abs(y) != float("inf"):
            xs.append(x)
            ys.append(y)
    if not xs:
        return None
    xmin, xmax, ymin, ymax = min(xs), max(xs), min(ys), max(ys)
    pad = 0.05 * max(xmax - xmin, ymax - ymin) or 1.0
    return [xmin - pad, ymin - pad, xmax + pad, ymax + pad]
