"""The numbers of a run: status line, stats table and the convergence plot.

Pure functions (:func:`status_text`, :func:`stats_markdown`, :func:`plot_data`,
:func:`plot_range`) turn a :class:`planner.runs.run.RunState` into text and arrays; the
:class:`StatsView` sends them to the GUI handles, only when they change.

The plot's x axis is fixed to 0..Nc so a class watches it fill (and so viser's client, which
rescales an automatic x axis relative to the data's extent, cannot send it to negative
iterations when the data grows from one point). The exact optima are reference lines that
stay hidden until the user reveals them: before that, neither the plot's lines nor its y range
nor the table give the answer away.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import viser.uplot

from planner.freespace.graph import link_name
from planner.runs.race import race_summary
from planner.runs.run import Phase, RunState
from viewer.draw import colors
from viewer.draw.corridors import stats_rows as corridor_stats_rows
from viewer.draw.corridors import status_suffix

PLOT_POINTS = 300
"""The convergence plot is binned to at most this many points: it is re-sent whole."""

SERIES = ("iteration", "A best so far", "A iteration best", "A stagnation", "B best so far",
          "B iteration best", "grid optimum", "corridor optimum", "global optimum")
"""Data columns of the plot, in order (x first)."""
_REFS = (6, 7, 8)
_B = (4, 5)


def _fmt(v: float, digits: int = 4) -> str:
    return f"{v:.{digits}f}" if math.isfinite(v) else "–"


def status_text(state: RunState | None, playing: bool, rate: float) -> str:
    """One line: what the run is doing (rates only while the colony plays)."""
    if state is None or state.route is None:
        return "loading"
    nc = state.params.iterations
    if state.phase is Phase.NOPATH:
        return "**No path** from S to T: move S or T"
    if state.phase is Phase.DIJKSTRA:
        return (f"**Dijkstra** step {state.dijkstra_index} / {state.dijkstra_steps} · "
                + ("playing" if playing else "paused: press Play or Step"))
    it = state.iteration if state.corridors is None else state.corridors.iteration
    more = status_suffix(state)
    if state.phase is Phase.DONE:
        return f"**Iteration** {it} / {nc}{more} · done · Play starts a new colony"
    how = f"playing · {rate:.0f} it/s" if playing else "paused"
    return f"**Iteration** {it} / {nc}{more} · colony · {how}"


def link_names(state: RunState) -> list[str]:
    """The V names of the links the Dijkstra route crosses, in order."""
    route = state.route
    if route is None:
        return []
    return [link_name(i) for i in route.link_ids]


def race_markdown(state: RunState, revealed: bool, grid_a: float, grid_b: float) -> list[
        tuple[str, str]]:
    """Rows for a race: the winner and margin; once revealed, each gap's two parts."""
    a, b, route = state.snapshot, state.snapshot_b, state.route
    if a is None or b is None or route is None:
        return []
    corridor = route.corridor.length if route.corridor is not None else math.nan
    r = race_summary(a.best_length, a.best_iteration, b.best_length, b.best_iteration,
                     corridor=corridor, grid_a=grid_a, grid_b=grid_b)
    if r.winner == "tie":
        rows = [("race", f"tie at iteration {a.iteration}")]
    else:
        who = f"{r.winner} ({_variant(state, r.winner)})"
        rows = [("race", f"**{who}** leads by {_fmt(r.margin, 3)} m ({_fmt(r.margin_pct, 2)} %)"
                 f" at iteration {a.iteration}")]
    if revealed:
        for lane, res in (("A", r.a), ("B", r.b)):
            rows.append((f"{lane}: gap to corridor optimum",
                         f"{_fmt(res.gap, 3)} m = grid {_fmt(res.grid_gap, 3)} + search "
                         f"{_fmt(res.search_gap, 3)}"))
    else:
        rows.append(("gap decomposition", "after *Reveal optimum*"))
    return rows


def stats_markdown(state: RunState | None, revealed: bool = False,
                   grid_optimum: float = math.nan, grid_b: float = math.nan) -> str:
    """The stats table. The optima rows appear only once ``revealed``."""
    if state is None or state.route is None:
        return ""
    route = state.route
    dj = route.dijkstra.length if route.dijkstra.reachable else math.inf
    rows = [("Dijkstra (initial path), m", _fmt(dj))]
    for lane, snap in (("A", state.snapshot), ("B", state.snapshot_b)):
        if snap is None:
            if lane == "A":
                rows.append(("best so far", "– (the colony has not run yet)"))
            continue
        imp = 100.0 * (dj - snap.best_length) / dj if math.isfinite(dj) and dj > 0 else math.nan
        who = "" if state.snapshot_b is None else f"{lane} ({_variant(state, lane)}) "
        rows.append((f"{who}best (iteration {snap.best_iteration}), m",
                     f"{_fmt(snap.best_length)} ({_fmt(imp, 1)} % shorter than Dijkstra)"))
    rows.extend(corridor_stats_rows(state))
    rows.extend(race_markdown(state, revealed, grid_optimum, grid_b))
    if revealed:
        best = state.snapshot.best_length if state.snapshot is not None else math.nan
        for label, value in (("grid optimum", grid_optimum),
                             ("corridor optimum", route.corridor.length if route.corridor
                              else math.nan),
                             ("global optimum", route.global_opt.length if route.global_opt
                              else math.nan)):
            gap = (f" · A is {_fmt(100.0 * (best - value) / value, 2)} % above"
                   if math.isfinite(best) and math.isfinite(value) and value > 0 else "")
            rows.append((f"{label}, m", f"{_fmt(value)}{gap}"))
    else:
        rows.append(("exact optima", "hidden: *Reveal optimum* on the Run tab"))
    names = link_names(state)
    shown = " ".join(names[:12]) + (f" … ({len(names)} in all)" if len(names) > 12 else "")
    rows.append(("links crossed (in order)", shown or "– (S and T see each other)"))
    body = "\n".join(f"| {k} | {v} |" for k, v in rows)
    return "| | value |\n|---|---|\n" + body


def dijkstra_markdown(state: RunState | None, limit: int = 14) -> str:
    """Dijkstra's two sets as in a textbook: M (settled, in order, with distances) and N
    (tentative distances, nearest first; unreached ones counted)."""
    if state is None or state.route is None or state.dijkstra is None:
        return ""
    names = state.route.graph.names
    v = state.dijkstra
    settled = [int(i) for i in v.order]
    dist = np.asarray(v.dist)

    def item(i: int) -> str:
        return f"{names[i]} {dist[i]:.1f}"

    m = ", ".join(item(i) for i in settled[-limit:])
    if len(settled) > limit:
        m = f"… ({len(settled) - limit} more), " + m
    done = set(settled)
    tentative = sorted((i for i in range(len(names)) if i not in done and np.isfinite(dist[i])),
                       key=lambda i: dist[i])
    unreached = sum(1 for i in range(len(names)) if i not in done and not np.isfinite(dist[i]))
    n = ", ".join(item(i) for i in tentative[:limit])
    if len(tentative) > limit:
        n += f", … ({len(tentative) - limit} more)"
    head = ("search finished" if state.phase is not Phase.DIJKSTRA
            else f"step {state.dijkstra_index}: **{names[v.settled]}** moved from N to M")
    return (f"{head}\n\n**M** (settled, in order): {m or '–'}\n\n"
            f"**N** (tentative, nearest first): {n or '–'}"
            + (f"; {unreached} not reached yet" if unreached else ""))


def inspector_markdown(insp: Any, name: str) -> str:
    """The probability inspector's table: each candidate point of one link, the three factors
    of formula 4/10 and the resulting probability for the next ant (the likeliest in bold)."""
    if insp is None:
        return f"{name}: the colony has not run yet: press Step."
    t = insp.terms
    cols = [np.asarray(t[k], dtype=float) for k in ("tau_alpha", "eta_beta", "gamma_epsilon",
                                                     "probability")]
    top = int(np.argmax(cols[3]))
    where = "S" if insp.layer == 0 else f"point {insp.point} of the previous link (best path)"
    rows = []
    for j, lam in enumerate(insp.lambdas):
        cells = [f"{v:.3g}" for v in (c[j] for c in cols[:3])] + [f"{100 * cols[3][j]:.1f} %"]
        if j == top:
            cells = [f"**{c}**" for c in cells]
        rows.append(f"| {lam:.2f} | " + " | ".join(cells) + " |")
    return (f"**{name}**: an ant at {where} picks point λ with P ∝ τ^α · η^β · γ^ε; "
            f"greedy with q0 = {float(t['q0']):.2f}\n\n"
            "| λ | τ^α | η^β | γ^ε | P |\n|---|---|---|---|---|\n" + "\n".join(rows))


def _variant(state: RunState, lane: str) -> str:
    p = state.params if lane == "A" else state.params_b
    return "?" if p is None else p.variant


def _binned(x: np.ndarray, cols: list[np.ndarray], mins: list[bool]) -> tuple[np.ndarray, ...]:
    """Bin long series to PLOT_POINTS: the value at each bin's end, or its minimum."""
    it = len(x)
    if it <= PLOT_POINTS:
        return (x, *cols)
    starts = np.linspace(0, it, PLOT_POINTS + 1).astype(np.int64)[:-1]
    ends = np.r_[starts[1:], it]
    out = [x[ends - 1]]
    for c, use_min in zip(cols, mins, strict=True):
        out.append(np.minimum.reduceat(c, starts) if use_min else c[ends - 1])
    return tuple(out)


def plot_data(state: RunState | None, refs: tuple[float, float, float] = (math.nan,) * 3
              ) -> tuple[np.ndarray, ...]:
    """The plot's columns (see :data:`SERIES`) for iterations 1..k of the run.

    ``refs`` are the (grid, corridor, global) optimum lengths drawn as constant lines. Before
    the colony's first iteration there is one point at x = 0 with no values.
    """
    snap = state.snapshot if state is not None else None
    it = snap.iteration if snap is not None else 0
    if snap is None or it <= 0:
        return tuple(np.array([0.0] if k == 0 else [math.nan]) for k in range(len(SERIES)))
    x = np.arange(1, it + 1, dtype=np.float64)
    nan = np.full(it, math.nan)

    def col(s: Any, name: str) -> np.ndarray:
        if s is None:
            return nan
        a = np.asarray(getattr(s, name, nan), dtype=np.float64)[:it]
        return a if len(a) == it else np.r_[a, nan[len(a):]]

    b = state.snapshot_b if state is not None else None
    cols = [col(snap, "history"), col(snap, "iter_best_history"),
            col(snap, "stagnation_history"), col(b, "history"), col(b, "iter_best_history")]
    binned = _binned(x, cols, [False, True, False, False, True])
    n = len(binned[0])
    return (*binned, *(np.full(n, float(r)) for r in refs))


def plot_range(data: tuple[np.ndarray, ...], revealed: bool) -> tuple[float, float] | None:
    """A y range that fits the curves (and the optima once revealed), on round numbers."""
    cols = [data[k] for k in (1, 2, 4, 5)] + ([data[k] for k in _REFS] if revealed else [])
    ys = np.concatenate([c[np.isfinite(c)] for c in cols])
    if not len(ys):
        return None
    lo, hi = float(ys.min()), float(ys.max())
    pad = max(0.04 * (hi - lo), 0.005 * abs(hi), 1e-6)
    step = 10.0 ** math.floor(math.log10(max(hi - lo + 2 * pad, 1e-9)))
    return (math.floor((lo - pad) / step) * step, math.ceil((hi + pad) / step) * step)


def plot_series(revealed: bool, racing: bool) -> tuple[viser.uplot.Series, ...]:
    """The plot's series: race curves shown only in a race, optima only once revealed."""
    S = viser.uplot.Series
    best, short, ghost = colors.css(colors.BEST_PATH), colors.css(colors.ITER_BEST), "rgb(90,90,90)"
    b_best, b_short = colors.css(colors.RACE_B), colors.css(colors.RACE_B_ITER)
    return (
        S(label="iteration"),
        S(label="best so far" if not racing else "A best so far", stroke=best, width=2),
        S(label="iteration best" if not racing else "A iteration best", stroke=short, width=1),
        S(label="stagnation", stroke="rgb(140,140,160)", width=1, dash=(2, 3), scale="stag"),
        S(label="B best so far", stroke=b_best, width=2, show=racing),
        S(label="B iteration best", stroke=b_short, width=1, show=racing),
        S(label="grid optimum", stroke=colors.css(colors.GRID_OPT), dash=(3, 3), width=1,
          show=revealed),
        S(label="corridor optimum", stroke=ghost, dash=(6, 4), width=1, show=revealed),
        S(label="global optimum", stroke=colors.css(colors.GLOBAL_OPT), dash=(10, 4), width=1,
          show=revealed),
    )


def plot_scales(iterations: int, y: tuple[float, float] | None) -> dict[str, Any]:
    """x fixed to 0..Nc, y to the data, the stagnation measure to 0..1 (right axis)."""
    scales: dict[str, Any] = {
        "x": {"time": False, "auto": False, "range": (0.0, float(iterations))},
        "stag": {"auto": False, "range": (0.0, 1.0)}}
    scales["y"] = ({"auto": True} if y is None else {"auto": False, "range": y})
    return scales


def plot_axes() -> tuple[viser.uplot.Axis, ...]:
    A = viser.uplot.Axis
    return (A(label="iteration", size=34), A(scale="y", label="length (m)", size=54),
            A(scale="stag", side=1, label="stagnation", size=44, grid={"show": False}))


def add_plot(gui: Any, iterations: int) -> Any:
    """The convergence plot, empty, with the x axis at 0..Nc."""
    data = plot_data(None)
    return gui.add_uplot(data, plot_series(False, False), scales=plot_scales(iterations, None),
                         axes=plot_axes(), aspect=1.25, padding=(14, 8, 0, 0))


@dataclass
class _Sent:
    status: str = ""
    stats: str = ""
    legend: str = ""
    sets: str = ""
    plot_key: tuple = ()
    series_key: tuple = ()
    scales_key: tuple = ()
    last_plot: float = -1e9


class StatsView:
    """Sends the status line(s), the stats table, the pheromone colour bar and the plot.

    ``status`` is a list of markdown handles (one above the tabs, more where wanted), all
    showing the same line.
    """

    def __init__(self, status: list[Any], stats: Any, legends: list[Any], plot: Any,
                 sets: Any = None) -> None:
        self.sets = sets
        self.status = status
        self.stats = stats
        self.legends = legends
        self.plot = plot
        self._sent = _Sent()

    def reset(self) -> None:
        """Forget what was sent (a new run or scene): everything is sent again."""
        self._sent = _Sent()

    def show(self, state: RunState | None, *, playing: bool, rate: float, revealed: bool,
             heat: tuple[float, float], refs: tuple[float, float, float], now: float,
             plot_hz: float, grid_b: float = math.nan, replay: tuple | None = None) -> None:
        sent = self._sent
        text = status_text(state, playing, rate)
        if replay is not None:
            k, best, kept, first, last = replay
            text = (f"**Replay** iteration {k} of {last} · best then {_fmt(best)} m · "
                    f"{kept} iterations kept ({first}..{last}) · Play resumes live")
        if text != sent.status:
            for h in self.status:
                h.content = text
            sent.status = text
        table = stats_markdown(state, revealed, refs[0], grid_b)
        if table != sent.stats:
            self.stats.content = table
            sent.stats = table
        if self.sets is not None:
            sets = dijkstra_markdown(state)
            if sets != sent.sets:
                self.sets.content = sets
                sent.sets = sets
        legend = colors.heat_legend_html(*heat)
        if legend != sent.legend:
            for h in self.legends:
                h.content = legend
            sent.legend = legend
        self._show_plot(state, playing, revealed, refs, now, plot_hz)

    def _show_plot(self, state: RunState | None, playing: bool, revealed: bool,
                   refs: tuple[float, float, float], now: float, plot_hz: float) -> None:
        sent = self._sent
        racing = state is not None and state.snapshot_b is not None
        series_key = (revealed, racing)
        if series_key != sent.series_key:
            self.plot.series = plot_series(revealed, racing)
            sent.series_key = series_key
        it = state.iteration if state is not None else 0
        nc = state.params.iterations if state is not None else 1
        key = (id(state.snapshot) if state is not None else 0, it, revealed, refs, nc)
        if key == sent.plot_key:
            return
        if playing and now - sent.last_plot < 1.0 / plot_hz:
            return  # while playing the plot is re-sent a few times a second only
        # Hidden lines carry no data: clicking their legend entry must not reveal the answer.
        data = plot_data(state, refs if revealed else (math.nan,) * 3)
        y = plot_range(data, revealed)
        scales_key = (nc, y)
        with_scales = scales_key != sent.scales_key
        self.plot.data = data
        if with_scales:
            self.plot.scales = plot_scales(nc, y)
            sent.scales_key = scales_key
        sent.plot_key = key
        sent.last_plot = now
