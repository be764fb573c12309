"""What a study found: per-variant aggregates, the one-screen summary and ``DIR/report/``.

``DIR/report/`` holds ``summary.csv`` (one row per scene and parameter set), heatmaps of the
median gap to the grid optimum and to the global optimum over each pair of swept parameters
(one panel per scene; the other swept parameters pooled), the effect of each swept parameter
on its own, convergence curves (median best-so-far per iteration) per variant, and a static
``index.html`` that shows them all. Pictures need matplotlib (the ``plot`` extra); without
it the CSV and the page are still written.
"""

from __future__ import annotations

import csv
import html
import itertools
import json
import math
import statistics
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

__all__ = ["aggregate", "summary_lines", "write_report", "GRID_OPTIMUM_RTOL"]

GRID_OPTIMUM_RTOL = 1e-9
"""A run counts as "at the grid optimum" within this relative tolerance."""
MAX_CURVES = 10
PLOT_NOTE = "pictures need matplotlib: pip install 'antlink[plot]'"


def _median(values: Sequence[float]) -> float:
    vals = [v for v in values if v is not None and math.isfinite(v)]
    return statistics.median(vals) if vals else float("nan")


def aggregate(rows: Sequence[dict[str, Any]], swept: Sequence[str]) -> list[dict[str, Any]]:
    """One dict per (scene, parameter set): its swept values and the statistics of its runs."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["scene"], r["params"]), []).append(r)
    out = []
    for (scene, _), rs in groups.items():
        lengths = [r["length"] for r in rs]
        g = rs[0]["grid_optimum"]
        out.append({
            "scene": scene, **{n: rs[0][n] for n in swept}, "params": rs[0]["params"],
            "runs": len(rs),
            "at_grid_optimum": sum(x <= g * (1.0 + GRID_OPTIMUM_RTOL) for x in lengths),
            "best": min(lengths), "median": statistics.median(lengths), "worst": max(lengths),
            "grid_optimum": g, "global_optimum": rs[0]["global_optimum"],
            "gap_grid_pct": _median([r["gap_grid_pct"] for r in rs]),
            "gap_global_pct": _median([r["gap_global_pct"] for r in rs]),
            "worst_gap_grid_pct": max(r["gap_grid_pct"] for r in rs),
            "median_best_iteration": statistics.median(r["best_iteration"] for r in rs),
            "median_elapsed_ms": 1000.0 * statistics.median(r["elapsed_s"] for r in rs),
            "history": _median_history([r["history"] for r in rs]),
        })
    return out


def _median_history(histories: list[list[float]]) -> list[float]:
    n = min(len(h) for h in histories)
    return [statistics.median(h[i] for h in histories) for i in range(n)]


def _variant_name(g: dict[str, Any], swept: Sequence[str]) -> str:
    return " ".join(f"{n}={g[n]}" for n in swept) or "defaults"


def _f(x: float, digits: int = 3) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x:.{digits}f}"


def summary_lines(groups: list[dict[str, Any]], rows: Sequence[dict[str, Any]],
                  swept: Sequence[str], swept_values: Mapping[str, Sequence[Any]]) -> list[str]:
    """The end-of-study summary: best and worst variant per scene, each parameter's effect."""
    lines = []
    scenes = list(dict.fromkeys(g["scene"] for g in groups))
    width = max([len(s) for s in scenes] + [5])
    names = [_variant_name(g, swept) for g in groups]
    vw = min(60, max([len(n) for n in names] + [7]))
    lines.append(f"{'scene':<{width}}  {'':5}  {'variant':<{vw}}  {'runs':>5}  {'at opt':>6}  "
                 f"{'gap grid %':>10}  {'gap glob %':>10}")
    for scene in scenes:
        gs = sorted((g for g in groups if g["scene"] == scene),
                    key=lambda g: (_nan_last(g["gap_grid_pct"]), g["median"]))
        picks = [("best", gs[0])] + ([("worst", gs[-1])] if len(gs) > 1 else [])
        for tag, g in picks:
            name = _variant_name(g, swept)[:vw]
            lines.append(f"{scene:<{width}}  {tag:5}  {name:<{vw}}  {g['runs']:>5}  "
                         f"{g['at_grid_optimum']:>6}  {_f(g['gap_grid_pct']):>10}  "
                         f"{_f(g['gap_global_pct']):>10}")
    if swept:
        lines.append("median gap to the grid optimum (%) by value, all scenes and other "
                     "parameters pooled:")
        for name in swept:
            cells = []
            for value in swept_values[name]:
                med = _median([r["gap_grid_pct"] for r in rows if r[name] == value])
                cells.append(f"{value}: {_f(med)}")
            lines.append(f"  {name:<14} " + "   ".join(cells))
    return lines


def _nan_last(x: float) -> float:
    return x if math.isfinite(x) else float("inf")


def write_report(directory: Path, groups: list[dict[str, Any]],
                 rows: Sequence[dict[str, Any]], swept: Sequence[str],
                 swept_values: Mapping[str, Sequence[Any]], study: dict[str, Any]) -> list[str]:
    """Write ``directory`` (summary.csv, PNGs, index.html); returns notes for the user."""
    directory.mkdir(parents=True, exist_ok=True)
    fields = ["scene", *swept, "runs", "at_grid_optimum", "best", "median", "worst",
              "grid_optimum", "global_optimum", "gap_grid_pct", "worst_gap_grid_pct",
              "gap_global_pct", "median_best_iteration", "median_elapsed_ms", "params"]
    with open(directory / "summary.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=fields, extrasaction="ignore")
        w.writeheader()
        w.writerows(groups)
    notes: list[str] = []
    images: list[tuple[str, str]] = []
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        notes.append(PLOT_NOTE)
    else:
        scenes = list(dict.fromkeys(g["scene"] for g in groups))
        for a, b in itertools.combinations(swept, 2):
            name = f"heatmap-{a}-{b}.png"
            _heatmap(plt, directory / name, rows, scenes, a, b, swept_values)
            images.append((name, f"median gap over {a} x {b}"))
        for a in swept:
            name = f"effect-{a}.png"
            _effect(plt, directory / name, rows, scenes, a, swept_values)
            images.append((name, f"median gap against {a}"))
        for i, scene in enumerate(scenes):
            name = f"convergence-{i:02d}-{_safe(scene)}.png"
            _convergence(plt, directory / name, [g for g in groups if g["scene"] == scene],
                         scene, swept)
            images.append((name, f"convergence on {scene}"))
    _index(directory / "index.html", groups, swept, images, study, notes)
    return notes


def _safe(text: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in text)[:40]


def _heatmap(plt: Any, path: Path, rows: Sequence[dict[str, Any]], scenes: list[str], a: str,
             b: str, values: Mapping[str, Sequence[Any]]) -> None:
    """Median gaps over ``a`` x ``b``, one column per scene (and per variant when the variant
    is swept but not on an axis: pooling two variants would give the median of a bimodal
    mix, which describes neither)."""
    import numpy as np

    va, vb = list(values[a]), list(values[b])
    split = "variant" in values and "variant" not in (a, b)
    panels = [(sc, v) for sc in scenes for v in (values["variant"] if split else [None])]
    metrics = (("gap_grid_pct", "to the grid optimum"), ("gap_global_pct", "to the global"))
    fig, axes = plt.subplots(2, len(panels), squeeze=False,
                             figsize=(1.2 + (0.55 * len(vb) + 1.6) * len(panels),
                                      2 * (1.0 + 0.45 * len(va)) + 0.6))
    for col, (scene, variant) in enumerate(panels):
        sub = [r for r in rows if r["scene"] == scene and variant in (None, r["variant"])]
        title = scene if variant is None else f"{scene}, {variant}"
        for row, (metric, what) in enumerate(metrics):
            m = np.full((len(va), len(vb)), np.nan)
            for i, x in enumerate(va):
                for j, y in enumerate(vb):
                    m[i, j] = _median([r[metric] for r in sub if r[a] == x and r[b] == y])
            ax = axes[row, col]
            im = ax.imshow(m, cmap="viridis_r", aspect="auto", origin="lower")
            for (i, j), v in np.ndenumerate(m):
                if math.isfinite(v):
                    ax.text(j, i, f"{v:.3g}", ha="center", va="center", fontsize=7,
                            color="white" if v > np.nanmean(m) else "black")
            ax.set_xticks(range(len(vb)), [str(v) for v in vb])
            ax.set_yticks(range(len(va)), [str(v) for v in va])
            ax.set_xlabel(b)
            ax.set_ylabel(a)
            ax.set_title(f"{title}: median gap % {what}", fontsize=8)
            fig.colorbar(im, ax=ax, shrink=0.8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _effect(plt: Any, path: Path, rows: Sequence[dict[str, Any]], scenes: list[str], a: str,
             values: Mapping[str, Sequence[Any]]) -> None:
    """Median gap against ``a`` alone, one line per scene (and variant, see _heatmap)."""
    fig, ax = plt.subplots(figsize=(6, 3.6))
    xs = list(range(len(values[a])))
    split = "variant" in values and a != "variant"
    for scene in scenes:
        for variant in (values["variant"] if split else [None]):
            sub = [r for r in rows if r["scene"] == scene and variant in (None, r["variant"])]
            name = scene if variant is None else f"{scene} {variant}"
            for metric, style in (("gap_grid_pct", "-o"), ("gap_global_pct", "--s")):
                ys = [_median([r[metric] for r in sub if r[a] == v]) for v in values[a]]
                label = f"{name} ({'grid' if metric == 'gap_grid_pct' else 'global'})"
                ax.plot(xs, ys, style, label=label, markersize=4)
    ax.set_xticks(xs, [str(v) for v in values[a]])
    ax.set_xlabel(a)
    ax.set_ylabel("median gap %")
    ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _convergence(plt: Any, path: Path, groups: list[dict[str, Any]], scene: str,
                 swept: Sequence[str]) -> None:
    gs = sorted(groups, key=lambda g: (_nan_last(g["gap_grid_pct"]), g["median"]))
    if len(gs) > MAX_CURVES:  # the best and the worst half-dozen say more than 80 lines
        gs = gs[:MAX_CURVES // 2] + gs[-(MAX_CURVES // 2):]
    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    for g in gs:
        opt = g["grid_optimum"]
        gap = [100.0 * (x / opt - 1.0) if opt > 0 else 0.0 for x in g["history"]]
        ax.plot(range(1, len(gap) + 1), gap, label=_variant_name(g, swept)[:50], linewidth=1.2)
    ax.set_xscale("log")
    # symlog: the first per cent and the last hundredths are both visible
    ax.set_yscale("symlog", linthresh=0.01)
    ax.set_ylim(bottom=0)
    ax.set_xlabel("iteration")
    ax.set_ylabel("median gap % to the grid optimum")
    ax.set_title(f"{scene}" + (f" (best and worst {MAX_CURVES // 2} of {len(groups)})"
                               if len(groups) > MAX_CURVES else ""), fontsize=9)
    ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _index(path: Path, groups: list[dict[str, Any]], swept: Sequence[str],
           images: list[tuple[str, str]], study: dict[str, Any], notes: list[str]) -> None:
    e = html.escape
    cols = ["scene", *swept, "runs", "at_grid_optimum", "median", "grid_optimum",
            "gap_grid_pct", "gap_global_pct", "median_best_iteration", "median_elapsed_ms"]
    head = "".join(f"<th>{e(c)}</th>" for c in cols)
    body = []
    for g in sorted(groups, key=lambda g: (g["scene"], _nan_last(g["gap_grid_pct"]))):
        cells = []
        for c in cols:
            v = g[c]
            cells.append(f"<td>{e(_f(v) if isinstance(v, float) else str(v))}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    figs = "\n".join(f'<figure><img src="{e(n)}" alt="{e(t)}"><figcaption>{e(t)}'
                     f"</figcaption></figure>" for n, t in images)
    note = "".join(f"<p><b>{e(n)}</b></p>" for n in notes)
    path.write_text(f"""<!doctype html>
<html><head><meta charset="utf-8"><title>antlink study</title>
<style>body{{font-family:sans-serif;margin:1.5em}}table{{border-collapse:collapse;
font-size:12px}}td,th{{border:1px solid #ccc;padding:2px 6px;text-align:right}}
img{{max-width:100%}}figure{{display:inline-block;margin:0.5em}}</style></head><body>
<h1>antlink study</h1>
<p>Gaps are 100 (length / optimum - 1), medians over the seeds. Rows: see
<a href="summary.csv">summary.csv</a>; every run is in <code>../study.sqlite</code>.</p>
<pre>{e(json.dumps(study, indent=1))}</pre>
{note}
{figs}
<h2>Variants</h2>
<table><tr>{head}</tr>
{chr(10).join(body)}
</table></body></html>
""", encoding="utf-8")
