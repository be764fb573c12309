"""The paper's table on scenes/paper.json, Table I parameters, 30 seeds per configuration.

    python benchmarks/paper_table.py [--seeds 30] [--out FILE]
    python benchmarks/paper_table.py --sweep [--sweep-seeds 10] [--out FILE]
    python benchmarks/paper_table.py --convergence [--seeds 30] [--out FILE]
    python benchmarks/paper_table.py --ablate [--sweep-seeds 10] [--out FILE]

Prints a markdown table: Dijkstra length, and for each colony configuration (variant x grid x
global-update handling, plus refine) the best / median / worst best length, the median
iteration at which the best was first reached, how many runs reach the paper's 173.8837 m,
the median gap to the corridor optimum and the median colony time. It also gives the exact
best path each grid can hold (dynamic programming over the layers), so a grid's cap is
visible. The paper reports Dijkstra 229.0611 m, improved ACO 173.8837 m at iteration 98.

``--sweep`` is the evidence for the defaults the paper does not give (docs/parameters.md):
one parameter at a time around the defaults, it reports the improved colony's median best and
median iteration on the paper route (paper grid and 11-point grid), and the median gap of the
refined colony on the two longest shipped routes (forest, maze) to their corridor optima.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from planner.aco import grid_lambdas, run_colony  # noqa: E402
from planner.params import ColonyParams  # noqa: E402

PAPER_LENGTH = 173.8837
PAPER_ITERATION = 98


def grid_optimum(start, target, portals, grid) -> float:
    """Exact shortest path whose points all lie on the grid (DP over the layers)."""
    pts = [np.asarray(start, float)[None]]
    pts += [p[0] + (p[1] - p[0]) * np.asarray(grid)[:, None] for p in portals]
    pts += [np.asarray(target, float)[None]]
    cost = np.zeros(1)
    for a, b in zip(pts[:-1], pts[1:]):
        cost = (cost[:, None] + np.sqrt(((a[:, None] - b[None]) ** 2).sum(-1))).min(axis=0)
    return float(cost[0])


CONFIGS = [
    # label, params changes
    ("classic", {"variant": "classic"}),
    ("improved, global_update=classic", {"global_update": "classic"}),
    ("improved, global_update=paper", {"global_update": "paper"}),
    ("improved, global_update=floor (default)", {}),
]


SWEEP = {
    "q": [1.0, 10.0, 100.0, 1000.0, 10000.0],
    "delta": [0.5, 0.7, 0.9, 1.0],
    "mu0": [1.0, 1.5, 2.0, 3.0],
    "epsilon": [0.0, 0.25, 0.5, 1.0, 2.0],
    "global_update": ["paper", "floor", "classic"],
}


def _route(name: str):
    from planner.freespace import build_free_space
    from planner.route import plan_route
    from planner.scene import load_scene

    scene = load_scene(name)
    route = plan_route(build_free_space(scene), scene.start, scene.target)
    # reference: the exact grid-DP optimum on a 2001-point grid (the corridor optimum up to
    # the grid step; robust even where a funnel implementation may disagree)
    ref = min(route.corridor.length,
              grid_optimum(scene.start, scene.target, route.portals, np.linspace(0, 1, 2001)))
    return scene, route, ref


def sweep(seeds: int) -> list[str]:
    paper = _route("paper")
    long_routes = [_route(n) for n in ("forest", "maze")]
    lines = [
        "| parameter | value | paper grid: median best / median iteration | grid 11: median "
        "best | refine, median gap: forest / maze |",
        "|---|---|---|---|---|",
    ]
    print("\n".join(lines), flush=True)
    for name, values in SWEEP.items():
        for value in values:
            base = ColonyParams().replace(**{name: value})
            scene, route, _ = paper
            args = (scene.start, scene.target, route.portals, scene.obstacles)
            pg = [run_colony(*args, base.replace(grid="paper", seed=k)) for k in range(seeds)]
            g11 = [run_colony(*args, base.replace(seed=k))["length"] for k in range(seeds)]
            gaps = []
            for sc, rt, ref in long_routes:
                L = [run_colony(sc.start, sc.target, rt.portals, sc.obstacles,
                                base.replace(refine=True, seed=k))["length"]
                     for k in range(seeds)]
                gaps.append(100 * (statistics.median(L) / ref - 1))
            mark = " (default)" if value == getattr(ColonyParams(), name) else ""
            row = (f"| {name} | {value}{mark} "
                   f"| {statistics.median(r['length'] for r in pg):.4f} / "
                   f"{statistics.median(r['best_iteration'] for r in pg):g} "
                   f"| {statistics.median(g11):.4f} | {gaps[0]:.4f} % / {gaps[1]:.4f} % |")
            lines.append(row)
            print(row, flush=True)
    return lines


CHECKPOINTS = (1, 2, 3, 5, 10, 20, 50, 100, 200, 500)


def convergence(seeds: int) -> list[str]:
    """Median best-so-far at a few iterations (the paper's figure 4, as numbers)."""
    scene, route, _ = _route("paper")
    args = (scene.start, scene.target, route.portals, scene.obstacles)
    lines = [
        "| grid | colony | " + " | ".join(f"it {c}" for c in CHECKPOINTS) + " |",
        "|---|---|" + "---|" * len(CHECKPOINTS),
    ]
    configs = [("classic", {"variant": "classic"}), ("improved (default)", {}),
               ("improved, global_update=paper", {"global_update": "paper"}),
               ("improved, refine", {"refine": True})]
    for grid in ("paper", 11):
        for label, changes in configs:
            if grid == "paper" and "refine" in changes:
                continue
            hs = np.array([run_colony(*args, ColonyParams(grid=grid, seed=k, **changes))[
                "history"] for k in range(seeds)])
            med = np.median(hs, axis=0)
            lines.append(f"| {grid} | {label} | "
                         + " | ".join(f"{med[c - 1]:.4f}" for c in CHECKPOINTS) + " |")
            print(lines[-1], flush=True)
    return lines


ABLATIONS = [
    {}, {"REFINE_LOOKAHEAD": False}, {"GAMMA_FIRST_STAGE_ONLY": False},
    {"REFINE_PATIENCE": 5}, {"REFINE_SHRINK": 0.7}, {"REFINE_BOOST": 5.0},
    {"TAU_MIN_REL": 1e-2},
]


def ablate(seeds: int) -> list[str]:
    """Refine's implementation constants, one change at a time (planner.aco module constants)."""
    import planner.aco as aco

    routes = {n: _route(n) for n in ("forest", "maze", "touching")}
    lines = ["| change | " + " | ".join(routes) + " |", "|---|" + "---|" * len(routes)]
    print("\n".join(lines), flush=True)
    for change in ABLATIONS:
        saved = {k: getattr(aco, k) for k in change}
        for k, v in change.items():
            setattr(aco, k, v)
        cells = []
        for sc, rt, ref in routes.values():
            gaps = [100 * (run_colony(sc.start, sc.target, rt.portals, sc.obstacles,
                                      ColonyParams(refine=True, seed=k))["length"] / ref - 1)
                    for k in range(seeds)]
            cells.append(f"{statistics.median(gaps):.4f} % / {max(gaps):.3f} %")
        for k, v in saved.items():
            setattr(aco, k, v)
        label = ", ".join(f"{k}={v}" for k, v in change.items()) or "none (final)"
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
        print(lines[-1], flush=True)
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=30)
    ap.add_argument("--sweep", action="store_true", help="the parameter sweep instead")
    ap.add_argument("--sweep-seeds", type=int, default=10)
    ap.add_argument("--convergence", action="store_true", help="median best per iteration")
    ap.add_argument("--ablate", action="store_true", help="refine constants, one at a time")
    ap.add_argument("--out", type=Path, default=None)
    ns = ap.parse_args(argv)
    if ns.sweep or ns.convergence or ns.ablate:
        if ns.sweep:
            lines = sweep(ns.sweep_seeds)
        elif ns.ablate:
            lines = ablate(ns.sweep_seeds)
        else:
            lines = convergence(ns.seeds)
        if ns.out:
            ns.out.write_text("\n".join(lines) + "\n")
        return 0

    from planner.freespace import build_free_space
    from planner.route import plan_route
    from planner.scene import load_scene

    scene = load_scene("paper")
    route = plan_route(build_free_space(scene), scene.start, scene.target)
    s, t = np.asarray(scene.start, float), np.asarray(scene.target, float)
    portals = np.asarray(route.portals, float)
    corridor = route.corridor.length
    lines = [
        f"Dijkstra {route.dijkstra.length:.4f} m (paper 229.0611); corridor optimum "
        f"{corridor:.4f} m; global optimum {route.global_opt.length:.4f} m; "
        f"links {[k + 1 for k in route.link_ids]}",
        "",
        "| grid | colony | best | median | worst | median iteration of best "
        f"| runs <= {PAPER_LENGTH} | median gap to corridor | median ms |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    print("\n".join(lines), flush=True)
    for grid in ("paper", 11):
        cap = grid_optimum(s, t, portals, grid_lambdas(grid))
        configs = CONFIGS + ([("improved, refine", {"refine": True})] if grid == 11 else [])
        for label, changes in configs:
            runs = [run_colony(s, t, portals, scene.obstacles,
                               ColonyParams(grid=grid, seed=k, **changes))
                    for k in range(ns.seeds)]
            L = [r["length"] for r in runs]
            med = statistics.median(L)
            row = (
                f"| {grid} (best on grid {cap:.4f}) | {label} | {min(L):.4f} | {med:.4f} "
                f"| {max(L):.4f} | {statistics.median(r['best_iteration'] for r in runs):g} "
                f"| {sum(x <= PAPER_LENGTH for x in L)}/{len(L)} "
                f"| {100 * (med / corridor - 1):.4f} % "
                f"| {1000 * statistics.median(r['elapsed_s'] for r in runs):.0f} |"
            )
            lines.append(row)
            print(row, flush=True)
    if ns.out:
        ns.out.write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
