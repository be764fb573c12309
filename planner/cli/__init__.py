"""The ``antlink`` command line, the top floor: ``main`` (the parser assembled, the dispatch),
one module per command (``solve``, ``bench``, ``sweep``, ``serve``, ``scenes`` for ``convert``
and ``scenes``) and ``common`` (exit codes, one-line errors, ``cannot_write``, the map flags; a
leaf of this package).

May import every planner floor below it (runs, study and down) and, for ``serve`` only and
inside the command, the viewer (``viewer.app``, ``viewer.edit.map_files``). Nothing imports it
but the console script, ``python -m planner.cli`` (``__main__``) and tests. No imports here: a
command module imports numpy only when its command runs (``antlink --help``).
"""
