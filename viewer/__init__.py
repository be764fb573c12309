"""antlink's viser viewer (``antlink serve``), on top of ``planner.runs`` (docs/viewer.md).

Three wings, each importing only the ones below it and ``planner`` (handlers name the
``Session`` in their signatures under ``TYPE_CHECKING`` only):

* the top level: ``app`` (the server), ``session`` (a tab's composition root), ``state`` (its
  view state), ``worker`` (its one thread), ``requests`` and ``dispatch`` (what callbacks
  record, one table of handlers), ``handlers`` and ``teaching``, ``render``, ``panels``,
  ``stats``, ``pacing``, ``downloads``;
* ``viewer.edit``: editing the world from the browser;
* ``viewer.draw``: the scene nodes, each view owning its own (planner, viser and trimesh only).
"""
