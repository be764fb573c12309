"""The kernels: which iteration loop a colony runs, and the bridge to the compiled one.

Two kernels run the same iterations: the numpy reference (the phases of
:meth:`planner.colony.colony.Colony.iterate`) and a compiled loop, planner/colony/_kernel.c,
built at install and used when present (``kernel="c"``, the default; ``ANTLINK_KERNEL=numpy``
forces the reference). The compiled loop does the same float operations in the same order and
draws the same uniforms from the same generator, so the runs are identical bit for bit
(tests/test_kernel.py); it only avoids numpy's per-call overhead. :func:`run_compiled` packs a
:class:`~planner.colony.state.ColonyState` for it and writes its results back.
"""

from __future__ import annotations

import os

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

__all__ = ["KERNELS", "KernelBuffers", "compiled", "default_kernel", "run_compiled"]

KERNELS = ("c", "numpy")
"""The iteration loops: the compiled one (planner/colony/_kernel.c) and the numpy reference."""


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
        self.arrays: dict[str, np.ndarray] = {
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
    n, G, m = s.best.n, s.G, p.ants
    improved = s.ants.nd == 2
    trail, ctl, best, rec, lay = s.trail, s.control, s.best, s.records, s.layers
    keep = trail.keep(p.local_rate, p.rho)
    b = kb.arrays
    mode = {"floor": 0, "classic": 1}.get(p.global_update, 2)
    ds = np.array([p.alpha, p.rho, p.tau0, p.q, p.delta, p.global_floor, constants.LS_WINDOW,
                   s.stagnation.h_log, s.stagnation.h_max, constants.RESTART_STAGNATION,
                   trail.p_dec, trail.avg1, best.length, ctl.rb_length, trail.tau_max,
                   trail.dep_max, trail.tau_min, constants.TAU_MIN_REL * p.tau0])
    ints = np.array([p.iterations, improved, p.mmas == "on", p.restart == "on",
                     p.local_search == "on", mode, constants.INITIAL_PATH_ANT,
                     constants.RESTART_PATIENCE, constants.RESTART_IDLE,
                     constants.LS_MAX_SWEEPS, bool(p.refine), constants.REFINE_PATIENCE,
                     best.iteration, ctl.rb_iteration, ctl.last_restart, ctl.restarts,
                     s.windows.last_refine], dtype=np.int64)
    rb = np.array(ctl.rb_edges, dtype=np.int64)
    mid = np.asarray(s.initial_edges, dtype=np.int64)
    ants = s.ants
    bitgen = s.rng.bit_generator
    with bitgen.lock:
        nxt, ib, iw, q0, refine = compiled.run_iterations(
            n, G, m, it_from, it_to, bitgen.capsule,
            trail.flat, lay.H, ants.W, ants.table, lay.Dflat, b["draws"],
            ants.E, ants.lengths, b["cnt"], keep, s.stagnation.clogc, b["clog"], mid,
            b["best_idx"], rb, b["iter_best"], b["stag"], b["best_rows"], b["new_best"],
            b["restarted"], b["ls_idx"], b["ls_c"], b["ls_pre"], b["ls_cur"], b["ls_sh"],
            ds, ints, b["stamp"])
    best.length, ctl.rb_length = float(ds[12]), float(ds[13])
    trail.tau_max, trail.dep_max, trail.tau_min = float(ds[14]), float(ds[15]), float(ds[16])
    (best.iteration, ctl.rb_iteration, ctl.last_restart,
     ctl.restarts) = (int(v) for v in ints[12:16])
    ctl.rb_edges = rb
    # per-iteration records: the best tour's exact length where it changed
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
    rec.last = LastIteration(ants.E, ants.lengths, int(ib), int(iw), float(q0), lay.grid, lay.X)
    ctl.restarted = bool(b["restarted"][rows - 1])
    return bool(refine)
