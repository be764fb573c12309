"""What a robot radius costs: vertices, free-space build time and path length per join style.

    python benchmarks/radius_cost.py [--radii 2 5] [--scenes paper forest ...]

For each shipped scene and radius, three ways to grow the obstacles: antlink's (round joins,
3 segments per quarter turn, grown so that the chords keep R: planner/scene/inflate.py), mitre joins
(limit 2) and round joins with 8 segments (grown likewise). Each row gives the
vertices of the configuration scene, the time to build its free space (``time.process_time``
and wall) and its global optimum. Results go into docs/free-space.md, "Robot radius".
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import replace

from planner.formats.load import list_scenes, load_scene
from planner.freespace.build import build_free_space
from planner.scene import cspace, inflate
from planner.search.route import plan_route

VARIANTS = (("round 3", "round", 3), ("mitre", "mitre", 3), ("round 8", "round", 8))


def _vertices(obstacles) -> int:
    return sum(len(o.exterior.coords) - 1 for o in obstacles)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--radii", nargs="+", type=float, default=[2.0, 5.0])
    ap.add_argument("--scenes", nargs="+", default=[p.stem for p in list_scenes()])
    args = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f}")
    names = " / ".join(v[0] for v in VARIANTS)
    print(f"| scene | R | vertices: real / {names} | build cpu s: {names} | "
          f"build wall s: {names} | global optimum: {names} |")
    print("|---|---|---|---|---|---|")
    for name in args.scenes:
        base = load_scene(name)
        for r in args.radii:
            try:
                scene = base.with_radius(r)
            except ValueError as exc:
                print(f"| {name} | {r:g} | refused: {str(exc).split(': ', 1)[-1]} | | | |")
                continue
            verts, cpus, walls, lengths = [str(_vertices(base.obstacles))], [], [], []
            for _, join, q in VARIANTS:
                inf = inflate.inflate(scene.source, scene.bounds, scene.obstacles, scene.radius,
                                      join=join, quad_segs=q)
                cs = replace(cspace.configuration_scene(scene), bounds=inf.bounds,
                             obstacles=inf.obstacles)
                verts.append(str(_vertices(cs.obstacles)))
                w, c = time.perf_counter(), time.process_time()
                fs = build_free_space(cs)
                cpus.append(f"{time.process_time() - c:.3f}")
                walls.append(f"{time.perf_counter() - w:.3f}")
                try:
                    route = plan_route(fs, scene.start, scene.target)
                    lengths.append(f"{route.global_opt.length:.2f}" if route.reachable
                                   else "no path")
                except ValueError:  # S/T inside this variant's outline
                    lengths.append("S/T inside")
            print(f"| {name} | {r:g} | {' / '.join(verts)} | {' / '.join(cpus)} | "
                  f"{' / '.join(walls)} | {' / '.join(lengths)} |", flush=True)
    print(f"load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
