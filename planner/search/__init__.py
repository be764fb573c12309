"""The search floor: a query's route through the free space and its exact yardsticks.

* ``dijkstra``: Dijkstra over the midpoint graph; ``route``: ``Route``/``plan_route`` (S and T
  attached, the Dijkstra route, its corridor and global optima and grid optima, each computed
  when first read and kept);
* ``optimum``: the ``Optimum`` value; ``funnel``: the corridor optimum (the funnel algorithm);
  ``visibility``: the global optimum over the visibility graph;
* ``grid_optimum``: the best path a lambda grid holds, and the gap decomposition;
* ``corridors``: the candidate corridors (Yen's K shortest link sequences on a finer MAKLINK
  graph, the Dijkstra corridor first).

May import: ``planner.geometry``, ``planner.scene`` and ``planner.freespace``; never the colony
floor or anything above it (runs, study, cli, viewer).
"""
