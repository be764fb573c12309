"""The colony's implementation constants (documented, not user parameters: docs/parameters.md).

The modules of the colony read the tunable ones as attributes of this module
(``constants.REFINE_SHRINK``), not as imported names, so that a benchmark's ablation can change
one by setting it here (``benchmarks/paper_table.py --ablate``).
"""

from __future__ import annotations

DIST_REG = 1e-3
"""Classic heuristic: eta = 1 / max(d_ij, DIST_REG * d_ST) (two grid points may coincide)."""

OBSTACLE_REG = 0.01
"""Obstacle factor: gamma_j = 1 / (d(j, b) + OBSTACLE_REG * d_ST) (d(j, b) = 0 at vertices)."""

TAU_MIN_REL = 1e-9
"""Pheromone floor tau_min = TAU_MIN_REL * tau0: every grid path keeps a positive probability."""

H_MIN = 1e-200
"""Floor on eta^beta gamma^epsilon: with tau >= tau_min no weight underflows to 0 (alpha <= 10)."""

DRAW_CHUNK = 8192
"""Random numbers drawn per generator call: whole iterations' worth, the same stream."""

# The colony's tables hold about 150 bytes per edge of the layered graph ((n + 1) G^2 edges:
# distances, pheromone, weights, sampling rows): 8 M edges is about 1.2 GB (the paper route at
# --grid 1001 is 7 M). Beyond that a run is refused instead of exhausting the machine.
MAX_EDGES = 8_000_000

MATMUL_CUMSUM_MAX_G = 32
"""Per-row cumulative weights as one small matmul (W @ triu(1)) up to this G, else cumsum."""

INITIAL_PATH_ANT = True
"""Ant 0 of iteration 1 walks the initial path (the midpoints): the best is never worse."""

REFINE_SHRINK = 0.5
"""With refine: a link's window half-width is multiplied by this when the best stalls."""

REFINE_PATIENCE = 3
"""With refine: re-centre once the best has not improved for this many iterations."""

REFINE_BOOST = 1.0
"""With refine: after re-centring, the best-so-far tour's edges start at REFINE_BOOST * tau0."""

REFINE_LOOKAHEAD = True
"""With refine: after the first refine, estimate the distance to go along the incumbent."""

RESTART_STAGNATION = 0.9
"""Stagnation response: the colony counts as stagnated at a stagnation measure >= this."""

RESTART_PATIENCE = 25
"""Stagnation response: re-initialise once stagnated and the best is this many iterations old."""

RESTART_IDLE = 100
"""Stagnation response: re-initialise when the best tour since the last restart is this old."""

MMAS_P_BEST = 0.05
"""MMAS limits: probability of building the best tour once the pheromone has converged."""

LS_WINDOW = 0.05
"""Local search only on an iteration best at most this much (relative) above the best so far."""

LS_MAX_SWEEPS = 1000
"""Local search: at most this many sweeps (it stops much earlier: every sweep shortens)."""

LS_PY_MAX_N = 24
"""Local search: routes of at most this many links descend on Python lists (per-call cost),
longer ones with numpy (per-element cost); both make the same moves."""

LS_CACHE_SIZE = 4096
"""Local search: results remembered per start tour (cleared when full)."""

GAMMA_FIRST_STAGE_ONLY = True
"""With refine: the obstacle factor acts on the full-link grid only (the first stage)."""
