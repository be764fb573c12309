"""The study behind ``antlink bench``: variants x grids x seeds of the colony over scenes.

Writes ``runs.csv`` (one row per run) and ``summary.csv`` into ``--out``, prints a summary table
(best, median, worst length, median gap to the corridor and global optima, median iteration of
the best, median colony time) and, if matplotlib is installed (optional extra ``plot``), a
convergence plot ``convergence.png`` (median best-so-far per iteration, one panel per scene).
A progress bar goes to stderr (plain lines when it is not a terminal).

A preset of the study engine behind ``antlink sweep`` (``planner/study/engine.py``): the study is
scenes x variants x grids x refines on one set of base parameters, seeds ``--seed`` ..
``--seed + N - 1``; runs go to ``--out/study.sqlite`` as they finish, so an interrupted bench
resumes where it stopped, and run on every core (``--workers``, ``--scheduler``).

The command line (flags, exit codes) is ``planner/cli/bench.py``; this module builds the study
(:func:`bench_study`) and writes its tables and plot (:func:`write_bench`).
"""

from __future__ import annotations

import csv
import statistics
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from planner.colony.params import ColonyParams, GridValue
from planner.study.design import Study, params_key
from planner.study.engine import gap_pct
from planner.study.store import StudyStore

if TYPE_CHECKING:
    from planner.study.engine import SceneInfo, StudyOutcome

__all__ = ["bench_study", "write_bench", "RUN_FIELDS", "SUMMARY_FIELDS"]

RUN_FIELDS = (
    "scene", "variant", "grid", "refine", "seed", "length", "best_iteration", "iterations",
    "restarts", "elapsed_s", "dijkstra", "grid_optimum", "corridor", "global", "gap_grid_pct",
    "gap_corridor_pct", "gap_global_pct",
)
SUMMARY_FIELDS = (
    "scene", "variant", "grid", "refine", "runs", "at_grid_optimum", "best", "median", "worst",
    "dijkstra", "grid_optimum", "corridor", "global", "gap_grid_pct", "worst_gap_grid_pct",
    "gap_corridor_pct", "gap_global_pct", "median_best_iteration", "median_elapsed_ms",
)
GRID_OPTIMUM_RTOL = 1e-9
"""A run counts as "at the grid optimum" within this relative tolerance."""


def _fmt(x: float | None, digits: int = 4) -> str:
    return "-" if x is None or not np.isfinite(x) else f"{x:.{digits}f}"


def bench_study(base: ColonyParams, scenes: Sequence[str], seeds: int,
                variants: Sequence[str], grids: Sequence[GridValue],
                refines: Sequence[bool] | None = None) -> Study:
    """The study ``antlink bench`` runs: its variants x grids x refines on the base parameters
    (``refines`` None: the base's ``refine`` alone).

    Seeds are consecutive (``base.seed`` .. ``base.seed + seeds - 1``), as bench always
    documented, so a bench run is the same runs as ``antlink solve --seed K`` for each K.
    """
    values = base.to_dict()
    params: dict[str, Any] = {k: (v,) for k, v in values.items() if k != "seed"}
    params.update(variant=tuple(variants), grid=tuple(grids),
                  refine=tuple([values["refine"]] if refines is None else refines))
    return Study(scenes=tuple(scenes), params=params, seeds=seeds, seed=values["seed"],
                 seeding="consecutive")


def write_bench(study: Study, scenes: list[SceneInfo], outcome: StudyOutcome, out: Path,
                plot: bool = True) -> None:
    """The stored runs of a finished bench study as ``out/runs.csv`` and ``out/summary.csv``,
    the summary table printed, and (``plot``, with matplotlib) ``out/convergence.png``."""
    with StudyStore(out) as store:
        stored = store.rows(outcome.keys)
    order = {pk: i for i, pk in enumerate(params_key(v) for v in study.variants())}
    names = {s.hash: i for i, s in enumerate(scenes)}
    stored.sort(key=lambda r: (names[r["scene_hash"]], order[r["params"]], r["run_index"]))
    rows: list[dict[str, Any]] = []
    histories: dict[tuple, list[list[float]]] = {}
    for r in stored:
        rows.append({
            "scene": r["scene"], "variant": r["variant"], "grid": _grid(r["grid"]),
            "refine": r["refine"], "seed": r["seed"], "length": r["length"],
            "best_iteration": r["best_iteration"], "iterations": r["iterations"],
            "restarts": r["restarts"], "elapsed_s": r["elapsed_s"], "dijkstra": r["dijkstra"],
            "grid_optimum": r["grid_optimum"], "corridor": r["corridor"],
            "global": r["global_optimum"], "gap_grid_pct": r["gap_grid_pct"],
            "gap_corridor_pct": r["gap_corridor_pct"], "gap_global_pct": r["gap_global_pct"],
        })
        key = (r["scene"], r["variant"], _grid(r["grid"]), r["refine"])
        histories.setdefault(key, []).append(r["history"])
    with open(out / "runs.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=RUN_FIELDS)
        writer.writeheader()
        writer.writerows(rows)
    summary = _summarise(rows)
    with open(out / "summary.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=SUMMARY_FIELDS)
        writer.writeheader()
        writer.writerows(summary)
    _print_summary(summary)
    print(f"wrote {out / 'runs.csv'} and {out / 'summary.csv'} "
          f"(every run: {outcome.store_path})")
    if plot:
        _plot(histories, out / "convergence.png")


def _grid(value: Any) -> int | str:
    """A grid as bench prints it: ``11`` or ``paper`` (SQLite may hand back either type)."""
    return value if value == "paper" else int(value)


def _summarise(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["scene"], r["variant"], r["grid"], r["refine"]), []).append(r)
    out = []
    for (scene, variant, grid, refine), rs in groups.items():
        lengths = [r["length"] for r in rs]
        med = statistics.median(lengths)
        g_opt = rs[0]["grid_optimum"]
        hits = sum(r["length"] <= g_opt * (1.0 + GRID_OPTIMUM_RTOL) for r in rs)
        out.append({
            "scene": scene, "variant": variant, "grid": grid, "refine": refine, "runs": len(rs),
            "at_grid_optimum": hits, "best": min(lengths), "median": med,
            "worst": max(lengths), "dijkstra": rs[0]["dijkstra"], "grid_optimum": g_opt,
            "corridor": rs[0]["corridor"], "global": rs[0]["global"],
            "gap_grid_pct": gap_pct(med, g_opt),
            "worst_gap_grid_pct": gap_pct(max(lengths), g_opt),
            "gap_corridor_pct": 100.0 * (med / rs[0]["corridor"] - 1.0),
            "gap_global_pct": 100.0 * (med / rs[0]["global"] - 1.0),
            "median_best_iteration": statistics.median(r["best_iteration"] for r in rs),
            "median_elapsed_ms": 1000.0 * statistics.median(r["elapsed_s"] for r in rs),
        })
    return out


def _print_summary(summary: list[dict[str, Any]]) -> None:
    head = ("scene", "variant", "grid", "refine", "runs", "at_opt", "best", "median", "worst",
            "dijkstra", "grid_opt", "corridor", "gap_grid%", "worst_grid%", "gap_c%", "gap_g%",
            "iter", "ms")
    table = [head]
    for s in summary:
        table.append((
            s["scene"], s["variant"], str(s["grid"]), "on" if s["refine"] else "off",
            str(s["runs"]), str(s["at_grid_optimum"]), _fmt(s["best"]), _fmt(s["median"]),
            _fmt(s["worst"]), _fmt(s["dijkstra"]), _fmt(s["grid_optimum"]), _fmt(s["corridor"]),
            _fmt(s["gap_grid_pct"], 4), _fmt(s["worst_gap_grid_pct"], 4),
            _fmt(s["gap_corridor_pct"], 3),
            _fmt(s["gap_global_pct"], 3), f"{s['median_best_iteration']:g}",
            f"{s['median_elapsed_ms']:.1f}",
        ))
    widths = [max(len(row[i]) for row in table) for i in range(len(head))]
    for j, row in enumerate(table):
        print("  ".join(c.ljust(w) if i < 4 else c.rjust(w)
                        for i, (c, w) in enumerate(zip(row, widths))))
        if j == 0:
            print("  ".join("-" * w for w in widths))


def _plot(histories: dict[tuple, list[list[float]]], path: Path) -> None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not installed (pip install 'antlink[plot]'): no convergence plot",
              file=sys.stderr)
        return
    scenes = sorted({k[0] for k in histories})
    cols = min(3, len(scenes)) or 1
    rows = (len(scenes) + cols - 1) // cols or 1
    fig, axes = plt.subplots(rows, cols, figsize=(5 * cols, 3.6 * rows), squeeze=False)
    for ax, scene in zip(axes.ravel(), scenes):
        for key, hs in histories.items():
            if key[0] != scene:
                continue
            h = np.median(np.array(hs), axis=0)
            label = f"{key[1]} grid={key[2]}" + (" refine" if key[3] else "")
            ax.plot(np.arange(1, len(h) + 1), h, label=label)
        ax.set_title(scene)
        ax.set_xlabel("iteration")
        ax.set_ylabel("median best length")
        ax.set_xscale("log")
        ax.legend(fontsize=7)
    for ax in axes.ravel()[len(scenes):]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(f"wrote {path}")

