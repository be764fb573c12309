"""Type stub of the compiled iteration loop (planner/colony/_kernel.c), for mypy and editors.

The C side takes writable buffers (float64 unless noted; int64 where named ``*_i64``, int8
where ``*_i8``) in the order of Colony._run_compiled in planner/colony/colony.py, and writes its
results into them in place.
"""

import numpy as np

def run_iterations(
    n: int,
    G: int,
    m: int,
    it_from: int,
    it_to: int,
    capsule: object,  # numpy.random.BitGenerator.capsule
    tau: np.ndarray,
    H: np.ndarray,
    W: np.ndarray,
    table: np.ndarray,
    D: np.ndarray,
    draws: np.ndarray,
    E_i64: np.ndarray,
    lengths: np.ndarray,
    cnt_i64: np.ndarray,
    keep: np.ndarray,
    clogc: np.ndarray,
    clog_buf: np.ndarray,
    mid_i64: np.ndarray,
    best_idx_i64: np.ndarray,
    rb_edges_i64: np.ndarray,
    out_iter_best: np.ndarray,
    out_stag: np.ndarray,
    out_best_rows_i64: np.ndarray,
    out_new_best_i8: np.ndarray,
    out_restarted_i8: np.ndarray,
    ls_idx_i64: np.ndarray,
    ls_c: np.ndarray,
    ls_pre: np.ndarray,
    ls_cur: np.ndarray,
    ls_sh_i64: np.ndarray,
    ds: np.ndarray,
    ints_i64: np.ndarray,
    stamp_i64: np.ndarray,
    /,
) -> tuple[int, int, int, float, int]:
    """Iterations ``it_from .. it_to - 1``; returns (next iteration, iteration-best ant,
    iteration-worst ant, the last q0, 1 if the loop stopped for a refine)."""
