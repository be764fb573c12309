"""Type stub of the compiled iteration loop (planner/colony/_kernel.c), for mypy and editors.

Every argument is named by ``LAYOUT``: ``buffers`` maps each name of ``LAYOUT["buffers"]`` to a
writable C-contiguous array with items of the given size (8: float64 or int64, 1: int8);
``f64`` and ``i64`` hold the fields ``LAYOUT["f64"]`` and ``LAYOUT["i64"]`` in that order. The
loop writes its results into them in place. planner/colony/kernel.py packs them and checks
at import that its own layout equals ``LAYOUT``.
"""

import numpy as np

LAYOUT: dict[str, tuple[object, ...]]
"""``{"f64": names, "i64": names, "buffers": ((name, item size), ...)}``."""

def run_iterations(
    capsule: object,  # numpy.random.BitGenerator.capsule
    buffers: dict[str, np.ndarray],
    f64: np.ndarray,
    i64: np.ndarray,
    /,
) -> None:
    """Iterations ``it_from .. it_to - 1`` (fields of ``i64``), in place; the loop's results
    are the fields ``next_iteration``, ``iter_best``, ``iter_worst``, ``refine_due`` of
    ``i64`` and ``q0_last`` of ``f64``."""
