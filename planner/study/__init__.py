"""The study floor: parameter studies over scenes and seeds (``antlink sweep`` and its preset
``antlink bench``).

``design`` (a study: parameter lists x scenes x seeds, its seeds and keys; pure, no numpy at
import), ``engine`` (a study cut into tasks, run, resumed and stored), ``backends`` (where the
tasks run: this process, a process pool, Dask; and the task itself), ``store`` (the runs in
``DIR/study.sqlite``), ``report`` (the summary and ``DIR/report/``) and ``bench`` (the bench
preset's study and tables).

May import runs and the floors below it; never cli, planner.api or the viewer (its command
lines are ``planner/cli/sweep.py`` and ``planner/cli/bench.py``). No imports here.
"""
