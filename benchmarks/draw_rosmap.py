"""Draw the shipped ROS map as antlink sees it: docs/warehouse.png.

    python benchmarks/draw_rosmap.py

The map's cells (grey), the polygon obstacles the import made (black outlines), the
obstacles grown by the robot radius (the configuration space, dashed) and the global optimum
for the robot, with the disc of the robot drawn along it.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402

from planner.formats.load import load_scene  # noqa: E402
from planner.runs.problem import problem_for  # noqa: E402
from planner.scene.cspace import inflated_outlines  # noqa: E402
from planner.search.route import plan_route  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    scene = load_scene("warehouse")
    img = np.asarray(Image.open(ROOT / "scenes" / "warehouse.pgm"))
    route = plan_route(problem_for(scene).free_space, scene.start, scene.target)
    fig, ax = plt.subplots(figsize=(7.2, 6.2))
    xmin, ymin, xmax, ymax = scene.bounds
    ax.imshow(img, cmap="gray", vmin=0, vmax=255, extent=(xmin, xmax, ymin, ymax), alpha=0.45)
    for o in scene.obstacles:
        ax.plot(*o.exterior.xy, color="black", lw=1.2)
    for o in inflated_outlines(scene):
        ax.plot(*o.exterior.xy, color="tab:orange", lw=0.9, ls="--")
    path = route.global_opt.path
    ax.plot(path[:, 0], path[:, 1], color="tab:blue", lw=1.8, label="global optimum")
    for p in path[1:-1]:
        ax.add_patch(plt.Circle(p, scene.radius, color="tab:blue", alpha=0.25))
    for p, label in ((scene.start, "S"), (scene.target, "T")):
        ax.add_patch(plt.Circle(p, scene.radius, color="tab:green", alpha=0.5))
        ax.annotate(label, p, xytext=(6, 6), textcoords="offset points")
    ax.set_aspect("equal")
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_title(f"warehouse.yaml: {len(scene.obstacles)} obstacles from the map, robot radius "
                 f"{scene.radius:g} m, path {route.global_opt.length:.3f} m")
    ax.plot([], [], color="black", label="obstacles (imported)")
    ax.plot([], [], color="tab:orange", ls="--", label="grown by the radius")
    ax.legend(loc="upper left", bbox_to_anchor=(0.03, 0.97), fontsize=8)
    out = ROOT / "docs" / "warehouse.png"
    fig.savefig(out, dpi=110, bbox_inches="tight")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
