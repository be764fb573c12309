"""The free-space floor: a scene's MAKLINK model, its link lines, convex cells and link graph.

* ``frame``: the scene in its normalised local frame (narrow gaps closed), cached per scene;
* ``build``: ``FreeSpace`` and ``build_free_space`` (the file's links or automatic ones, the
  cells, the link adjacency, back in world coordinates);
* ``links``: the automatic link lines (candidates, clearance tests, the greedy set without
  crossings); ``prune``: the 180-degree rule that prunes them; ``rings``: the obstacles' rings
  as arrays and the order key both use;
* ``cells``: the convex cells the links cut; ``linkmemo``: a build's answers, reused after an
  edit; ``graph``: the midpoint graph with S and T, and ``link_name`` (``V1``, ``V2``, ...).

May import: ``planner.geometry`` and ``planner.scene`` (with numpy, shapely, scipy); never the
search floor or anything above it (colony, runs, study, cli, viewer).
"""
