"""The kernels: which iteration loop a colony runs, and the bridge to the compiled one.

Two kernels run the same iterations: the numpy reference (the phases of
``planner.colony.colony.Colony._iterate``) and a compiled loop, planner/colony/_kernel.c,
built at install and used when present (``kernel="c"``, the default; ``ANTLINK_KERNEL=numpy``
forces the reference). The compiled loop does the same float operations in the same order and
draws the same uniforms from the same generator, so the runs are identical bit for bit
(tests/test_kernel.py); it only avoids numpy's per-call overhead. :func:`run_compiled` packs a
:class:`~planner.colony.state.ColonyState` for it and writes its results back.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from planner.colony import constants
from planner.colony.params import ColonyParams
from planner.colony.snapshot import LastIteration
from planner.colony.state import ColonyState

try:  # the compiled iteration loop (planner/colony/_kernel.c), built at install; numpy: reference
    from planner.colony import _kernel as compiled
except ImportError:  # pragma: no cover - a build without a C compiler
    # mypy has no "module or None" type for an optional import; every use tests for None
    compiled = None  # type: ignore[assignment]

__all__ = ["BUFFERS", "F64", "I64", "KERNELS", "LAYOUT", "KernelBuffers", "ScalarLayout",
           "compiled", "default_kernel", "run_compiled"]

KERNELS = ("c", "numpy")
"""The iteration loops: the compiled one (planner/colony/_kernel.c) and the numpy reference."""


class ScalarLayout:
    """A named layout of one scalar array of the compiled loop: field i is ``names[i]``.

    :meth:`pack` builds the array from a dict naming every field (no more, no fewer) and
    :meth:`unpack` reads it back by name, so no field is placed by a bare index."""

    def __init__(self, dtype: type, *names: str) -> None:
        self.dtype = dtype
        self.names = names
        self._fields = frozenset(names)

    def pack(self, values: dict[str, float | int | bool]) -> np.ndarray:
        """The array of ``values`` in this layout (ValueError if a field is missing or extra)."""
        if values.keys() != self._fields:
            wrong = sorted(self._fields ^ values.keys())
            raise ValueError(f"kernel state fields missing or not in the layout: {wrong}")
        return np.array([values[k] for k in self.names], dtype=self.dtype)

    def unpack(self, array: np.ndarray) -> dict[str, Any]:
        """The fields of ``array`` by name (Python floats or ints)."""
        return dict(zip(self.names, array.tolist(), strict=True))


F64 = ScalarLayout(
    np.float64,
    # parameters and constants
    "alpha", "rho", "tau0", "q", "delta", "global_floor", "ls_window", "h_log", "h_max",
    "restart_stagnation", "p_dec", "avg1", "tau_floor",
    # state, written back
    "best_length", "rb_length", "tau_max", "dep_max", "tau_min", "q0_last",
)
"""The compiled loop's float64 state (its C twin: ``F64_FIELDS`` in _kernel.c)."""

I64 = ScalarLayout(
    np.int64,
    # shapes, the span, parameters and constants
    "n", "G", "m", "it_from", "it_to", "iterations", "improved", "mmas", "restart",
    "local_search", "global_mode", "initial_ant", "restart_patience", "restart_idle",
    "ls_max_sweeps", "refine", "refine_patience", "last_refine",
    # state, written back; the loop's results
    "best_iteration", "rb_iteration", "last_restart", "restarts",
    "next_iteration", "iter_best", "iter_worst", "refine_due",
)
"""The compiled loop's int64 state (its C twin: ``I64_FIELDS`` in _kernel.c)."""

BUFFERS: tuple[tuple[str, int], ...] = (
    ("tau", 8), ("H", 8), ("W", 8), ("table", 8), ("D", 8), ("draws", 8), ("E", 8),
    ("lengths", 8), ("cnt", 8), ("keep", 8), ("clogc", 8), ("clog", 8), ("mid", 8),
    ("best_idx", 8), ("rb_edges", 8), ("iter_best", 8), ("stag", 8), ("best_rows", 8),
    ("new_best", 1), ("restarted", 1), ("ls_idx", 8), ("ls_c", 8), ("ls_pre", 8),
    ("ls_cur", 8), ("ls_sh", 8), ("stamp", 8),
)
"""The compiled loop's buffers, by name, with their item size in bytes (float64 / int64: 8,
int8: 1); the C twin is ``BUFFER_FIELDS`` in _kernel.c."""

GLOBAL_MODES = {"floor": 0, "classic": 1, "paper": 2}
"""``--global-update`` as the compiled loop's ``global_mode``."""

LAYOUT: dict[str, tuple[Any, ...]] = {"f64": F64.names, "i64": I64.names, "buffers": BUFFERS}
"""The bridge's layout, which the compiled module's ``LAYOUT`` must equal."""

if compiled is not None and getattr(compiled, "LAYOUT", None) != LAYOUT:
    raise RuntimeError(
        "planner.colony._kernel was built from another _kernel.c than planner/colony/kernel.py "
        "expects (their LAYOUTs differ): rebuild it with `pip install -e .`")


def default_kernel() -> str:
    """The kernel a colony uses unless told: ``c`` when it is built, else ``numpy``;
    the environment variable ``ANTLINK_KERNEL=numpy`` forces the reference."""
    if os.environ.get("ANTLINK_KERNEL", "").strip().lower() == "numpy" or compiled is None:
        return "numpy"
    return "c"


class KernelBuffers:
    """The compiled loop's own buffers for one colony (made when first needed, per restart):
    per-iteration outputs of up to ``iterations`` rows and the loop's scratch arrays."""

    def __init__(self, n: int, G: int, m: int, nd: int, iterations: int, edges: int) -> None:
        c = iterations
        i64 = np.int64
        self.arrays: dict[str, np.ndarray] = {  # by their names in BUFFERS
            "iter_best": np.empty(c), "stag": np.empty(c),
            "best_rows": np.zeros((c, n + 2), dtype=i64),
            "new_best": np.zeros(c, dtype=np.int8), "restarted": np.zeros(c, dtype=np.int8),
            "best_idx": np.zeros(n + 2, dtype=i64), "ls_idx": np.zeros(n + 2, dtype=i64),
            "ls_c": np.empty(G), "ls_pre": np.empty(max(n, 1)), "ls_cur": np.empty(n + 1),
            "ls_sh": np.zeros(n + 2, dtype=i64), "cnt": np.zeros(edges, dtype=i64),
            "clog": np.empty(edges), "draws": np.empty(nd * n * m),
            "stamp": np.zeros(n * G, dtype=i64),
        }


def run_compiled(s: ColonyState, p: ColonyParams, kb: KernelBuffers, it_from: int,
                 it_to: int) -> bool:
    """Iterations ``it_from .. it_to - 1`` of ``s`` in planner/colony/_kernel.c (it stops
    early for a refine): the same phases and float operations as the numpy reference, the
    uniforms drawn from the same generator in the same order, then the Python-side
    bookkeeping (histories, the best tour's points). Returns True if a refine is due."""
    assert compiled is not None  # the colony checked at construction
    n, G, m = s.ants.n, s.G, p.ants
    trail, ctl, best, rec, lay, ants = s.trail, s.control, s.best, s.records, s.layers, s.ants
    f64 = F64.pack({
        "alpha": p.alpha, "rho": p.rho, "tau0": p.tau0, "q": p.q, "delta": p.delta,
        "global_floor": p.global_floor, "ls_window": constants.LS_WINDOW,
        "h_log": s.stagnation.h_log, "h_max": s.stagnation.h_max,
        "restart_stagnation": constants.RESTART_STAGNATION, "p_dec": trail.p_dec,
        "avg1": trail.avg1, "tau_floor": constants.TAU_MIN_REL * p.tau0,
        "best_length": best.length, "rb_length": ctl.rb_length, "tau_max": trail.tau_max,
        "dep_max": trail.dep_max, "tau_min": trail.tau_min, "q0_last": 0.0,
    })
    i64 = I64.pack({
        "n": n, "G": G, "m": m, "it_from": it_from, "it_to": it_to,
        "iterations": p.iterations, "improved": ants.nd == 2, "mmas": p.mmas == "on",
        "restart": p.restart == "on", "local_search": p.local_search == "on",
        "global_mode": GLOBAL_MODES[p.global_update],
        "initial_ant": constants.INITIAL_PATH_ANT,
        "restart_patience": constants.RESTART_PATIENCE,
        "restart_idle": constants.RESTART_IDLE, "ls_max_sweeps": constants.LS_MAX_SWEEPS,
        "refine": bool(p.refine), "refine_patience": constants.REFINE_PATIENCE,
        "last_refine": s.windows.last_refine, "best_iteration": best.iteration,
        "rb_iteration": ctl.rb_iteration, "last_restart": ctl.last_restart,
        "restarts": ctl.restarts, "next_iteration": 0, "iter_best": 0, "iter_worst": 0,
        "refine_due": 0,
    })
    rb = np.array(ctl.rb_edges, dtype=np.int64)
    b = kb.arrays
    buffers = {
        "tau": trail.flat, "H": lay.H, "W": ants.W, "table": ants.table, "D": lay.Dflat,
        "E": ants.E, "lengths": ants.lengths, "keep": trail.keep(p.local_rate, p.rho),
        "clogc": s.stagnation.clogc, "mid": np.asarray(s.initial_edges, dtype=np.int64),
        "rb_edges": rb, **b,
    }
    bitgen = s.rng.bit_generator
    with bitgen.lock:
        compiled.run_iterations(bitgen.capsule, buffers, f64, i64)
    fo, io = F64.unpack(f64), I64.unpack(i64)
    best.length, ctl.rb_length = fo["best_length"], fo["rb_length"]
    trail.tau_max, trail.dep_max, trail.tau_min = fo["tau_max"], fo["dep_max"], fo["tau_min"]
    best.iteration, ctl.rb_iteration = io["best_iteration"], io["rb_iteration"]
    ctl.last_restart, ctl.restarts = io["last_restart"], io["restarts"]
    ctl.rb_edges = rb
    # per-iteration records: the best tour's exact length where it changed
    nxt = io["next_iteration"]
    rows = nxt - it_from
    rec.iter_best[it_from - 1 : nxt - 1] = b["iter_best"][:rows]
    rec.stagnation[it_from - 1 : nxt - 1] = b["stag"][:rows]
    new_best, best_rows = b["new_best"], b["best_rows"]
    hist = rec.history
    exact = best.exact
    for r in range(rows):
        if new_best[r]:
            best.set_points(best_rows[r].astype(np.intp), lay.X, lay.grid)
            exact = best.exact
        hist[it_from - 1 + r] = exact
    s.iteration = nxt - 1
    rec.last = LastIteration(ants.E, ants.lengths, io["iter_best"], io["iter_worst"],
                             fo["q0_last"], lay.grid, lay.X)
    ctl.restarted = bool(b["restarted"][rows - 1])
    return bool(io["refine_due"])
