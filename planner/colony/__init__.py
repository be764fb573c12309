"""The ant colony: the paper's refinement of a route over its link lines (method.md section 3).

What the wing holds, bottom to top (each module imports only those above it in this list):

* ``params``: the colony parameters, declared once (CLI flags, viewer sliders, study columns).
* ``constants``: the implementation constants (read as ``constants.X``).
* ``graph``: the layered graph (lambda grids, layer points, distances, heuristic), pure functions.
* ``local_search``: segment shift and descent as pure functions of plain arrays.
* ``construct``: the ants' walks (buffers, draws, the sampling table).
* ``pheromone``: the pheromone state and its update (formulas 6-7, 14-15, MMAS limits).
* ``stagnation``: the stagnation measure and the restart rule.
* ``refine``: the refine windows (``--refine``).
* ``snapshot``: ``ColonySnapshot``, the best so far and the histories.
* ``state``: the run state of one colony, grouped by phase, and how a (re)start makes it.
* ``kernel``: the choice of kernel and the bridge to the compiled loop (``_kernel.c``, named
  layouts checked against the C side at import).
* ``colony``: ``Colony`` (step / run / set_params; one iteration as ACOTSP's named phases),
  ``run_colony``.
* ``corridor_search``: K corridors (from planner.search.corridors), one colony each, under one
  budget (successive halving).

It may import the floors below it: ``planner.geometry``, ``planner.scene`` (errors),
``planner.search`` (corridor_search: the candidate corridors); never ``planner.runs`` or above, nor
``viewer``. This file imports nothing (``antlink --help`` must not load numpy).
"""
