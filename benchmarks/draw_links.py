"""Draw the paper's published link lines next to antlink's automatic ones (docs figure).

    python benchmarks/draw_links.py [--out docs/paper-links.png]

Needs matplotlib (the optional ``plot`` extra).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from planner.formats.load import load_scene  # noqa: E402
from planner.freespace.build import build_free_space  # noqa: E402
from planner.scene.validate import scene_from_dict  # noqa: E402
from planner.search.route import plan_route  # noqa: E402


def panel(ax, scene, title: str) -> str:
    fs = build_free_space(scene)
    route = plan_route(fs, scene.start, scene.target)
    for cell in fs.cells:
        xs, ys = cell.exterior.xy
        ax.fill(xs, ys, color="#eef3ff", ec="#c8d4f0", lw=0.6)
    for o in scene.obstacles:
        xs, ys = o.exterior.xy
        ax.fill(xs, ys, color="#333333")
    for k, (a, b) in enumerate(fs.links.tolist()):
        ax.plot([a[0], b[0]], [a[1], b[1]], "r--", lw=1)
        m = fs.midpoints[k]
        ax.plot(*m, "r.", ms=4)
        ax.annotate(f"V{k + 1}", m, fontsize=6, color="#a00000", xytext=(2, 2),
                    textcoords="offset points")
    p = route.dijkstra.path
    ax.plot(p[:, 0], p[:, 1], "b-", lw=2, label=f"Dijkstra {route.dijkstra.length:.4f}")
    c = route.corridor.path
    ax.plot(c[:, 0], c[:, 1], "g-", lw=1.5, label=f"corridor optimum {route.corridor.length:.4f}")
    g = route.global_opt.path
    ax.plot(g[:, 0], g[:, 1], ":", color="#7a00a0", lw=1.5,
            label=f"global optimum {route.global_opt.length:.4f}")
    for name, pt in (("S", scene.start), ("T", scene.target)):
        ax.plot(*pt, "ko", ms=5)
        ax.annotate(name, pt, xytext=(4, 4), textcoords="offset points", fontsize=9)
    ax.set_xlim(scene.bounds[0], scene.bounds[2])
    ax.set_ylim(scene.bounds[1], scene.bounds[3])
    ax.set_aspect("equal")
    ax.set_title(f"{title}: {len(fs.links)} links, {len(fs.cells)} cells", fontsize=10)
    ax.legend(loc="lower right", fontsize=7)
    return (f"{title}: {len(fs.links)} links, {len(fs.cells)} cells, Dijkstra "
            f"{' '.join(route.dijkstra.names)} = {route.dijkstra.length:.4f}, corridor "
            f"{route.corridor.length:.4f}, global {route.global_opt.length:.4f}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/paper-links.png")
    args = ap.parse_args()
    paper = load_scene("paper")
    data = paper.to_dict()
    del data["links"]
    auto = scene_from_dict(data, source="paper (automatic links)")
    fig, axes = plt.subplots(1, 2, figsize=(12, 6.2), dpi=110)
    print(panel(axes[0], paper, "published links"))
    print(panel(axes[1], auto, "automatic links"))
    fig.tight_layout()
    fig.savefig(args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
