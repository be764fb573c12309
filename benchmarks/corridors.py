"""Corridors beyond Dijkstra's (issue 11): gain per scene and time against K.

Usage::

    python benchmarks/corridors.py                 # every table (a few minutes on 2 cores)
    python benchmarks/corridors.py --part shipped  # or heldout, time

Tables (markdown, for docs/aco-results.md):

* ``shipped``: every shipped scene, K in 1, 2, 4, 8, 16, ``--refine``, seeds 0-2: the median
  final length, its gap to the global optimum, and the median CPU time of the colonies
  (``time.process_time``) next to that of the candidates (Yen on the finer graph).
* ``heldout``: scenes made by ``tests/support/heldout_scenes.py`` (random convex obstacles and
  game-map-like city blocks, never tuned on), four random queries each, K = 1 and 8 with
  ``--refine``: median of 3 seeds against the global optimum.
* ``time``: the paper scene at the defaults (the paper's Table I), K = 1 against K = 8:
  colony time, candidate time, iterations spent.

The exact optima are computed only to be printed beside the results (yardsticks).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from planner.colony.corridor_search import run_corridors  # noqa: E402
from planner.colony.params import ColonyParams  # noqa: E402
from planner.freespace.build import build_free_space  # noqa: E402
from planner.runs.problem import problem_for, scene_names  # noqa: E402
from planner.scene.validate import scene_from_dict  # noqa: E402
from planner.search.corridors import candidate_corridors  # noqa: E402
from planner.search.route import plan_route  # noqa: E402
from tests.support.heldout_scenes import city_scene, queries, random_scene  # noqa: E402

KS = (1, 2, 4, 8, 16)
SEEDS = (0, 1, 2)


def solve(fs, route, params: ColonyParams) -> dict:
    """One run: candidates and colonies, with their CPU and wall times."""
    c0, w0 = time.process_time(), time.perf_counter()
    cands = candidate_corridors(fs, route, params.corridors)
    c1, w1 = time.process_time(), time.perf_counter()
    aco, rows = run_corridors(route.start, route.target, cands, fs.scene.obstacles, params)
    c2, w2 = time.process_time(), time.perf_counter()
    return {"length": aco["length"], "winner": aco["corridor"], "tried": len(rows),
            "cand_cpu": c1 - c0, "colony_cpu": c2 - c1, "colony_wall": w2 - w1,
            "cand_wall": w1 - w0, "iterations": aco["iterations_total"]}


def gap(length: float, ref: float) -> float:
    return 100.0 * (length / ref - 1.0)


def shipped() -> None:
    print("| scene | K | corridors | median length | gap to global | winner (seeds 0-2) | "
          "colony CPU s | candidates CPU s |")
    print("|---|---|---|---|---|---|---|---|")
    for name in scene_names():
        pr = problem_for(name)
        fs = pr.free_space
        route = plan_route(fs, pr.scene.start, pr.scene.target)
        glob = route.global_opt.length
        for k in KS:
            runs = [solve(fs, route, ColonyParams(refine=True, corridors=k, seed=s))
                    for s in SEEDS]
            med = statistics.median(r["length"] for r in runs)
            print(f"| {name} | {k} | {runs[0]['tried']} | {med:.4f} | {gap(med, glob):+.4f} % "
                  f"| {' '.join(str(r['winner']) for r in runs)} "
                  f"| {statistics.median(r['colony_cpu'] for r in runs):.2f} "
                  f"| {statistics.median(r['cand_cpu'] for r in runs):.3f} |", flush=True)


def heldout(scenes: range = range(4), per_scene: int = 4) -> None:
    print("| scene | query | Dijkstra corridor gap | K = 1 median gap | K = 8 median gap | "
          "winners |")
    print("|---|---|---|---|---|---|")
    within = {1: 0, 8: 0}
    total = 0
    for make in (random_scene, city_scene):
        for seed in scenes:
            data = make(seed)
            fs = build_free_space(scene_from_dict(data, f"{data['name']}.json"))
            for q, (s, t) in enumerate(queries(data, per_scene, seed)):
                route = plan_route(fs, s, t)
                if not route.reachable:
                    continue
                glob = route.global_opt.length
                total += 1
                med = {}
                wins = ""
                for k in (1, 8):
                    runs = [solve(fs, route, ColonyParams(refine=True, corridors=k, seed=sd))
                            for sd in SEEDS]
                    med[k] = statistics.median(r["length"] for r in runs)
                    within[k] += gap(med[k], glob) <= 0.1
                    if k == 8:
                        wins = " ".join(str(r["winner"]) for r in runs)
                print(f"| {data['name']} | {q} | {gap(route.corridor.length, glob):+.3f} % "
                      f"| {gap(med[1], glob):+.4f} % | {gap(med[8], glob):+.4f} % | {wins} |",
                      flush=True)
    print(f"\nwithin 0.1 % of the global optimum (median of 3 seeds): K = 1: {within[1]} of "
          f"{total}, K = 8: {within[8]} of {total}")


def paper_time(repeats: int = 5) -> None:
    pr = problem_for("paper")
    fs = pr.free_space
    route = plan_route(fs, pr.scene.start, pr.scene.target)
    print("| K | colony CPU s (median of 5) | colony wall s | candidates CPU s | "
          "iterations spent | ratio to K = 1 (colony CPU) |")
    print("|---|---|---|---|---|---|")
    base = None
    for k in KS:
        runs = [solve(fs, route, ColonyParams(corridors=k)) for _ in range(repeats)]
        cpu = statistics.median(r["colony_cpu"] for r in runs)
        base = cpu if base is None else base
        print(f"| {k} | {cpu:.3f} | {statistics.median(r['colony_wall'] for r in runs):.3f} "
              f"| {statistics.median(r['cand_cpu'] for r in runs):.4f} | {runs[0]['iterations']}"
              f" | {cpu / base:.2f} |", flush=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=("shipped", "heldout", "time", "all"), default="all")
    ap.add_argument("--heldout-seeds", type=int, nargs=2, default=(0, 4), metavar=("FROM", "TO"),
                    help="scene seeds FROM..TO-1 of each held-out family (default 0 4)")
    args = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} at start", flush=True)
    if args.part in ("time", "all"):
        paper_time()
    if args.part in ("shipped", "all"):
        print()
        shipped()
    if args.part in ("heldout", "all"):
        print()
        heldout(range(*args.heldout_seeds))
    print(f"\nload average {os.getloadavg()[0]:.2f} at the end")
    return 0


if __name__ == "__main__":
    sys.exit(main())
