"""The scene wing: the static world of a planning problem, as a validated immutable value.

Bottom to top: ``errors`` (SceneError, the input limits, the messages' number formatting; a
leaf importing nothing, so the command line can catch SceneError before numpy), ``checks``
(plain-value checks: numbers, text, bounds, radius, a start/target point), ``obstacles``
(obstacle vertex lists into checked polygons), ``inflate`` (obstacles grown by the robot
radius; the start/target clearance check), ``model`` (the Scene), ``validate`` (a decoded
dict into a Scene), ``cspace`` (the configuration scene), ``edit`` (the viewer's edits) and
``random`` (random scenes for tests and benchmarks).

May import ``planner.geometry`` and ``planner.jsonfile`` (the leaves) only: never
``planner.formats`` (files are read there, above this wing), the free space, the planners or
the viewer. This file stays empty of imports.
"""
