"""Ant colony refinement over the link lines of a route (method.md section 3).

The route crosses link lines (portals) ``l_1 .. l_n``; a point on ``l_i`` is
``Q_i(lambda_i) = A_i + (B_i - A_i) * lambda_i`` (formula 3). ``lambda`` is sampled on a grid of
``G`` values per link, and the ants walk a layered graph: layer 0 = {S}, layer ``i`` = the grid
points of ``l_i``, layer ``n + 1`` = {T}. Pheromone and heuristic live on the edges between
consecutive layers.

Array layout (documented contract, used by the viewer):

* ``grid_values``: ``(n, G)``, the candidate lambdas of each link (rows differ after refining).
* Layer points ``X``: ``(n + 2, G, 2)``; layer 0 is S repeated ``G`` times and layer ``n + 1``
  is T repeated ``G`` times, so every layer pair is a ``G x G`` block.
* ``pheromone``: ``(n + 1, G, G)``; ``pheromone[p, i, j]`` is the edge from point ``i`` of layer
  ``p`` to point ``j`` of layer ``p + 1``. Only row 0 of block 0 (ants start at S) and column 0
  of block ``n`` (every ant ends at T) are ever used; the other entries of those two blocks are
  carried along untouched by choice and may be ignored.
* Internally a tour is its ``n + 1`` flat edge ids ``k G^2 + i G + j`` (an ``(n + 1, m)``
  array for the colony); lengths, local update and deposits all work on these ids.

Two kernels run the same iterations: the numpy code below (the reference) and a compiled loop,
``planner/colony/_kernel.c``, built at install and used when present (``kernel="c"``, the default;
``ANTLINK_KERNEL=numpy`` forces the reference). The compiled loop does the same float
operations in the same order and draws the same uniforms from the same generator, so the runs
are identical bit for bit (tests/test_kernel.py); it only avoids numpy's per-call overhead.

In the reference all ants of an iteration are computed together: there is no Python loop over ants.
The only Python loop inside an iteration is over the ``n`` layers, three numpy calls each: the
roulette wheel and the greedy rule of every ant are one ``searchsorted`` into a table of
per-row cumulative weights (see ``docs/algorithm.md``, "The sampling kernel"). The random
numbers of several iterations are drawn in one call (the same stream as one call per
iteration). The local search of one tour descends on Python lists for short routes (numpy
calls on a few numbers cost more than the arithmetic), with numpy for long ones.

One iteration runs ACOTSP's phases in order (``_iterate``): construct (every ant's walk),
evaluate (lengths, iteration best and worst), local search (ours, on the iteration best),
pheromone (formulas 14-15, or 6-7 for classic, with the MMAS limits of ours), stagnation
(measure, record, restart). The improved variant's additions (``--mmas``, ``--restart``,
``--local-search``, all on by default) are ours; switched off they give the paper's dynamics.

See ``docs/algorithm.md`` for the formula-to-code map and every interpretation made.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass
from operator import add as _add
from typing import Any

import numpy as np

from planner.colony.params import ColonyParams
from planner.geometry import frozen, obstacle_distance_for, path_length
from planner.scene.errors import SceneError

try:  # the compiled iteration loop (planner/colony/_kernel.c), built at install; numpy: reference
    from planner.colony import _kernel as _compiled
except ImportError:  # pragma: no cover - a build without a C compiler
    # mypy has no "module or None" type for an optional import; every use tests for None
    _compiled = None  # type: ignore[assignment]

__all__ = [
    "KERNELS",
    "default_kernel",
    "Colony",
    "ColonySnapshot",
    "run_colony",
    "colony_result",
    "grid_lambdas",
    "path_length",
    "PAPER_GRID",
    "tour_stagnation",
]

PAPER_GRID: np.ndarray = np.round(np.arange(1, 11) / 10.0, 12)
"""The paper grid {0.1, 0.2, ..., 1.0} of the classic teaching code (lambda 0 excluded)."""

DIST_REG = 1e-3
"""Classic heuristic: eta = 1 / max(d_ij, DIST_REG * d_ST) (two grid points may coincide)."""

OBSTACLE_REG = 0.01
"""Obstacle factor: gamma_j = 1 / (d(j, b) + OBSTACLE_REG * d_ST) (d(j, b) = 0 at vertices)."""

TAU_MIN_REL = 1e-9
"""Pheromone floor tau_min = TAU_MIN_REL * tau0: every grid path keeps a positive probability."""

H_MIN = 1e-200
"""Floor on eta^beta gamma^epsilon: with tau >= tau_min no weight underflows to 0 (alpha <= 10)."""

DRAW_CHUNK = 8192

# The colony's tables hold about 150 bytes per edge of the layered graph ((n + 1) G^2 edges:
# distances, pheromone, weights, sampling rows): 8 M edges is about 1.2 GB (the paper route at
# --grid 1001 is 7 M). Beyond that a run is refused instead of exhausting the machine.
MAX_EDGES = 8_000_000


KERNELS = ("c", "numpy")
"""The iteration loops: the compiled one (planner/colony/_kernel.c) and the numpy reference."""


def default_kernel() -> str:
    """The kernel a colony uses unless told: ``c`` when it is built, else ``numpy``;
    the environment variable ``ANTLINK_KERNEL=numpy`` forces the reference."""
    if os.environ.get("ANTLINK_KERNEL", "").strip().lower() == "numpy" or _compiled is None:
        return "numpy"
    return "c"


class ColonyTooLarge(SceneError):
    """The layered graph of this route and grid would exceed :data:`MAX_EDGES` (bad input)."""


def check_colony_size(n_links: int, G: int) -> None:
    """Raise :class:`ColonyTooLarge` if ``n_links`` links with ``G`` grid points are too many."""
    edges = (n_links + 1) * G * G
    if edges > MAX_EDGES:
        most = math.isqrt(MAX_EDGES // (n_links + 1))
        raise ColonyTooLarge(
            f"a grid of {G} points on a route across {n_links} link lines has {edges:,} edges, "
            f"above the colony's limit of {MAX_EDGES:,} (about 1.2 GB): use --grid {most} or "
            f"less here, or --refine to reach the continuous optimum with a small grid")
"""Random numbers drawn per generator call: whole iterations' worth, the same stream."""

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


def _max_entropy(m: int, g: int) -> float:
    """The largest entropy m ants can have on g points (counts as equal as possible)."""
    if m <= 1 or g <= 1:
        return 0.0
    q, r = divmod(m, g)
    clogc = 0.0
    for c, k in ((q + 1, r), (q, g - r)):
        if c > 1:
            clogc += k * c * math.log(c)
    return math.log(m) - clogc / m


def tour_stagnation(points: np.ndarray, grid_size: int) -> float:
    """Stagnation of one iteration: ``1 - H / H_max``, from the ants' tours.

    ``points`` is ``(m, n)``, the grid index each ant chose on each link. The tours are
    n + 1 decisions: the edge S -> link 1, the n - 1 edges between links, link n -> T. ``H``
    is the sum over the decisions of the entropy of the ants' distribution over that
    decision's edges (G, G^2, ..., G^2, G of them), and ``H_max`` the largest sum m ants can
    reach. 0: the ants are spread as evenly as they can be; 1: every ant walked the same
    tour (also for m = 1 or no links). The colony computes the same value from its edge
    counts.
    """
    points = np.asarray(points)
    m, n = points.shape
    if n == 0:
        return 1.0
    h_max = 2 * _max_entropy(m, grid_size) + (n - 1) * _max_entropy(m, grid_size**2)
    if h_max <= 0.0:
        return 1.0
    decisions = [points[:, 0]] + [points[:, k] * grid_size + points[:, k + 1]
                                  for k in range(n - 1)] + [points[:, -1]]
    h = 0.0
    for d in decisions:
        c = np.unique(d, return_counts=True)[1] / m
        h -= float((c * np.log(c)).sum())
    return min(1.0, max(0.0, 1.0 - h / h_max))


def grid_lambdas(grid: int | str) -> np.ndarray:
    """The lambda grid: ``N`` evenly spaced values in [0, 1], or the paper grid for ``"paper"``."""
    if grid == "paper":
        return PAPER_GRID.copy()
    return np.linspace(0.0, 1.0, int(grid))


@dataclass(frozen=True)
class ColonySnapshot:
    """The colony's state after one iteration (all arrays are read-only copies).

    Attributes:
        iteration: iterations done so far (1-based; the iteration this snapshot follows).
        lambdas: ``(m, n)`` every ant's lambdas in this iteration.
        tours: ``(m, n + 2, 2)`` every ant's tour points, S first and T last.
        lengths: ``(m,)`` tour lengths.
        iter_best: index of this iteration's best ant (lowest index on ties).
        iter_worst: index of this iteration's worst ant.
        best_length: best length so far (exactly ``path_length(best_path)``).
        best_lambdas: ``(n,)`` lambdas of the best so far.
        best_path: ``(n + 2, 2)`` points of the best so far.
        best_iteration: iteration in which ``best_length`` was first reached.
        pheromone: ``(n + 1, G, G)`` pheromone per layer pair after this iteration's updates
            (see the module docstring for the layout).
        grid_values: ``(n, G)`` candidate lambdas per link used in this iteration.
        q0: the exploitation probability used in this iteration (0 for classic).
        history: ``(iteration,)`` best so far after each iteration.
        iter_best_history: ``(iteration,)`` iteration best length of each iteration (of the
            ants' own tours, before the local search).
        done: True once ``iteration == Nc``.
        stagnation: this iteration's stagnation measure in [0, 1]: one minus the normalised
            tour entropy of the ants' points (see :func:`tour_stagnation`); 0 = the ants'
            points are spread as evenly as m ants can spread over the grid, 1 = every ant
            walked the same tour.
        restarted: True if the pheromone was re-initialised after this iteration (the
            improved variant's stagnation response, ``--restart``).
        stagnation_history: ``(iteration,)`` the stagnation measure of each iteration.
        restarts: pheromone re-initialisations so far.
    """

    iteration: int
    lambdas: np.ndarray
    tours: np.ndarray
    lengths: np.ndarray
    iter_best: int
    iter_worst: int
    best_length: float
    best_lambdas: np.ndarray
    best_path: np.ndarray
    best_iteration: int
    pheromone: np.ndarray
    grid_values: np.ndarray
    q0: float
    history: np.ndarray
    iter_best_history: np.ndarray
    done: bool
    stagnation: float
    restarted: bool
    stagnation_history: np.ndarray
    restarts: int


class Colony:
    """An ant colony refining a route through ``portals`` (classic or improved variant).

    Args:
        start, target: shape ``(2,)``.
        portals: ``(n, 2, 2)``; portal ``i`` runs from end A (lambda 0) to end B (lambda 1).
            ``n`` may be 0 (S and T in one cell: the path is S -> T).
        obstacles: shapely Polygons, for the improved variant's obstacle factor d(j, b).
        params: the colony parameters.
        kernel: ``"c"`` (the compiled loop) or ``"numpy"`` (the reference); both give the
            same run. Default: :func:`default_kernel`.

    ``step()`` advances one iteration and returns a :class:`ColonySnapshot`; ``run()`` goes to
    the end. ``set_params(**changes)`` changes parameters between steps (structural ones restart).
    """

    # set in _restart / _update_geometry, declared here because methods above those read them
    _snap: ColonySnapshot | None
    _tri: np.ndarray | None  # None for long rows (cumsum instead of the matmul)
    _query_delta: float | None  # the delta the cached queries were made with
    _kbuf: dict[str, np.ndarray] | None  # the compiled loop's buffers, made when first needed
    _D_rows: list[list[list[float]]] | None  # the local search's lists, made when first needed
    _D_cols: list[list[list[float]]] | None

    def __init__(
        self,
        start: Sequence[float] | np.ndarray,
        target: Sequence[float] | np.ndarray,
        portals: np.ndarray,
        obstacles: Sequence[Any] = (),
        params: ColonyParams | None = None,
        kernel: str | None = None,
    ) -> None:
        kernel = default_kernel() if kernel is None else kernel
        if kernel not in KERNELS:
            raise ValueError(f"kernel {kernel!r}: one of {', '.join(KERNELS)}")
        if kernel == "c" and _compiled is None:
            raise ValueError("kernel 'c': planner.colony._kernel is not built (reinstall antlink)")
        self._kernel = kernel
        self._start = np.asarray(start, dtype=float).reshape(2)
        self._target = np.asarray(target, dtype=float).reshape(2)
        portals = np.asarray(portals, dtype=float)
        if portals.size == 0:
            portals = np.zeros((0, 2, 2))
        if portals.ndim != 3 or portals.shape[1:] != (2, 2):
            raise ValueError(f"portals must have shape (n, 2, 2), got {portals.shape}")
        self._portals = portals
        self._n = len(portals)
        obstacles = tuple(obstacles)
        self._obstacles = obstacles  # d(j, b) through planner.geometry.obstacle_distance_for
        self._d_st = float(np.hypot(*(self._target - self._start))) or 1.0
        self._params = params if params is not None else ColonyParams()
        self._restart()

    # ------------------------------------------------------------------ public API

    @property
    def params(self) -> ColonyParams:
        """The current parameters."""
        return self._params

    @property
    def done(self) -> bool:
        """True once the iteration budget Nc is spent."""
        return self._iteration >= self._params.iterations

    @property
    def snapshot(self) -> ColonySnapshot | None:
        """The latest snapshot (None before the first step)."""
        if self._iteration == 0:
            return None
        if self._snap is None or self._snap.iteration != self._iteration:
            self._snap = self._make_snapshot()
        return self._snap

    @property
    def kernel(self) -> str:
        """The iteration loop this colony runs: ``"c"`` or ``"numpy"`` (the same runs)."""
        return self._kernel

    @property
    def n_links(self) -> int:
        """Number of link lines ``n`` the route crosses."""
        return self._n

    def step(self) -> ColonySnapshot:
        """Advance one iteration and return its snapshot (no-op once done)."""
        if not self.done:
            self._advance(self._iteration + 1)
        snap = self.snapshot
        if snap is None:  # Nc == 0 cannot happen (params range), kept for type checkers
            raise RuntimeError("colony has no iterations")
        return snap

    def run_until(self, iteration: int) -> ColonySnapshot:
        """Run up to ``iteration`` (at most Nc, at least one step) and return its snapshot:
        the same run as stepping there, without a snapshot per iteration."""
        self._advance(min(max(iteration, self._iteration, 1), self._params.iterations))
        snap = self.snapshot
        assert snap is not None
        return snap

    def run(self) -> ColonySnapshot:
        """Run the remaining iterations and return the final snapshot."""
        self._advance(self._params.iterations)
        return self.step()

    def set_params(self, **changes: Any) -> bool:
        """Change parameters; returns True if the colony restarted.

        Structural parameters (variant, ants, iterations, grid, refine, seed) restart the
        colony from iteration 0. The others (alpha, beta, rho, q, tau0, local_rate, delta, mu0,
        epsilon, global_update, global_floor, restart, mmas, local_search) apply from the next
        iteration, keeping the pheromone and the best so far.

        Raises:
            ValueError: for an unknown name or an out-of-range value (nothing changes).
        """
        new = self._params.replace(**changes)
        restart = self._params.changed_structural(new)
        old = self._params
        self._params = new
        if restart:
            self._restart()
        elif (new.beta, new.mu0, new.epsilon) != (old.beta, old.mu0, old.epsilon):
            self._update_heuristic()
        return restart

    # ------------------------------------------------------------------ set-up

    def _restart(self) -> None:
        p = self._params
        n = self._n
        self._rng = np.random.default_rng(p.seed)
        base = grid_lambdas(p.grid)
        check_colony_size(n, len(base))
        self._G = G = len(base)
        self._grid = np.tile(base, (n, 1))  # (n, G)
        self._half = np.full(n, 0.5)  # refine window half-widths
        self._refine_ref = np.inf
        self._refines = 0
        self._last_refine = 0
        self._tau = np.full((n + 1, G, G), p.tau0)
        self._iteration = 0
        self._history = np.empty(p.iterations)
        self._iter_hist = np.empty(p.iterations)
        self._stag_hist = np.empty(p.iterations)
        self._restarts = 0
        self._restarted = False
        self._last_restart = 0
        # local search cache: start tour -> (edges, length) of its result, None = no gain
        self._ls_cache: dict[bytes, tuple[np.ndarray, float] | None] = {}
        self._tau_min = 0.0
        self._rb_length = np.inf  # best tour since the last restart (MMAS schedule)
        self._rb_iteration = 0
        self._rb_edges = np.zeros(n + 1, dtype=np.intp)
        self._tau_max = p.tau0  # MMAS: max(tau0, the largest deposit so far)
        self._dep_max = 0.0
        # MMAS lower limit (ACOTSP, see _mmas_ratio): p_x = the n-th root of p_best, the
        # probability of the best edge per decision; avg = (G + 1) / 2 candidates per decision
        p_x = MMAS_P_BEST ** (1.0 / max(n, 1))
        self._p_dec = p_x
        self._avg1 = (G + 1) / 2.0 - 1.0 if G > 1 else 1.0
        layers = np.arange(1, n + 1)
        self._ls_halves = [h for h in (layers[0::2], layers[1::2]) if len(h)]
        self._ls_halves_py = [h.tolist() for h in self._ls_halves]
        self._kG2 = np.arange(n + 1) * (G * G)
        self._shift_steps = np.array([[1], [-1]])
        self._not_run = ~np.triu(np.ones((n, n), dtype=bool))  # l > r is no run
        self._best_length = np.inf
        self._best_exact = np.inf
        self._best_idx = np.zeros(n + 2, dtype=np.intp)
        self._best_lambdas = np.full(n, np.nan)
        self._best_path = np.zeros((n + 2, 2))
        self._best_iteration = 0
        self._snap = None
        self._last: tuple = ()
        m = p.ants
        self._counts = np.arange(m * (n + 1) + 1, dtype=float)
        # tour entropy (tour_stagnation): c log c per possible count of ants on one point
        self._clogc = np.zeros(m + 1)
        self._clogc[2:] = self._counts[2 : m + 1] * np.log(self._counts[2 : m + 1])
        # the largest total entropy: m ants spread over the G edges out of S, the G^2 edges
        # of each inner block and the G edges into T (sum over the n + 1 blocks)
        self._h_max = (_max_entropy(m, G) * (2 if n else 1)
                       + max(n - 1, 0) * _max_entropy(m, G * G)) if n else 0.0
        self._h_log = (n + 1) * math.log(m) if m > 0 else 0.0
        self._keep_key = (-1.0, -1.0)
        self._keep = self._counts
        nG = n * G
        # --- buffers and lookup tables of the iteration kernel (see _iterate)
        self._E = np.empty((n + 1, m), dtype=np.intp)  # this iteration's edge ids
        self._E_flat = self._E.reshape(-1)
        self._lengths = np.empty(m)
        self._tau_choice = self._tau[:n].reshape(nG, G)  # a view: tau is updated in place
        self._tau_flat = self._tau.reshape(-1)
        self._W = np.empty((nG, G))
        self._table = np.empty((2 * nG, G))  # sampling rows, then greedy rows
        self._cdf = self._table[:nG]
        self._greedy = self._table[nG:]
        self._table_flat = self._table.reshape(-1)
        self._ss = self._table_flat.searchsorted
        # short rows (G <= MATMUL_CUMSUM_MAX_G): per-row cumulative sums as W @ upper-triangular
        # ones (the same sums in the same order as cumsum on rows, much cheaper), and row
        # totals and offsets as full (nG, G) arrays (numpy runs same-shape operations as one
        # loop, column broadcasts as one loop per row); long rows: cumsum and broadcasts
        rowid = np.arange(2 * nG, dtype=float)[:, None]
        if G <= MATMUL_CUMSUM_MAX_G:
            self._tri = np.triu(np.ones((G, G)))
            self._last_col = (np.arange(nG * G, dtype=np.intp) // G * G + G - 1).reshape(nG, G)
            rowid = np.repeat(rowid, G, axis=1)
        else:
            self._tri = None
        self._rowid_s = rowid[:nG]  # row r of the table is offset by r
        self._rowid_g = rowid[nG:]
        self._greedy[...] = self._rowid_g + 1.0  # any monotone content: the table stays sorted
        self._steps = (np.arange(G)[None, :] >= np.arange(G)[:, None]).astype(float)
        self._layer_off1 = (np.arange(n) * G + 1.0)[:, None]
        flat_pos = np.arange(2 * nG * G, dtype=np.intp)
        self._jtab_take = (flat_pos % G).astype(float).take  # table position -> point j
        self._J = np.zeros((n + 2, m))  # point index per layer (S, T: 0), as floats: exact
        self._J_rows = list(self._J[1 : n + 1])
        self._edge_base = (np.arange(n + 1) * float(G * G))[:, None]
        self._layer_idx = np.arange(n + 2)
        # random numbers: drawn in chunks of whole iterations (the same stream as one draw per
        # iteration); the per-iteration queries are derived from them per chunk
        self._nd = 2 if p.variant == "improved" else 1
        chunk = max(1, min(p.iterations, DRAW_CHUNK // max(1, self._nd * n * m)))
        self._draw_buf = np.empty((chunk, self._nd, n, m))
        self._query_buf = np.empty((chunk, n, m))
        self._greedy_buf = np.empty((chunk, n, m), dtype=bool)
        self._offset_buf = np.empty((chunk, n, m))
        self._draw_start = 0
        self._draw_count = 0
        self._queries = self._query_buf[:0]
        self._query_delta = None
        self._kbuf = None
        self._update_geometry()
        self._mid_edges = self._initial_path_edges()

    def _update_geometry(self) -> None:
        """Points, distances, heuristic inputs for the current grids (once per grid)."""
        n, G = self._n, self._G
        a = self._portals[:, 0, :]
        b = self._portals[:, 1, :]
        pts = a[:, None, :] + (b - a)[:, None, :] * self._grid[:, :, None]  # (n, G, 2)
        X = np.empty((n + 2, G, 2))
        X[0] = self._start
        X[1:-1] = pts
        X[-1] = self._target
        self._X = X
        diff = X[1:, None, :, :] - X[:-1, :, None, :]  # (n+1, G, G, 2)
        self._D = np.sqrt((diff**2).sum(axis=-1))  # (n+1, G, G)
        self._Dflat = self._D.reshape(-1)
        self._ls_cache.clear()  # cached descents were on the old grid's distances
        self._D_rows = None
        self._D_cols = None
        # target-side quantities of the n choice blocks (block p lands on layer p+1 = link p)
        self._dT = np.sqrt(((pts - self._target) ** 2).sum(axis=-1))  # (n, G)
        if self._refines and GAMMA_FIRST_STAGE_ONLY:
            self._dob = np.zeros((n, G))  # unused: the obstacle factor is off after refining
        elif self._obstacles and n:
            dob = obstacle_distance_for(self._obstacles)(pts.reshape(-1, 2))
            self._dob = dob.reshape(n, G)
        else:
            self._dob = np.full((n, G), np.nan)  # no obstacles: gamma = 1
        self._update_heuristic()

    def _initial_path_edges(self) -> np.ndarray:
        """Edge ids (n + 1,) of the tour through the grid points nearest lambda = 0.5."""
        n, G = self._n, self._G
        mid = np.zeros(n + 2, dtype=np.intp)
        mid[1:-1] = np.abs(self._grid - 0.5).argmin(axis=1)
        return np.arange(n + 1) * G * G + mid[:-1] * G + mid[1:]

    def _update_heuristic(self) -> None:
        """H = eta^beta * gamma^epsilon for the n choice blocks, shape (n, G, G)."""
        p = self._params
        n, G = self._n, self._G
        D = self._D[:n]
        if p.variant == "classic":
            eta = 1.0 / np.maximum(D, DIST_REG * self._d_st)
            self._eta_beta = eta**p.beta
            self._gamma_eps = np.ones((n, G))
            self._H = np.maximum(self._eta_beta, H_MIN).reshape(n * G, G)
            return
        # improved: A*-style eta (formula 9) with mu = 1 + (mu0 - 1) d_jT / d_ST
        dT = self._dT
        if self._refines and REFINE_LOOKAHEAD:
            # refined windows: the distance to go is estimated along the incumbent, from j
            # to the incumbent's next point and on to T (the straight d_jT cuts obstacles)
            bp = self._best_path
            seg = np.sqrt(((bp[1:] - bp[:-1]) ** 2).sum(axis=1))
            rest = np.concatenate((np.cumsum(seg[::-1])[::-1], [0.0]))  # from layer l to T
            nxt = bp[2:]  # (n, 2): next incumbent point after link k
            pts = self._X[1:-1]
            dT = np.sqrt(((pts - nxt[:, None, :]) ** 2).sum(axis=-1)) + rest[2:, None]
        mu = np.maximum(1.0 + (p.mu0 - 1.0) * dT / self._d_st, 1.0)  # (n, G)
        n_next = np.full((n, 1), float(G))
        if n:
            n_next[-1] = 1.0  # from the last link the only next node is T
        f = D + (mu * dT + 1.0 / n_next)[:, None, :]
        gamma = 1.0 / (self._dob + OBSTACLE_REG * self._d_st)  # (n, G), formula 11
        gamma[np.isnan(gamma)] = 1.0
        # the obstacle factor is used "at the beginning of searching": on the full-link grid
        # only; once refine has narrowed the windows it is dropped (docs/algorithm.md)
        eps = 0.0 if (self._refines and GAMMA_FIRST_STAGE_ONLY) else p.epsilon
        self._eta_beta = (1.0 / f) ** p.beta
        self._gamma_eps = gamma**eps
        H = self._eta_beta * self._gamma_eps[:, None, :]
        self._H = np.maximum(H, H_MIN).reshape(n * G, G)


    # ------------------------------------------------------------------ one iteration

    def _advance(self, until: int) -> None:
        """Run iterations up to ``until`` (1-based, inclusive) with this colony's kernel."""
        if self._kernel == "numpy" or self._n == 0:
            while self._iteration < until:
                self._iterate()
            return
        while self._iteration < until:
            self._run_compiled(self._iteration + 1, until + 1)

    def _run_compiled(self, it_from: int, it_to: int) -> None:
        """Iterations ``it_from .. it_to - 1`` in planner/colony/_kernel.c (it stops early for a
        refine): the same phases and float operations as :meth:`_iterate` (the reference),
        the uniforms drawn from the same generator in the same order, then the Python-side
        bookkeeping."""
        p = self._params
        n, G, m = self._n, self._G, p.ants
        improved = self._nd == 2
        if improved and self._keep_key != (p.local_rate, p.rho):
            self._keep = (1.0 - p.rho) * (1.0 - p.local_rate) ** self._counts
            self._keep_key = (p.local_rate, p.rho)
        if self._kbuf is None:
            c, ne = p.iterations, self._tau_flat.size
            i64 = np.int64
            self._kbuf = {
                "iter_best": np.empty(c), "stag": np.empty(c),
                "best_rows": np.zeros((c, n + 2), dtype=i64),
                "new_best": np.zeros(c, dtype=np.int8), "restarted": np.zeros(c, dtype=np.int8),
                "best_idx": np.zeros(n + 2, dtype=i64), "ls_idx": np.zeros(n + 2, dtype=i64),
                "ls_c": np.empty(G), "ls_pre": np.empty(max(n, 1)), "ls_cur": np.empty(n + 1),
                "ls_sh": np.zeros(n + 2, dtype=i64), "cnt": np.zeros(ne, dtype=i64),
                "clog": np.empty(ne), "draws": np.empty(self._nd * n * m),
                "stamp": np.zeros(n * G, dtype=i64),
            }
        b = self._kbuf
        mode = {"floor": 0, "classic": 1}.get(p.global_update, 2)
        ds = np.array([p.alpha, p.rho, p.tau0, p.q, p.delta, p.global_floor, LS_WINDOW,
                       self._h_log, self._h_max, RESTART_STAGNATION, self._p_dec, self._avg1,
                       self._best_length, self._rb_length, self._tau_max, self._dep_max,
                       self._tau_min, TAU_MIN_REL * p.tau0])
        ints = np.array([p.iterations, improved, p.mmas == "on", p.restart == "on",
                         p.local_search == "on", mode, INITIAL_PATH_ANT, RESTART_PATIENCE,
                         RESTART_IDLE, LS_MAX_SWEEPS, bool(p.refine), REFINE_PATIENCE,
                         self._best_iteration, self._rb_iteration, self._last_restart,
                         self._restarts, self._last_refine], dtype=np.int64)
        rb = np.array(self._rb_edges, dtype=np.int64)
        mid = np.asarray(self._mid_edges, dtype=np.int64)
        bitgen = self._rng.bit_generator
        with bitgen.lock:
            nxt, ib, iw, q0, refine = _compiled.run_iterations(
                n, G, m, it_from, it_to, bitgen.capsule,
                self._tau_flat, self._H, self._W, self._table, self._Dflat, b["draws"],
                self._E, self._lengths, b["cnt"], self._keep, self._clogc, b["clog"], mid,
                b["best_idx"], rb, b["iter_best"], b["stag"], b["best_rows"], b["new_best"],
                b["restarted"], b["ls_idx"], b["ls_c"], b["ls_pre"], b["ls_cur"], b["ls_sh"],
                ds, ints, b["stamp"])
        self._best_length, self._rb_length = float(ds[12]), float(ds[13])
        self._tau_max, self._dep_max, self._tau_min = float(ds[14]), float(ds[15]), float(ds[16])
        (self._best_iteration, self._rb_iteration, self._last_restart,
         self._restarts) = (int(v) for v in ints[12:16])
        self._rb_edges = rb
        # per-iteration records: the best tour's exact length where it changed
        r0 = 0
        rows = nxt - it_from
        self._iter_hist[it_from - 1 : nxt - 1] = b["iter_best"][r0 : r0 + rows]
        self._stag_hist[it_from - 1 : nxt - 1] = b["stag"][r0 : r0 + rows]
        new_best, best_rows = b["new_best"], b["best_rows"]
        hist = self._history
        exact = self._best_exact
        for r in range(rows):
            if new_best[r0 + r]:
                self._best_idx = best_rows[r0 + r].astype(np.intp)
                self._best_path = self._X[self._layer_idx, self._best_idx]
                self._best_lambdas = self._grid[self._layer_idx[1:-1] - 1, self._best_idx[1:-1]]
                exact = self._best_exact = path_length(self._best_path)
            hist[it_from - 1 + r] = exact
        self._iteration = it = nxt - 1
        self._last = (self._E, self._lengths, int(ib), int(iw), float(q0), self._grid, self._X)
        self._restarted = bool(b["restarted"][r0 + rows - 1])
        if refine:
            self._last_refine = it
            self._refine()

    def _fill_queries(self, i0: int) -> None:
        """Queries of iterations ``i0 + 1 ..`` (0-based ``i0``): the layer offset ``k G + 1``
        minus the roulette draw, plus ``n G`` where the greedy draw is <= q0 (greedy rows).

        The draws of a chunk of iterations come from one generator call into a preallocated
        buffer (the same stream as one call per iteration); after a change of delta the
        queries of the current chunk are recomputed from the same draws.
        """
        p = self._params
        if not (self._draw_start <= i0 < self._draw_start + self._draw_count):
            self._draw_count = min(len(self._draw_buf), p.iterations - i0)
            self._draw_start = i0
            self._rng.random(out=self._draw_buf[: self._draw_count])
        c = self._draw_count
        draws = self._draw_buf[:c]
        query = self._query_buf[:c]
        np.subtract(self._layer_off1, draws[:, 0], out=query)  # (c, n, m)
        if self._nd == 2:
            its = np.arange(self._draw_start + 1, self._draw_start + c + 1)
            q0 = p.delta * (p.iterations - its) / p.iterations
            q0[q0 <= 0.0] = -1.0  # q0 = 0: no greedy choice at all (draws may be 0.0)
            greedy = self._greedy_buf[:c]
            offset = self._offset_buf[:c]
            np.less_equal(draws[:, 1], q0[:, None, None], out=greedy)
            np.multiply(greedy, float(self._n * self._G), out=offset)  # n G or 0 (exactly)
            np.add(query, offset, out=query)
        self._queries = query
        self._query_delta = p.delta

    def _iterate(self) -> None:
        """One iteration, in named phases: construct, evaluate, local search, pheromone,
        stagnation (ACOTSP's loop)."""
        p = self._params
        n = self._n
        it = self._iteration + 1
        improved = self._nd == 2
        q0 = p.delta * (p.iterations - it) / p.iterations if improved else 0.0
        E = self._E
        if n:
            self._construct(it, q0, improved)
        else:
            E[0] = 0  # S -> T
        if it == 1 and INITIAL_PATH_ANT:
            # ant 0 of the first iteration walks the initial (Dijkstra) path: the grid points
            # nearest lambda = 0.5 (exactly the midpoints when the grid holds 0.5). Ants do
            # not interact within a walk (lockstep), so replacing its tour afterwards is the
            # same as steering it; its random draws are consumed and ignored.
            E[:, 0] = self._mid_edges

        # --- evaluate: lengths, iteration best (L_g) and worst (L_b) of the ants' own tours
        lengths = self._lengths
        np.add.reduce(self._Dflat.take(E), axis=0, out=lengths)
        ib = int(lengths.argmin())
        iw = int(lengths.argmax())
        lg = float(lengths[ib])
        lb = float(lengths[iw])

        # --- local search (ours) on the iteration best; the ants' tours stay as built
        sel, ls = E[:, ib], lg
        if (improved and n and p.local_search == "on"
                and lg <= self._best_length * (1.0 + LS_WINDOW)):
            sel, ls = self._local_search(sel, lg)
        if ls < self._best_length:
            self._best_idx = self._tour_indices(sel[:, None])[0]
            self._best_path = self._X[self._layer_idx, self._best_idx]
            self._best_lambdas = self._grid[self._layer_idx[1:-1] - 1, self._best_idx[1:-1]]
            self._best_length = ls  # as summed from D: compared with other tours' sums
            self._best_exact = path_length(self._best_path)  # what is reported
            self._best_iteration = it

        # --- pheromone
        cnt = np.bincount(self._E_flat, None, self._tau_flat.size)
        if improved:
            self._update_improved(it, cnt, sel, ls, lb)
        else:
            self._update_classic(cnt)

        # --- stagnation: measure, record, respond
        self._history[it - 1] = self._best_exact
        self._iter_hist[it - 1] = lg
        self._stag_hist[it - 1] = self._stagnation(cnt)
        self._iteration = it
        self._last = (E, lengths, ib, iw, q0, self._grid, self._X)
        self._restarted = False
        if improved and p.restart == "on" and it < p.iterations and self._stagnated(it):
            self._reinitialise()
        if (p.refine and n and it < p.iterations
                and it - self._best_iteration >= REFINE_PATIENCE
                and it - self._last_refine >= REFINE_PATIENCE):
            self._last_refine = it
            self._refine()

    def _construct(self, it: int, q0: float, improved: bool) -> None:
        """Every ant's walk S -> link 1 -> ... -> link n: edge ids into ``self._E``."""
        p = self._params
        n = self._n
        k = it - 1 - self._draw_start
        if k >= len(self._queries) or self._query_delta != p.delta:
            self._fill_queries(it - 1)
            k = it - 1 - self._draw_start
        query = self._queries[k]  # (n, m): k G + 1 - u (+ n G for a greedy choice)
        W = self._weights()  # formulas 4 / 10, one row per (block k, point i)
        # Row r = k*G + i of the table holds r + (cumulative probabilities of row i of
        # block k), ending exactly at r + 1; rows nG + r (improved) hold the greedy choice
        # (argmax, formula 12) as a step from r' to r' + 1 at the argmax column.
        # A query r + u, u in (0, 1], found with searchsorted, lands in row r at the
        # roulette-wheel choice: one vectorised lookup per layer for all ants.
        cdf = self._cdf
        if self._tri is not None:
            np.matmul(W, self._tri, cdf)
            np.divide(cdf, self._table_flat.take(self._last_col), cdf)  # row totals
        else:
            np.cumsum(W, axis=1, out=cdf)
            np.divide(cdf, cdf[:, -1:], cdf)
        np.add(cdf, self._rowid_s, cdf)
        if improved and q0 > 0.0:
            greedy = self._greedy
            self._steps.take(W.argmax(axis=1), 0, greedy, "clip")
            np.add(greedy, self._rowid_g, greedy)
        # walk: the query of an ant at point j of layer k is j + query[k]; searchsorted
        # returns the table position of its choice (row, column); the chosen points j
        # go straight into J (the points of every ant on every layer)
        ss = self._ss
        jt = self._jtab_take
        J = self._J_rows
        q = query[0]  # every ant starts at S (point 0 of layer 0)
        for k in range(n - 1):
            jt(ss(q), None, J[k], "clip")
            q = J[k] + query[k + 1]
        jt(ss(q), None, J[n - 1], "clip")
        # edge ids k G^2 + i G + j from consecutive points (the step to T lands on 0)
        Jx = self._J
        Ef = np.multiply(Jx[:-1], float(self._G))
        np.add(Ef, Jx[1:], out=Ef)
        np.add(Ef, self._edge_base, out=self._E, casting="unsafe")  # exact small integers

    def _update_improved(self, it: int, cnt: np.ndarray, sel: np.ndarray, ls: float,
                         lb: float) -> None:
        """Formulas 14 and 15 (and, ours, the MMAS limits and schedule)."""
        p = self._params
        flat = self._tau_flat
        rho = p.rho
        tau0 = p.tau0
        # local update (formula 14) in lockstep: an edge crossed by c ants, c times, fused
        # with the evaporation of formula 15: tau <- (1 - rho) (tau0 + (tau - tau0) (1 - lambda)^c)
        if self._keep_key != (p.local_rate, rho):
            self._keep = (1.0 - rho) * (1.0 - p.local_rate) ** self._counts
            self._keep_key = (p.local_rate, rho)
        np.subtract(flat, tau0, flat)
        np.multiply(flat, self._keep.take(cnt), flat)
        np.add(flat, (1.0 - rho) * tau0, flat)
        # global update (formula 15) on the selected tour: the (locally searched) iteration
        # best, or with mmas (ours) on ACOTSP's schedule the best tour since the last restart
        if ls < self._rb_length:
            self._rb_length = ls
            self._rb_edges = sel.copy()
            self._rb_iteration = it
        lG = self._best_length
        mmas = p.mmas == "on"
        lk = ls
        if mmas and (it - self._last_restart) % self._bs_every() == 0:
            sel = self._rb_edges
            lk = self._rb_length
        factor = (ls - lG) / lG if lG > 0.0 else 0.0
        mode = p.global_update
        if mode == "floor":
            factor = max(factor, p.global_floor)
        deposit = (p.q / lk) * factor * (ls + lb) / 2.0 if lk > 0.0 else 0.0
        if factor == 0.0 and mode == "classic" and lk > 0.0:
            deposit = p.q / lk
        flat[sel] += rho * deposit  # n + 1 distinct edges (no ufunc.at needed)
        if mmas:
            # tau_max = max(tau0, the largest deposit so far): no update lifts an edge above
            # it (a convex mix of tau and tau0, times 1 - rho, plus rho times a deposit), so
            # only the lower limit needs enforcing
            if deposit > self._dep_max:
                self._dep_max = deposit
            self._tau_max = max(tau0, self._dep_max)
            tau_min = self._tau_max * self._mmas_ratio(self._q0_next(it))
        else:
            tau_min = TAU_MIN_REL * tau0
        np.maximum(flat, tau_min, out=flat)
        self._tau_min = tau_min

    def _update_classic(self, cnt: np.ndarray) -> None:
        """Formulas 6-7: every ant deposits Q / L_k on its tour."""
        p = self._params
        n = self._n
        flat = self._tau_flat
        lengths = self._lengths
        inv = np.divide(p.q, lengths, out=np.zeros(len(lengths)), where=lengths > 0.0)
        dep = np.bincount(self._E_flat, weights=np.tile(inv, n + 1), minlength=flat.size)
        flat *= 1.0 - p.rho
        flat += p.rho * dep
        self._tau_min = TAU_MIN_REL * p.tau0
        np.maximum(flat, self._tau_min, out=flat)

    def _weights(self) -> np.ndarray:
        """W = tau^alpha * eta^beta * gamma^epsilon for every choice row (formulas 4 / 10).

        tau^alpha as exp(alpha log tau): numpy's vectorised exp and log are faster than its
        scalar pow loop (tau >= tau_min > 0 always)."""
        alpha = self._params.alpha
        W = self._W
        if alpha == 1.0:
            np.multiply(self._tau_choice, self._H, W)
        else:
            np.log(self._tau_choice, W)
            np.multiply(W, alpha, W)
            np.exp(W, W)
            np.multiply(W, self._H, W)
        return W

    def _local_search(self, edges: np.ndarray, length: float) -> tuple[np.ndarray, float]:
        """Point-exchange descent with segment shifts on one tour (ours; the colony's own
        local search). Returns the improved tour's edge ids and length.

        Move one point at a time to the grid point of its link that is shortest between its
        two neighbours, the odd links together then the even ones (their neighbours are
        fixed, so every move shortens the tour); when no point moves, try shifting a run of
        consecutive points (:meth:`_segment_shift`); stop when neither helps. Results are
        cached per start tour: a converged colony repeats tours.
        """
        key = edges.tobytes()
        if key in self._ls_cache:
            hit = self._ls_cache[key]
        else:
            n, G = self._n, self._G
            if n <= LS_PY_MAX_N:
                pts = [0, *(edges[:-1] % G).tolist(), 0]
                self._descend_py(pts)
                idx = np.array(pts, dtype=np.intp)
            else:
                idx = np.zeros(n + 2, dtype=np.intp)
                idx[1:-1] = edges[:-1] % G
                self._descend(idx)
            out = self._edge_ids_of(idx)
            out_len = float(self._Dflat.take(out).sum())
            hit = (out, out_len) if out_len < length else None
            if len(self._ls_cache) >= LS_CACHE_SIZE:
                self._ls_cache.clear()
            self._ls_cache[key] = hit
        return (edges, length) if hit is None else hit

    def _descend(self, idx: np.ndarray) -> None:
        """The local search's descent on layer points ``idx`` ``(n + 2,)`` (in place), with
        numpy: the reference that :meth:`_descend_py` reproduces exactly."""
        D = self._D
        for _ in range(LS_MAX_SWEEPS):
            moved = False
            for L in self._ls_halves:
                c = D[L - 1, idx[L - 1], :] + D[L, :, idx[L + 1]]
                r = np.arange(len(L))
                j = c.argmin(axis=1)
                better = c[r, j] < c[r, idx[L]]
                if better.any():
                    idx[L[better]] = j[better]
                    moved = True
            if not moved and not self._segment_shift(idx):
                break

    def _descend_py(self, idx: list[int]) -> None:
        """:meth:`_descend` on Python lists, for short routes (n <= LS_PY_MAX_N): the same
        float operations in the same order, so the same moves bit for bit, without the ~1 us
        a numpy call costs before it touches data (a paper-route descent is ~100 calls)."""
        if self._D_rows is None:
            self._D_rows = self._D.tolist()  # [k][i][j]: layer k point i -> layer k+1 point j
            self._D_cols = self._D.transpose(0, 2, 1).tolist()  # [k][j][i]
        rows, cols = self._D_rows, self._D_cols
        assert cols is not None  # made with the rows
        halves = self._ls_halves_py
        for _ in range(LS_MAX_SWEEPS):
            moved = False
            for half in halves:
                # the points of one half have their neighbours in the other half: moving them
                # one after the other is the same as moving them together (as _descend does)
                for k in half:
                    c = list(map(_add, rows[k - 1][idx[k - 1]], cols[k][idx[k + 1]]))
                    low = min(c)
                    if low < c[idx[k]]:
                        idx[k] = c.index(low)  # the first minimum, as argmin
                        moved = True
            if not moved and not self._segment_shift_py(idx):
                break

    def _segment_shift_py(self, idx: list[int]) -> bool:
        """:meth:`_segment_shift` on Python lists (the same sums in the same order, the same
        first-minimum choice)."""
        n, G = self._n, self._G
        D = self._D_rows
        assert D is not None  # made by _descend_py, the only caller
        cur = [D[k][idx[k]][idx[k + 1]] for k in range(n + 1)]
        best = math.inf
        arg = None
        for step in (1, -1):
            sh = [i + step for i in idx]
            ok = [0 <= sh[i] < G for i in range(1, n + 1)]  # ok[i - 1]: may point i move?
            sh = [min(max(i, 0), G - 1) for i in sh]  # clipped as _segment_shift does
            pre = [0.0] * n  # pre[i]: the inner edges 1..i, summed left to right (cumsum)
            if n > 1:
                acc = D[1][sh[1]][sh[2]] - cur[1]
                pre[1] = acc
                for t in range(1, n - 1):
                    acc = acc + (D[t + 1][sh[t + 1]][sh[t + 2]] - cur[t + 1])
                    pre[t + 1] = acc
            for lo in range(n):
                if not ok[lo]:
                    continue
                head = (D[lo][idx[lo]][sh[lo + 1]] - cur[lo]) - pre[lo]
                for hi in range(lo, n):
                    if not ok[hi]:
                        break
                    v = head + (pre[hi] + (D[hi + 1][sh[hi + 1]][idx[hi + 2]] - cur[hi + 1]))
                    if v < best:
                        best, arg = v, (step, lo, hi)
        if arg is None or not best < 0.0:
            return False
        step, lo, hi = arg
        for i in range(lo + 1, hi + 2):
            idx[i] += step
        return True

    def _segment_shift(self, idx: np.ndarray) -> bool:
        """The local search's second move: shift a run of consecutive points l..r by one grid
        step (all +1 or all -1) when that shortens the tour; the best such move is applied.

        Point moves alone stall where a stretch of the path must slide sideways as a whole
        (each point is pinned by its neighbours). Every run is scored at once from prefix
        sums of the edge-length changes. Returns True if a move was applied.
        """
        n, G = self._n, self._G
        Df = self._Dflat
        kG2 = self._kG2  # k G^2: the first edge id of block k
        cur = Df.take(kG2 + idx[:-1] * G + idx[1:])  # edge k: layer k -> k + 1
        sh = idx + self._shift_steps  # (2, n + 2): every point moved by +1 (row 0) or -1
        ok = (sh[:, 1:-1] >= 0) & (sh[:, 1:-1] < G)  # (2, n): may point i move that way?
        sh = np.clip(sh, 0, G - 1)
        # edge l - 1 into a run starting at l, edge r out of a run ending at r, edges inside
        enter = Df.take(kG2[:-1] + idx[:-2] * G + sh[:, 1:-1]) - cur[:-1]  # (2, n)
        leave = Df.take(kG2[1:] + sh[:, 1:-1] * G + idx[2:]) - cur[1:]  # (2, n)
        inner = Df.take(kG2[1:-1] + sh[:, 1:-2] * G + sh[:, 2:-1]) - cur[1:-1]  # (2, n - 1)
        pre = np.zeros((2, n))
        np.cumsum(inner, axis=1, out=pre[:, 1:])  # pre[:, i]: inner edges 1..i
        bad = np.zeros((2, n + 1))
        np.cumsum(~ok, axis=1, out=bad[:, 1:])  # points among 1..i that cannot move
        # run l..r (1-based, l <= r): enter[l-1] + (pre[r-1] - pre[l-1]) + leave[r-1]
        change = (enter - pre)[:, :, None] + (pre + leave)[:, None, :]  # (2, n, n)
        invalid = self._not_run | ((bad[:, None, 1:] - bad[:, :-1, None]) != 0)
        change[invalid] = np.inf
        flat = int(change.argmin())
        if not change.flat[flat] < 0.0:
            return False
        d, rest = divmod(flat, n * n)
        lo, hi = divmod(rest, n)
        idx[lo + 1 : hi + 2] += 1 if d == 0 else -1
        return True

    def _edge_ids_of(self, idx: np.ndarray) -> np.ndarray:
        """Edge ids ``(n + 1,)`` of the tour through layer points ``idx`` ``(n + 2,)``."""
        G = self._G
        return np.arange(self._n + 1) * (G * G) + idx[:-1] * G + idx[1:]

    def _q0_next(self, it: int) -> float:
        p = self._params
        return max(0.0, p.delta * (p.iterations - it - 1) / p.iterations)

    def _mmas_ratio(self, q0: float) -> float:
        """tau_min / tau_max such that an ant builds the best tour with probability p_best
        when the pheromone has converged (ACOTSP's rule, extended to formula 12: a greedy
        choice, probability q0, always takes the best tour's edge)."""
        x = self._p_dec
        if x <= q0:
            return 1.0
        x = (x - q0) / (1.0 - q0)
        r = (1.0 - x) / (x * self._avg1)
        return min(1.0, r ** (1.0 / self._params.alpha)) if self._params.alpha > 0 else 1.0

    def _bs_every(self) -> int:
        """ACOTSP's schedule (MMAS with local search): every how many iterations the deposit
        goes to the best tour since the last restart instead of the iteration best."""
        age = self._iteration - self._last_restart
        for limit, every in ((25, 25), (75, 5), (125, 3), (250, 2)):
            if age < limit:
                return every
        return 1

    def _stagnated(self, it: int) -> bool:
        """The restart rule (ours, after ACOTSP): stagnated by the measure (>=
        RESTART_STAGNATION) with no new best for RESTART_PATIENCE iterations, or no better
        tour since the last restart for RESTART_IDLE iterations."""
        idle = it - max(self._rb_iteration, self._last_restart)
        if idle >= RESTART_IDLE:
            return True
        return (self._stag_hist[it - 1] >= RESTART_STAGNATION
                and it - max(self._best_iteration, self._last_restart) >= RESTART_PATIENCE)

    def _reinitialise(self) -> None:
        """The stagnation response: pheromone back to its initial value (the best so far is
        kept), as MMAS re-initialises to tau_max."""
        p = self._params
        self._tau.fill(self._tau_max if p.mmas == "on" else p.tau0)
        self._rb_length = np.inf
        self._restarts += 1
        self._restarted = True
        self._last_restart = self._iteration

    def _stagnation(self, cnt: np.ndarray) -> float:
        """One minus the normalised tour entropy of this iteration (see tour_stagnation)."""
        if self._h_max <= 0.0:
            return 1.0
        # sum over the edges of c log c, c = ants on the edge; per block the entropy is
        # log m - (sum c log c) / m
        h = self._h_log - float(self._clogc.take(cnt).sum()) / self._params.ants
        return min(1.0, max(0.0, 1.0 - h / self._h_max))

    def transition_terms(self, layer: int, point: int) -> dict[str, Any]:
        """The factors of the transition rule for one ant, as the next iteration will use them.

        ``layer`` is the link the ant chooses a point on (0 = the first link, whose previous
        layer is S), ``point`` the grid point it stands on in the previous layer (0 for S).
        Returns ``tau_alpha``, ``eta_beta``, ``gamma_epsilon`` and ``probability`` (the
        roulette-wheel probabilities, formula 4 or 10), one value per candidate point of link
        ``layer``, and ``q0``, the probability of the greedy choice (formula 12) in the next
        iteration. Classic variant: ``gamma_epsilon`` is all ones and ``q0`` is 0.

        Raises:
            ValueError: for a layer outside ``0 .. n - 1`` or a point outside the grid.
        """
        n, G = self._n, self._G
        if not 0 <= layer < n:
            raise ValueError(f"layer {layer}: the route has {n} link(s) (0 .. {n - 1})")
        hi = 0 if layer == 0 else G - 1
        if not 0 <= point <= hi:
            raise ValueError(f"point {point}: out of range 0 .. {hi} for layer {layer}")
        p = self._params
        tau_alpha = self._tau[layer, point] ** p.alpha
        eta_beta = self._eta_beta[layer, point].copy()
        gamma_eps = self._gamma_eps[layer].copy()
        w = np.maximum(tau_alpha * eta_beta * gamma_eps, 0.0)
        total = w.sum()
        prob = w / total if total > 0 else np.full(G, 1.0 / G)
        it = self._iteration + 1
        q0 = 0.0
        if p.variant == "improved" and it <= p.iterations:
            q0 = max(0.0, p.delta * (p.iterations - it) / p.iterations)
        return {"tau_alpha": tau_alpha, "eta_beta": eta_beta, "gamma_epsilon": gamma_eps,
                "probability": prob, "q0": float(q0)}

    def _tour_indices(self, E: np.ndarray) -> np.ndarray:
        """Layer indices ``(k, n + 2)`` of the tours whose edge ids are the columns of E."""
        G = self._G
        idx = np.zeros((E.shape[1], self._n + 2), dtype=np.intp)
        idx[:, 1:-1] = E[:-1].T % G  # column j of block k = point of layer k + 1
        return idx

    def _refine(self) -> None:
        """Re-centre each link's grid on its best lambda (a trust region, see algorithm.md).

        A link whose best lambda sits on an inner edge of its window gets a wider window
        (x 1 / REFINE_SHRINK, at most the whole link); otherwise the window shrinks by
        REFINE_SHRINK only if the best length did not improve since the last refine.
        """
        G = self._G
        best = self._best_lambdas
        bidx = self._best_idx[1:-1]
        at_lo = (bidx == 0) & (self._grid[:, 0] > 0.0)
        at_hi = (bidx == G - 1) & (self._grid[:, -1] < 1.0)
        edge = at_lo | at_hi
        stalled = not (self._best_length < self._refine_ref)
        self._refine_ref = self._best_length
        grow = np.minimum(self._half / REFINE_SHRINK, 0.5)
        self._half = np.where(edge, grow, self._half * REFINE_SHRINK if stalled else self._half)
        lo = np.maximum(best - self._half, 0.0)
        hi = np.minimum(best + self._half, 1.0)
        grid = lo[:, None] + (hi - lo)[:, None] * np.linspace(0.0, 1.0, G)[None, :]
        near = np.abs(grid - best[:, None]).argmin(axis=1)
        rows = np.arange(self._n)
        grid[rows, near] = best  # the best so far stays on the grid, exactly
        self._grid = grid
        self._best_idx = np.concatenate(([0], near, [0])).astype(np.intp)
        self._refines += 1
        self._tau.fill(self._params.tau0)
        if REFINE_BOOST != 1.0:
            G2 = G * G
            e = np.arange(self._n + 1) * G2 + self._best_idx[:-1] * G + self._best_idx[1:]
            self._tau.reshape(-1)[e] *= REFINE_BOOST
        self._update_geometry()

    # ------------------------------------------------------------------ snapshots

    def _make_snapshot(self) -> ColonySnapshot:
        E, lengths, ib, iw, q0, grid, X = self._last
        n = self._n
        idx = self._tour_indices(E)
        tours = X[np.arange(n + 2)[None, :], idx]
        lambdas = grid[np.arange(n)[None, :], idx[:, 1:-1]]
        it = self._iteration
        return ColonySnapshot(
            iteration=it,
            lambdas=frozen(lambdas),
            tours=frozen(tours),
            lengths=frozen(lengths),
            iter_best=ib,
            iter_worst=iw,
            best_length=self._best_exact,
            best_lambdas=frozen(self._best_lambdas),
            best_path=frozen(self._best_path),
            best_iteration=self._best_iteration,
            pheromone=frozen(self._tau),
            grid_values=frozen(grid),
            q0=float(q0),
            history=frozen(self._history[:it]),
            iter_best_history=frozen(self._iter_hist[:it]),
            done=self.done,
            stagnation=float(self._stag_hist[it - 1]),
            restarted=self._restarted,
            stagnation_history=frozen(self._stag_hist[:it]),
            restarts=self._restarts,
        )


def run_colony(
    start: Sequence[float] | np.ndarray,
    target: Sequence[float] | np.ndarray,
    portals: np.ndarray,
    obstacles: Sequence[Any] = (),
    params: ColonyParams | None = None,
) -> dict[str, Any]:
    """Run a colony to the end and return the CLI's ``"aco"`` JSON object.

    Keys: ``variant, grid, length, path, lambdas, history, best_iteration, iterations, seed,
    restarts, stagnation_history, kernel, elapsed_s`` (plain lists and floats).
    ``elapsed_s`` is the colony's own time: set-up of the grids and obstacle distances plus
    all iterations, excluding imports.
    """
    params = params if params is not None else ColonyParams()
    t0 = time.perf_counter()
    colony = Colony(start, target, portals, obstacles, params)
    snap = colony.run()
    return colony_result(colony, snap, time.perf_counter() - t0)


def colony_result(colony: Colony, snap: ColonySnapshot, elapsed: float) -> dict[str, Any]:
    """The CLI's ``"aco"`` JSON object of one colony at ``snap`` (see :func:`run_colony`)."""
    params = colony.params
    return {
        "variant": params.variant,
        "grid": params.grid,
        "length": float(snap.best_length),
        "path": snap.best_path.tolist(),
        "lambdas": snap.best_lambdas.tolist(),
        "history": snap.history.tolist(),
        "best_iteration": int(snap.best_iteration),
        "iterations": int(snap.iteration),
        "seed": params.seed,
        "restarts": int(snap.restarts),
        "stagnation_history": snap.stagnation_history.tolist(),
        "kernel": colony.kernel,
        "elapsed_s": elapsed,
    }
