"""Free-space build and query times for the paper scene and random forests (not a test).

    python benchmarks/core_speed.py [--repeats 5] [--out docs/core-speed.md]

"Build" is build_free_space (link lines, convex cells, link graph). "First query" is the first
plan_route on a scene (it also builds the scene's visibility graph, cached afterwards).
"Query" is what a drag of S or T costs afterwards: re-attach S/T + Dijkstra + corridor optimum
+ global optimum. Times are medians over repeats of CPU time (time.process_time): the code is
single-threaded, so on an idle machine this equals wall time, and it stays honest when other
work shares the 2 cores.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from make_scenes import make_forest  # noqa: E402

from planner.freespace import build_free_space  # noqa: E402
from planner.optimum import _VIS_CACHE  # noqa: E402
from planner.route import plan_route  # noqa: E402
from planner.scene import load_scene, scene_from_dict  # noqa: E402


def timed(fn, repeats: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeats):
        t0 = time.process_time()
        out = fn()
        times.append(time.process_time() - t0)
    return statistics.median(times), out


def measure(scene, repeats: int) -> dict:
    build, fs = timed(lambda: build_free_space(scene), repeats)

    def first():
        _VIS_CACHE.clear()
        return plan_route(fs, scene.start, scene.target)

    first_q, _ = timed(first, max(1, repeats // 2))
    query, route = timed(lambda: plan_route(fs, scene.start, scene.target), repeats)
    return {"scene": scene.name, "obstacles": len(scene.obstacles),
            "vertices": sum(len(o.exterior.coords) - 1 for o in scene.obstacles),
            "links": len(fs.links), "cells": len(fs.cells),
            "build_ms": build * 1e3, "first_query_ms": first_q * 1e3, "query_ms": query * 1e3,
            "dijkstra": route.dijkstra.length,
            "corridor": route.corridor.length if route.corridor else None,
            "global": route.global_opt.length if route.global_opt else None}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--sizes", type=int, nargs="*", default=[10, 50, 100, 200])
    ap.add_argument("--json", action="store_true", help="print rows as JSON lines")
    args = ap.parse_args()

    paper = load_scene("paper")
    auto = paper.to_dict()
    del auto["links"]
    scenes = [paper, scene_from_dict(auto, source="paper (automatic links)")]
    object.__setattr__(scenes[1], "name", "paper-auto")
    for n in args.sizes:
        data = make_forest(seed=1000 + n, count=n)
        data["name"] = f"random-{n}"
        scenes.append(scene_from_dict(data, source=f"random-{n}"))

    rows = [measure(s, args.repeats) for s in scenes]
    if args.json:
        for r in rows:
            print(json.dumps(r))
        return 0
    print(f"# {platform.processor() or platform.machine()}, Python {platform.python_version()}")
    print("| scene | obstacles | vertices | links | cells | build ms | first query ms | "
          "query ms |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r['scene']} | {r['obstacles']} | {r['vertices']} | {r['links']} | "
              f"{r['cells']} | {r['build_ms']:.1f} | {r['first_query_ms']:.1f} | "
              f"{r['query_ms']:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
