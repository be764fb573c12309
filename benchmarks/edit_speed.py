"""Speed of an edit: new link lines, cells and Dijkstra route after one change to a scene.

    python benchmarks/edit_speed.py [--edits 8] [--scenes paper forest forest-150] [--seed 1]

What the viewer needs right after an edit is timed: ``problem_for(edited, base=problem)``
(link lines rebuilt around the change, reusing the base's free space:
``planner.freespace.linkmemo``) and ``plan_route`` (S and T attached, Dijkstra; the corridor and
global optima are computed when first read, later), so links, midpoints, cells and the route are
ready to draw. Next to it, the same from scratch (``build_free_space(edited)`` with no base), which
gives the same result (``tests/test_incremental.py``).

Edits, ``--edits`` of each kind, drawn from ``numpy.random.default_rng(seed)`` and validated
like a scene file (refused ones are drawn again): add (a convex polygon of 5 random points
within 6 % of the field around a random centre), move (one obstacle by up to 5 % of the
field), delete (one obstacle), vertex (one vertex by up to 5 %). Each edit applies to the
scene as it was before it (the shipped scene: a hand-drawn scene's links no longer fit after
an edit, so the paper's first edit builds automatic links with nothing to reuse, and then every
edit of the paper starts from its automatic version, as the second edit in the viewer does).
Times are CPU (``time.process_time``) and wall, median and worst per kind.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import shapely

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

KINDS = ("add", "move", "delete", "vertex")


def edit(data: dict, kind: str, rng: np.random.Generator) -> dict:
    """A copy of the scene dict with one random edit of ``kind`` (links dropped)."""
    out = {k: v for k, v in data.items() if k != "links"}
    obs = [list(map(list, o)) for o in data["obstacles"]]
    xmin, ymin, xmax, ymax = data["bounds"]
    size = max(xmax - xmin, ymax - ymin)
    if kind == "add":
        c = rng.uniform([xmin, ymin], [xmax, ymax])
        hull = shapely.MultiPoint(c + rng.uniform(-0.06, 0.06, (5, 2)) * size).convex_hull
        obs.append([list(p) for p in hull.exterior.coords[:-1]] if hull.geom_type == "Polygon"
                   else [])
    elif kind == "move":
        i = int(rng.integers(len(obs)))
        d = rng.uniform(-0.05, 0.05, 2) * size
        obs[i] = [[x + d[0], y + d[1]] for x, y in obs[i]]
    elif kind == "delete":
        del obs[int(rng.integers(len(obs)))]
    else:
        i = int(rng.integers(len(obs)))
        j = int(rng.integers(len(obs[i])))
        d = rng.uniform(-0.05, 0.05, 2) * size
        obs[i][j] = [obs[i][j][0] + d[0], obs[i][j][1] + d[1]]
    out["obstacles"] = obs
    return out


def _scene(name: str):  # noqa: ANN202 - a Scene
    """A shipped scene, or ``forest-N``: ``make_forest(seed=1000 + N, count=N)`` (as in
    core_speed.py) in the shipped forest's 200 m field."""
    from planner.formats.load import load_scene
    from planner.scene.validate import scene_from_dict

    if name.startswith("forest-"):
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from make_scenes import make_forest

        count = int(name.split("-", 1)[1])
        return scene_from_dict(make_forest(seed=1000 + count, count=count), source=name)
    return load_scene(name)


def measure(name: str, edits: int, seed: int) -> list[dict]:
    """Time ``edits`` edits of each kind on a shipped scene."""
    import scipy.spatial  # noqa: F401 - imported once by any automatic build; not an edit's cost

    from planner.freespace import frame
    from planner.freespace.build import build_free_space
    from planner.runs.problem import problem_for
    from planner.scene.errors import SceneError
    from planner.scene.validate import scene_from_dict
    from planner.search.route import plan_route

    shipped = _scene(name)
    base = problem_for(shipped)
    if shipped.links is not None:
        # The viewer's first edit of a hand-drawn scene builds automatic links from scratch;
        # measured once here, every later edit starts from the automatic version.
        data = shipped.to_dict()
        data.pop("links")
        auto = scene_from_dict(data, source=f"{name}-auto")
        c0, w0 = time.process_time(), time.perf_counter()
        base = problem_for(auto, base=base)
        plan_route(base.free_space, auto.start, auto.target)
        rows = [{"scene": name, "kind": "first (hand links -> automatic)",
                 "cpu": time.process_time() - c0, "wall": time.perf_counter() - w0,
                 "full_cpu": float("nan"), "links": len(base.free_space.links)}]
    else:
        rows = []
    rng = np.random.default_rng(seed)
    data = base.scene.to_dict()
    for kind in KINDS:
        done = 0
        while done < edits:
            try:
                scene = scene_from_dict(edit(data, kind, rng), source=f"{name}-{kind}")
            except SceneError:
                continue
            frame.clear_cache()  # an edited scene is new to every cache
            c0, w0 = time.process_time(), time.perf_counter()
            try:
                problem = problem_for(scene, base=base)
            except SceneError:  # S or T enclosed by the edit: refused, as a file would be
                continue
            route = plan_route(problem.free_space, scene.start, scene.target)
            cpu, wall = time.process_time() - c0, time.perf_counter() - w0
            frame.clear_cache()
            c1 = time.process_time()
            full = build_free_space(scene)
            plan_route(full, scene.start, scene.target)
            full_cpu = time.process_time() - c1
            assert np.array_equal(full.links, problem.free_space.links)
            rows.append({"scene": name, "kind": kind, "cpu": cpu, "wall": wall,
                         "full_cpu": full_cpu, "links": len(problem.free_space.links),
                         "reachable": route.reachable})
            done += 1
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--edits", type=int, default=8, help="edits of each kind per scene")
    ap.add_argument("--scenes", nargs="*", default=["paper", "forest", "forest-150"],
                    help="shipped scene names, or forest-N (N random obstacles, 200 m field)")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    rows = []
    for name in args.scenes:
        rows += measure(name, args.edits, args.seed)
    load = os.getloadavg()
    print(f"# {args.edits} edits of each kind, seed {args.seed}; load average "
          f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f} at the end")
    print("| scene | edit | n | links | CPU ms median / worst | wall ms median / worst | "
          "from scratch CPU ms median |")
    print("|---|---|---:|---:|---:|---:|---:|")
    for name in args.scenes:
        kinds = list(dict.fromkeys(r["kind"] for r in rows if r["scene"] == name))
        for kind in kinds + ["all edits"]:
            sel = [r for r in rows if r["scene"] == name and
                   (r["kind"] == kind or (kind == "all edits" and r["kind"] in KINDS))]
            cpu = [1e3 * r["cpu"] for r in sel]
            wall = [1e3 * r["wall"] for r in sel]
            full = [1e3 * r["full_cpu"] for r in sel if r["full_cpu"] == r["full_cpu"]]
            links = statistics.median([r["links"] for r in sel])
            scratch = f"{statistics.median(full):.1f}" if full else "-"
            print(f"| {name} | {kind} | {len(sel)} | {links:.0f} | "
                  f"{statistics.median(cpu):.1f} / {max(cpu):.1f} | "
                  f"{statistics.median(wall):.1f} / {max(wall):.1f} | "
                  f"{scratch} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
