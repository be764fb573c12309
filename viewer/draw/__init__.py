"""The viewer's drawing: every scene node of a session, made once per scene and updated in place.

``drawing`` (the ``Drawing`` a session owns: field, free space, route, Dijkstra, S/T) and the
views it owns, each keeping its own nodes under ``/antlink`` (``obstacles``, ``labels``,
``colony`` one per race lane, ``corridors``); ``layers`` (a leaf: layer and node names,
``Visibility``), ``nodes`` (``NodeGroup``), ``primitives`` (pure array helpers), ``colors``,
``camera`` (presets).

May import: ``planner`` (the run's values it draws), ``viser``'s handles only through the scene
API it is given, numpy, shapely and trimesh (lazily: trimesh is first needed by a drawing).
Never the viewer's session, handlers, panels or edit wing: they call into this package.
"""
