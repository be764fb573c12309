"""Free-space build and query times, peak memory and growth, from the paper to 10 000 obstacles.

    python benchmarks/core_speed.py [--repeats 3] [--sizes 10 50 100 200 1000 10000]
                                    [--star 1000 3000] [--cli]

Every scene is measured in its own child process, so each row's peak memory (``ru_maxrss`` of
that process: interpreter and libraries included) is its own. Columns:

* load: ``scene_from_dict`` (the loader's validation);
* build: ``build_free_space`` (link lines, convex cells, link graph);
* first query: the first ``plan_route`` (it also builds the scene's visibility graph);
* query: a later ``plan_route`` with other S and T (re-attach + Dijkstra + both optima);
* with ``--cli``: ``antlink solve FILE --json`` end to end (loader, free space, optima and the
  colony with its default parameters), wall time and the child's CPU time and peak memory;
  and ``antlink solve FILE --json --no-colony`` (the geometry alone: process start, loader,
  free space, Dijkstra and both optima), CPU and wall.

Times are CPU (``time.process_time``) with wall time next to it (the machine is shared, so wall
can be longer; the code is single-threaded). Forests up to 200 obstacles are
``make_forest(seed=1000 + n, count=n)`` in the shipped 200 m field; from 1000 up they are
``make_big_forest(n, seed=n)`` (the same density on a field growing with sqrt(n)); ``star-N``,
``circle-N`` and ``wavy-N`` are one polygon with N vertices (``make_star``: a pocket at every
other vertex; ``make_circle``: a regular N-gon, every vertex needing a link; ``make_wavy``:
r = 60 + 15 sin 5t). The growth exponent is the least-squares
slope of log(time) (or log(memory)) against log(obstacles) over the forest rows.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))


def _scene_data(spec: str) -> dict:
    from make_scenes import make_big_forest, make_circle, make_forest, make_star, make_wavy

    from planner.formats.load import load_scene

    if spec in ("paper", "paper-auto"):
        data = load_scene("paper").to_dict()
        if spec == "paper-auto":
            del data["links"]
        data["name"] = spec
        return data
    kind, n = spec.rsplit("-", 1)
    count = int(n)
    if kind in ("star", "circle", "wavy"):
        return {"star": make_star, "circle": make_circle, "wavy": make_wavy}[kind](count)
    if count <= 200:
        data = make_forest(seed=1000 + count, count=count)
    else:
        data = make_big_forest(count, seed=count)
    data["name"] = spec
    return data


def _cpu_wall(fn):
    c0, w0 = time.process_time(), time.perf_counter()
    out = fn()
    return time.process_time() - c0, time.perf_counter() - w0, out


def measure_one(spec: str, repeats: int) -> dict:
    """Measure one scene in this process (called in a child process)."""
    from planner.freespace.build import build_free_space
    from planner.freespace.frame import clear_cache as clear_local_scenes
    from planner.scene.validate import scene_from_dict
    from planner.search.route import plan_route
    from planner.search.visibility import clear_cache as clear_visibility_graphs

    data = _scene_data(spec)
    load_c, load_w, scene = _cpu_wall(lambda: scene_from_dict(data, source=spec))
    builds = []
    for _ in range(repeats):
        clear_local_scenes()
        builds.append(_cpu_wall(lambda: build_free_space(scene)))
    build_c, build_w, fs = sorted(builds, key=lambda r: r[0])[len(builds) // 2]
    clear_visibility_graphs()
    def query(s, t):  # noqa: ANN001, ANN202
        route = plan_route(fs, s, t)
        _ = route.corridor, route.global_opt  # computed on first use: count them in
        return route

    first_c, first_w, route = _cpu_wall(lambda: query(scene.start, scene.target))
    # A later query: S and T swapped (what a drag costs once the caches are warm).
    queries = [_cpu_wall(lambda: query(scene.target, scene.start)) for _ in range(repeats)]
    query_c, query_w, _ = sorted(queries, key=lambda r: r[0])[len(queries) // 2]
    return {
        "scene": spec, "obstacles": len(scene.obstacles),
        "vertices": sum(len(o.exterior.coords) - 1 for o in scene.obstacles),
        "links": len(fs.links), "cells": len(fs.cells),
        "load_s": load_c, "load_wall_s": load_w,
        "build_s": build_c, "build_wall_s": build_w,
        "first_query_s": first_c, "first_query_wall_s": first_w,
        "query_s": query_c, "query_wall_s": query_w,
        "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "dijkstra": route.dijkstra.length,
        "corridor": route.corridor.length if route.corridor else None,
        "global": route.global_opt.length if route.global_opt else None,
    }


def measure_cli(spec: str) -> dict:
    """``antlink solve FILE --json`` in a child process: wall, CPU and peak memory."""
    data = _scene_data(spec)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"{spec}.json"
        path.write_text(json.dumps(data))
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        w0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "planner.cli", "solve", str(path),
                               "--json"], capture_output=True, text=True, cwd=ROOT)
        wall = time.perf_counter() - w0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        # The same without the colony: the geometry alone (free space and both optima).
        g0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        w1 = time.perf_counter()
        geom = subprocess.run([sys.executable, "-m", "planner.cli", "solve", str(path),
                               "--json", "--no-colony"], capture_output=True, text=True,
                              cwd=ROOT)
        geom_wall = time.perf_counter() - w1
        g1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = {"scene": spec, "exit": proc.returncode, "cli_wall_s": wall,
           "cli_cpu_s": (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime),
           "cli_peak_mb": after.ru_maxrss / 1024,
           "geom_exit": geom.returncode, "geom_wall_s": geom_wall,
           "geom_cpu_s": (g1.ru_utime - g0.ru_utime) + (g1.ru_stime - g0.ru_stime)}
    if proc.returncode == 0:
        res = json.loads(proc.stdout)
        out["aco"] = res.get("aco", {}).get("length")
        out["global"] = (res.get("optimum") or {}).get("global_length")
    else:
        out["stderr"] = proc.stderr.strip().splitlines()[-1:] if proc.stderr else []
    return out


def _child(args: list[str]) -> dict:
    proc = subprocess.run([sys.executable, __file__, *args], capture_output=True, text=True)
    if proc.returncode != 0:
        return {"scene": args[-1], "error": (proc.stderr.strip().splitlines() or ["?"])[-1]}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def slope(xs: list[float], ys: list[float]) -> float:
    """Least-squares slope of log(y) on log(x): the growth exponent."""
    lx = [math.log(x) for x in xs]
    ly = [math.log(max(y, 1e-9)) for y in ys]
    mx, my = sum(lx) / len(lx), sum(ly) / len(ly)
    num = sum((a - mx) * (b - my) for a, b in zip(lx, ly))
    den = sum((a - mx) ** 2 for a in lx)
    return num / den if den else float("nan")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--sizes", type=int, nargs="*", default=[10, 50, 100, 200, 1000, 10000])
    ap.add_argument("--star", type=int, nargs="*", default=[1000, 3000],
                    help="vertex counts of the one-polygon scenes (star, circle and wavy)")
    ap.add_argument("--cli", action="store_true", help="also time `antlink solve` end to end")
    ap.add_argument("--json", action="store_true", help="print rows as JSON lines")
    ap.add_argument("--one", help=argparse.SUPPRESS)
    ap.add_argument("--one-cli", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        print(json.dumps(measure_one(args.one, args.repeats)))
        return 0
    if args.one_cli:
        print(json.dumps(measure_cli(args.one_cli)))
        return 0

    specs = ["paper", "paper-auto"] + [f"forest-{n}" for n in args.sizes] + \
        [f"{kind}-{n}" for kind in ("star", "circle", "wavy") for n in args.star]
    rows = []
    for spec in specs:
        big = spec.startswith(("forest-1000", "star-", "circle-", "wavy-")) or \
            spec.endswith("0000")
        row = _child(["--repeats", str(1 if big else args.repeats), "--one", spec])
        if args.cli and "error" not in row:
            row.update({k: v for k, v in _child(["--one-cli", spec]).items() if k != "scene"})
        rows.append(row)
        print(json.dumps(row) if args.json else f"# {spec} done", file=sys.stderr, flush=True)
    if args.json:
        for r in rows:
            print(json.dumps(r))
        return 0
    load = os.getloadavg()
    print(f"# {platform.processor() or platform.machine()}, Python {platform.python_version()}, "
          f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} at the end")
    print("| scene | obstacles | vertices | links | load s | build s (wall) | first query s "
          "(wall) | query s (wall) | peak MB |" + (" solve CLI s cpu / wall | CLI peak MB | "
                                                   "--no-colony s cpu / wall |"
                                                   if args.cli else ""))
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|" + ("---:|---:|---:|" if args.cli
                                                           else ""))
    for r in rows:
        if "error" in r:
            print(f"| {r['scene']} | error: {r['error']} |")
            continue
        line = (f"| {r['scene']} | {r['obstacles']} | {r['vertices']} | {r['links']} | "
                f"{r['load_s']:.2f} | {r['build_s']:.3f} ({r['build_wall_s']:.3f}) | "
                f"{r['first_query_s']:.3f} ({r['first_query_wall_s']:.3f}) | "
                f"{r['query_s']:.3f} ({r['query_wall_s']:.3f}) | {r['peak_mb']:.0f} |")
        if args.cli:
            line += (f" {r.get('cli_cpu_s', float('nan')):.1f} / "
                     f"{r.get('cli_wall_s', float('nan')):.1f} (exit {r.get('exit')}) | "
                     f"{r.get('cli_peak_mb', float('nan')):.0f} | "
                     f"{r.get('geom_cpu_s', float('nan')):.1f} / "
                     f"{r.get('geom_wall_s', float('nan')):.1f} |")
        print(line)
    forest = [r for r in rows if r["scene"].startswith("forest-") and "error" not in r
              and r["obstacles"] >= 50]
    if len(forest) >= 2:
        n = [r["obstacles"] for r in forest]
        print()
        print(f"Growth exponents over forests of {n[0]}..{n[-1]} obstacles (time ~ n^k): "
              f"build {slope(n, [r['build_s'] for r in forest]):.2f}, first query "
              f"{slope(n, [r['first_query_s'] for r in forest]):.2f}, query "
              f"{slope(n, [r['query_s'] for r in forest]):.2f}, peak memory "
              f"{slope(n, [r['peak_mb'] for r in forest]):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
