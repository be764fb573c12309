"""The paper's table on scenes/paper.json, Table I parameters, 30 seeds per configuration.

    python benchmarks/paper_table.py [--seeds 30] [--out FILE]
    python benchmarks/paper_table.py --sweep [--sweep-seeds 10] [--out FILE]
    python benchmarks/paper_table.py --convergence [--seeds 30] [--out FILE]
    python benchmarks/paper_table.py --ablate [--sweep-seeds 10] [--out FILE]
    python benchmarks/paper_table.py --reliability [--seeds 30] [--out FILE]
    python benchmarks/paper_table.py --scenes [--sweep-seeds 10] [--out FILE]
    python benchmarks/paper_table.py --plot docs/aco-m10.png [--seed 0]

``--reliability``: paper route, paper grid, Nc 500, m in {5, 10, 20, 40}: how many seeds end
at the exact grid optimum (relative 1e-9), for the classic variant, the improved variant with
the paper's dynamics only, and with each of our additions (restart, MMAS, local search).
``--scenes``: every shipped scene, default grid, m 40: the gap decomposition (Dijkstra ->
grid optimum -> corridor optimum -> global optimum) and each variant's gap to the grid
optimum. ``--plot``: best so far, iteration best and the stagnation measure per iteration of
one paper-grid run with m = 10, with and without the stagnation response.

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

from planner.colony.colony import run_colony
from planner.colony.graph import grid_lambdas  # noqa: E402
from planner.colony.params import ColonyParams  # noqa: E402

PAPER_LENGTH = 173.8837
PAPER_ITERATION = 98


def grid_optimum(start, target, portals, grid) -> float:
    """Exact shortest path whose points all lie on the grid (planner/search/grid_optimum.py)."""
    from planner.search.grid_optimum import grid_optimum as exact

    return exact(start, target, portals, np.asarray(grid, float)).length


OURS_OFF = {"restart": "off", "mmas": "off", "local_search": "off"}
RELIABILITY = [
    ("classic (formulas 4-7)", {"variant": "classic"}),
    ("improved, paper's dynamics only", OURS_OFF),
    ("improved + restart", {"mmas": "off", "local_search": "off"}),
    ("improved + MMAS", {"restart": "off", "local_search": "off"}),
    ("improved + MMAS + restart", {"local_search": "off"}),
    ("improved + MMAS + local search, restart off", {"restart": "off"}),
    ("**improved, default (MMAS + restart + local search)**", {}),
]


def reliability(seeds: int) -> list[str]:
    """Seeds at the paper grid's optimum, per colony size and configuration."""
    scene, route, _ = _route("paper")
    args = (scene.start, scene.target, route.portals, scene.obstacles)
    cap = grid_optimum(scene.start, scene.target, route.portals, grid_lambdas("paper"))
    ms = (5, 10, 20, 40)
    lines = [f"paper grid optimum {cap:.4f}; cells: seeds at it (of {seeds}) / median / worst "
             "/ median restarts", "",
             "| colony | " + " | ".join(f"m = {m}" for m in ms) + " |",
             "|---|" + "---|" * len(ms)]
    print("\n".join(lines), flush=True)
    for label, changes in RELIABILITY:
        cells = []
        for m in ms:
            runs = [run_colony(*args, ColonyParams(grid="paper", ants=m, seed=k, **changes))
                    for k in range(seeds)]
            L = [r["length"] for r in runs]
            hits = sum(x <= cap * (1 + 1e-9) for x in L)
            cells.append(f"{hits}/{seeds} / {statistics.median(L):.4f} / {max(L):.4f} / "
                         f"{statistics.median(r['restarts'] for r in runs):g}")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
        print(lines[-1], flush=True)
    return lines


def scenes(seeds: int) -> list[str]:
    """Gap decomposition of every shipped scene and each variant's gap to its grid optimum."""
    from planner.formats.load import list_scenes
    from planner.search.grid_optimum import gap_decomposition

    lines = ["| scene | links | Dijkstra | grid optimum | corridor | global | Dijkstra->grid "
             "| grid->corridor | corridor->global | classic: at opt / median / worst gap "
             "| improved, paper's dynamics | **improved (default)** | default, refine: "
             "median / worst gap to corridor |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    print("\n".join(lines), flush=True)
    for path in list_scenes():
        scene, route, _ = _route(path.stem)
        if not route.reachable:
            continue
        args = (scene.start, scene.target, route.portals, scene.obstacles)
        g = grid_optimum(scene.start, scene.target, route.portals, grid_lambdas(11))
        dj, cor, glo = route.dijkstra.length, route.corridor.length, route.global_opt.length
        gaps = gap_decomposition(dj, g, cor, glo)
        cells = []
        for changes in ({"variant": "classic"}, OURS_OFF, {}):
            L = [run_colony(*args, ColonyParams(seed=k, **changes))["length"]
                 for k in range(seeds)]
            hits = sum(x <= g * (1 + 1e-9) for x in L)
            cells.append(f"{hits}/{seeds} / {100 * (statistics.median(L) / g - 1):.4f} % / "
                         f"{100 * (max(L) / g - 1):.4f} %")
        R = [run_colony(*args, ColonyParams(seed=k, refine=True))["length"]
             for k in range(seeds)]
        cells.append(f"{100 * (statistics.median(R) / cor - 1):.4f} % / "
                     f"{100 * (max(R) / cor - 1):.4f} %")
        lines.append(
            f"| {scene.name} | {len(route.portals)} | {dj:.4f} | {g:.4f} | {cor:.4f} "
            f"| {glo:.4f} | {gaps['dijkstra_to_grid']:.3f} % | {gaps['grid_to_corridor']:.3f} % "
            f"| {gaps['corridor_to_global']:.3f} % | " + " | ".join(cells) + " |")
        print(lines[-1], flush=True)
    return lines


def plot(path: Path, seed: int) -> list[str]:
    """Best so far, iteration best and stagnation per iteration, m = 10, paper grid."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from planner.colony.colony import Colony

    scene, route, _ = _route("paper")
    cap = grid_optimum(scene.start, scene.target, route.portals, grid_lambdas("paper"))
    configs = [("improved, default", {}), ("improved, MMAS + restart, no local search",
                                           {"local_search": "off"}),
               ("improved, paper's dynamics only", OURS_OFF)]
    fig, axes = plt.subplots(len(configs), 1, figsize=(9, 3.0 * len(configs)), sharex=True)
    lines = []
    for ax, (label, changes) in zip(axes, configs):
        c = Colony(scene.start, scene.target, route.portals, scene.obstacles,
                   ColonyParams(grid="paper", ants=10, seed=seed, **changes))
        restarts = []
        while not c.done:
            if c.step().restarted:
                restarts.append(c.snapshot.iteration)
        snap = c.snapshot
        it = np.arange(1, snap.iteration + 1)
        ax.plot(it, snap.iter_best_history, lw=0.6, color="tab:orange", label="iteration best")
        ax.plot(it, snap.history, lw=1.6, color="tab:blue", label="best so far")
        ax.axhline(cap, color="k", ls=":", lw=0.8, label=f"grid optimum {cap:.4f}")
        for r in restarts:
            ax.axvline(r, color="tab:red", lw=0.5, alpha=0.5)
        ax.set_ylabel("length (m)")
        ax.set_ylim(cap - 1, max(cap + 12, float(np.percentile(snap.iter_best_history, 95))))
        ax2 = ax.twinx()
        ax2.plot(it, snap.stagnation_history, lw=0.6, color="tab:green", label="stagnation")
        ax2.set_ylim(0, 1.05)
        ax2.set_ylabel("stagnation")
        ax.set_title(f"{label}: best {snap.best_length:.4f} at iteration "
                     f"{snap.best_iteration}, {len(restarts)} restarts (red)", fontsize=9)
        h1, l1 = ax.get_legend_handles_labels()
        h2, l2 = ax2.get_legend_handles_labels()
        ax.legend(h1 + h2, l1 + l2, fontsize=7, loc="upper right")
        lines.append(f"{label}: best {snap.best_length:.4f} at {snap.best_iteration}, "
                     f"{len(restarts)} restarts")
    axes[-1].set_xlabel("iteration")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    lines.append(f"wrote {path}")
    print("\n".join(lines))
    return lines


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
    from planner.formats.load import load_scene
    from planner.freespace.build import build_free_space
    from planner.search.route import plan_route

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
    """Refine's implementation constants, one change at a time (planner.colony.constants,
    which the colony reads as attributes)."""
    import planner.colony.constants as aco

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
    ap.add_argument("--reliability", action="store_true", help="seeds at the grid optimum")
    ap.add_argument("--scenes", action="store_true", help="gap decomposition per scene")
    ap.add_argument("--plot", type=Path, default=None, help="PNG of one m = 10 paper run")
    ap.add_argument("--seed", type=int, default=0, help="seed of --plot")
    ap.add_argument("--out", type=Path, default=None)
    ns = ap.parse_args(argv)
    if ns.sweep or ns.convergence or ns.ablate or ns.reliability or ns.scenes or ns.plot:
        if ns.plot:
            lines = plot(ns.plot, ns.seed)
        elif ns.reliability:
            lines = reliability(ns.seeds)
        elif ns.scenes:
            lines = scenes(ns.sweep_seeds)
        elif ns.sweep:
            lines = sweep(ns.sweep_seeds)
        elif ns.ablate:
            lines = ablate(ns.sweep_seeds)
        else:
            lines = convergence(ns.seeds)
        if ns.out:
            ns.out.write_text("\n".join(lines) + "\n")
        return 0

    from planner.formats.load import load_scene
    from planner.freespace.build import build_free_space
    from planner.search.route import plan_route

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
