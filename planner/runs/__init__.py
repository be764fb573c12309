"""The runs floor: a problem planned from end to end, for every front end.

``pipeline`` (the one pipeline: scene -> configuration scene -> free space -> route ->
yardsticks -> colonies; what ``antlink solve``, the sweep, the viewer's problems and
:func:`planner.plan` call), ``problem`` (scenes and their free spaces built once per process and
shared), ``run`` (one run stepped: Dijkstra, colony iterations; the viewer's), ``history``
(its colony's recorded iterations), ``race`` (two parameter sets side by side), ``result``
(a run as the ``antlink solve --json`` object), ``lessons`` (the paper's figures as presets)
and ``paths`` (a path as CSV, GeoJSON or nav_msgs/Path).

May import the floors below it: colony, search, freespace, formats, scene and the leaves
(geometry, jsonfile, atomic); never study, cli, the library face (planner.api) or the viewer.
No imports here (``antlink --help`` imports no numpy).
"""
