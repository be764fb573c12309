"""The SQLite file of a study: one row per finished run, written as runs complete.

``DIR/study.sqlite`` holds the table ``runs`` (one row per run; one column per colony
parameter, generated from ``planner/colony/params.py``, plus the scene, its content hash, the seed,
lengths, the reference optima, gaps, best iteration, elapsed time and the best-so-far
history as JSON) and ``meta`` (the last study run in DIR, as JSON). A run is identified by
(scene hash, parameters, seed): the primary key, so no run can be stored twice, and a
re-run of the same command skips every run already there. Each finished task is one
transaction (WAL journal), so a killed process loses only the tasks in flight.

Open it with any SQLite client: ``sqlite3 DIR/study.sqlite 'select alpha, beta,
avg(gap_grid_pct) from runs group by 1, 2'``.
"""

from __future__ import annotations

import json
import sqlite3
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from planner.colony.params import COLONY_PARAMS

__all__ = ["StudyStore", "RESULT_COLUMNS", "TIMING_COLUMNS", "DB_NAME"]

DB_NAME = "study.sqlite"
PARAM_COLUMNS: tuple[str, ...] = tuple(p.name for p in COLONY_PARAMS)
RESULT_COLUMNS: tuple[str, ...] = (
    "length", "best_iteration", "restarts", "dijkstra", "grid_optimum",
    "corridor", "global_optimum", "gap_grid_pct", "gap_corridor_pct", "gap_global_pct",
    "history",
)
TIMING_COLUMNS: tuple[str, ...] = ("elapsed_s", "cpu_s", "finished_at")
"""Columns that differ between two executions of the same run (everything else is equal)."""
KEY_COLUMNS = ("scene_hash", "params", "seed")
ALL_COLUMNS: tuple[str, ...] = ("scene", "scene_hash", "params", "run_index", *PARAM_COLUMNS,
                                *RESULT_COLUMNS, *TIMING_COLUMNS)
_QUOTED = ", ".join(f'"{c}"' for c in ALL_COLUMNS)


def _sql_type(name: str) -> str:
    kind = next((p.kind for p in COLONY_PARAMS if p.name == name), None)
    if kind in ("int", "bool"):
        return "INTEGER"
    if kind == "float":
        return "REAL"
    if kind is not None:  # choice, and grid (an int or "paper")
        return "TEXT" if kind == "choice" else ""
    if name in ("scene", "scene_hash", "params", "history"):
        return "TEXT"
    if name in ("run_index", "best_iteration", "iterations", "restarts"):
        return "INTEGER"
    return "REAL"


class StudyStore:
    """The runs of the studies in one directory (a thin layer over ``sqlite3``)."""

    def __init__(self, directory: Path | str) -> None:
        self.path = Path(directory) / DB_NAME
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._db = sqlite3.connect(self.path, timeout=30.0)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=NORMAL")  # WAL: a crash keeps committed tasks
        cols = ", ".join(f'"{c}" {_sql_type(c)}'.rstrip() for c in ALL_COLUMNS)
        self._db.execute(f"CREATE TABLE IF NOT EXISTS runs ({cols}, "
                         f"PRIMARY KEY ({', '.join(KEY_COLUMNS)}))")
        self._db.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)")
        self._db.commit()

    def close(self) -> None:
        """Close the connection (pending writes were committed task by task)."""
        self._db.close()

    def __enter__(self) -> StudyStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def set_meta(self, key: str, value: Any) -> None:
        """Store ``value`` (JSON) under ``key``."""
        self._db.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)", (key, json.dumps(value)))
        self._db.commit()

    def get_meta(self, key: str) -> Any:
        """The JSON value stored under ``key``, or None."""
        row = self._db.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        return None if row is None else json.loads(row[0])

    def done_keys(self) -> set[tuple[str, str, int]]:
        """(scene hash, parameters key, seed) of every stored run."""
        return set(self._db.execute("SELECT scene_hash, params, seed FROM runs"))

    def add_runs(self, rows: Iterable[dict[str, Any]]) -> int:
        """Insert finished runs in one transaction; returns how many were inserted.

        A run already stored (same key) raises ``sqlite3.IntegrityError``: the engine never
        schedules a stored run, so a duplicate is a bug, not something to paper over.
        """
        rows = list(rows)
        marks = ", ".join("?" for _ in ALL_COLUMNS)
        with self._db:
            self._db.executemany(f"INSERT INTO runs ({_QUOTED}) VALUES ({marks})",
                                 [tuple(_cell(r[c]) for c in ALL_COLUMNS) for r in rows])
        return len(rows)

    def rows(self, keys: set[tuple[str, str]] | None = None) -> list[dict[str, Any]]:
        """Stored runs as dicts (``history`` decoded), ordered by scene, parameters, run.

        Args:
            keys: only runs whose (scene hash, parameters key) is in this set.
        """
        cur = self._db.execute(
            f"SELECT {_QUOTED} FROM runs "
            "ORDER BY scene, params, run_index")
        out = []
        for values in cur:
            r = dict(zip(ALL_COLUMNS, values))
            if keys is not None and (r["scene_hash"], r["params"]) not in keys:
                continue
            r["history"] = json.loads(r["history"])
            r["refine"] = bool(r["refine"])
            out.append(r)
        return out

    def count(self) -> int:
        """Number of stored runs."""
        return int(self._db.execute("SELECT count(*) FROM runs").fetchone()[0])


def _cell(value: Any) -> Any:
    if isinstance(value, (list, dict)):
        return json.dumps(value)
    if isinstance(value, float) and value != value:  # NaN: SQLite would store NULL anyway
        return None
    return value
