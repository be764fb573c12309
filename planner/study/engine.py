"""The study engine behind ``antlink sweep`` (and its preset ``antlink bench``).

A :class:`~planner.study.design.Study` is cut into *tasks*: a chunk of run indices of one
(scene, parameters) pair, sized from measured run times to take about ``task_seconds`` (1 s)
each, so that scheduling costs little next to the work and the last tasks still spread over
the workers. The tasks run on one of three back ends (``planner/study/backends.py``, with
the task itself): in this process (``workers == 1``), a local process pool, or a Dask cluster
(``scheduler``).

Each run's seed is fixed by the study (``Study.run_seeds``), never by the task or worker, so
every back end and every number of workers gives the same rows. Finished tasks are written to
``DIR/study.sqlite`` at once (``planner/study/store.py``); a re-run skips stored runs, so an
interrupted study (Ctrl-C, a killed process or worker) loses only the tasks in flight.
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections import deque
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from planner.study.backends import backend_factory
from planner.study.design import Study, StudyError, params_key, scene_hash
from planner.study.store import StudyStore

__all__ = ["run_study", "StudyOutcome", "SceneInfo", "load_scenes", "gap_pct", "Interrupted",
           "Progress"]

TASK_SECONDS = 1.0
"""Default target duration of one task (the issue asks for 0.5-2 s)."""
MAX_POOL_RESTARTS = 3
"""A worker that dies (OOM killer, kill -9) breaks the pool; rebuild it this often at most."""


class Interrupted(Exception):
    """Ctrl-C during a study: the finished tasks are stored, the ones in flight are lost."""

    def __init__(self, stored: int, total: int) -> None:
        super().__init__(f"interrupted: {stored} of {total} runs stored")
        self.stored = stored
        self.total = total


@dataclass(frozen=True)
class SceneInfo:
    """A loaded scene of a study and its exact references (computed once, in the parent)."""

    name: str
    hash: str
    data: dict[str, Any]
    links: int
    dijkstra: float
    corridor: float
    global_opt: float
    route: Any = field(repr=False, compare=False)
    free_space: Any = field(default=None, repr=False, compare=False)
    """The scene's free space: the candidates of ``--corridors K`` come from it."""
    corridor_portals: dict[int, list] = field(default_factory=dict, repr=False, compare=False)
    """K -> the K candidate corridors' portals (planner/corridors), made once per K."""

    def corridors_for(self, k: int) -> list:
        """The portals (as lists) of the ``k`` candidate corridors of this scene's route."""
        if k not in self.corridor_portals:
            from planner.search.corridors import candidate_corridors

            cands = candidate_corridors(self.free_space, self.route, k)
            self.corridor_portals[k] = [c.portals.tolist() for c in cands]
        return self.corridor_portals[k]


@dataclass
class StudyOutcome:
    """What :func:`run_study` did."""

    total: int
    skipped: int
    ran: int
    tasks: int
    wall_s: float
    task_s: float
    scenes: list[SceneInfo]
    keys: set[tuple[str, str]]
    store_path: Path
    unreachable: list[str]


# ------------------------------------------------------------------------------- progress
class Progress:
    """A tqdm bar (rate, ETA) on a terminal; plain lines every 10 % / 15 s otherwise."""

    def __init__(self, total: int, initial: int, stream: TextIO, enabled: bool = True) -> None:
        self.total, self.done, self.stream = total, initial, stream
        self._t0 = time.perf_counter()
        self._start = initial
        self._last_line = 0.0
        self._last_pct = -1
        self._bar = None
        self.enabled = enabled
        tty = hasattr(stream, "isatty") and stream.isatty() and not os.environ.get("CI")
        if enabled and tty and _has_rows(stream):
            from tqdm import tqdm

            self._bar = tqdm(total=total, initial=initial, unit="run", file=stream,
                             dynamic_ncols=True, smoothing=0.1)

    def update(self, n: int, label: str) -> None:
        self.done += n
        if self._bar is not None:
            self._bar.set_postfix_str(label, refresh=False)
            self._bar.update(n)
            return
        if not self.enabled:
            return
        now = time.perf_counter()
        pct = int(10 * self.done / self.total) if self.total else 10
        if pct != self._last_pct or now - self._last_line > 15.0 or self.done == self.total:
            self._last_pct, self._last_line = pct, now
            rate = (self.done - self._start) / max(now - self._t0, 1e-9)
            eta = (self.total - self.done) / rate if rate > 0 else float("inf")
            print(f"sweep: {self.done}/{self.total} runs ({100 * self.done / self.total:.0f} %)"
                  f", {rate:.2f} runs/s, eta {_duration(eta)}  {label}", file=self.stream,
                  flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def _has_rows(stream: TextIO) -> bool:
    """False for a pseudo-terminal that reports 0 rows (``script`` without a size), where
    tqdm draws nothing; plain lines are better there."""
    try:
        return os.get_terminal_size(stream.fileno()).lines != 0
    except (OSError, ValueError, AttributeError):
        return True  # size unknown: trust isatty


def _duration(s: float) -> str:
    if not math.isfinite(s):
        return "?"
    s = int(round(s))
    return f"{s // 3600}h{s % 3600 // 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"


# ---------------------------------------------------------------------------------- engine
def load_scenes(names: tuple[str, ...] | list[str]) -> list[SceneInfo]:
    """Load and plan every scene of a study (all shipped scenes for an empty list).

    Raises:
        SceneError: for a scene that does not load (a ValueError, one line).
    """
    from planner.formats.load import list_scenes, load_scene
    from planner.runs.pipeline import prepare

    names = list(names) or [str(p) for p in list_scenes()]
    out, seen = [], set()
    for name in names:
        scene = load_scene(name)
        data = scene.to_dict()
        h = scene_hash(data)
        if h in seen:
            continue  # the same scene twice would only repeat its runs
        seen.add(h)
        prepared = prepare(scene)  # the pipeline of antlink solve and planner.plan
        route = prepared.route
        nan = float("nan")
        out.append(SceneInfo(
            name=scene.name, hash=h, data=data, links=len(route.portals),
            dijkstra=route.dijkstra.length if route.reachable else nan,
            corridor=route.corridor.length if route.reachable and route.corridor else nan,
            global_opt=route.global_opt.length if route.reachable and route.global_opt
            else nan, route=route, free_space=prepared.free_space))
    return out


def gap_pct(length: float, ref: float) -> float:
    """``100 (length / ref - 1)``; 0 for two zero lengths (S == T), NaN without a reference."""
    if not math.isfinite(ref):
        return float("nan")
    if ref == 0.0:
        return 0.0 if length == 0.0 else float("inf")
    return 100.0 * (length / ref - 1.0)


def _grid_points(grid: Any) -> int:
    return 10 if grid == "paper" else int(grid)


def _cost(scene: SceneInfo, params: dict[str, Any]) -> float:
    """Relative cost of one run: ants x iterations x links x grid points (a rough model; the
    engine rescales it by measured times, so only ratios between variants matter)."""
    return float(params["ants"] * params["iterations"] * max(1, scene.links)
                 * _grid_points(params["grid"]))


def run_study(study: Study, out_dir: Path | str, *, workers: int | None = None,
              scheduler: str | None = None, task_seconds: float = TASK_SECONDS,
              progress: bool = True, log: TextIO | None = None,
              scenes: list[SceneInfo] | None = None, serial: bool | None = None) -> StudyOutcome:
    """Run every run of ``study`` not yet stored in ``out_dir``; store each as it finishes.

    Args:
        workers: local processes (default: every core); with ``scheduler``, the
            LocalCluster's workers.
        scheduler: None (local), ``"local"`` (a Dask LocalCluster) or a scheduler address.
        task_seconds: target duration of one task.
        progress: show a progress bar / progress lines on ``log`` (stderr).
        scenes: the study's scenes already loaded (:func:`load_scenes`), to skip loading.
        serial: run in this process (default: when ``workers == 1``); False with one worker
            gives a one-process pool (``benchmarks/sweep_speed.py`` measures the overhead).

    Raises:
        StudyError, SceneError: invalid input (one line).
        Interrupted: on Ctrl-C, after closing the store (finished tasks are kept).
    """
    log = log if log is not None else sys.stderr
    workers = workers if workers is not None else (os.cpu_count() or 1)
    if workers < 1:
        raise StudyError(f"workers={workers}: expected at least 1")
    t0 = time.perf_counter()
    scenes = scenes if scenes is not None else load_scenes(study.scenes)
    seeds = study.run_seeds()
    variants = list(study.variants())
    keys = {(s.hash, params_key(v)) for s in scenes for v in variants}
    store = StudyStore(out_dir)
    try:
        store.set_meta("study", study.to_dict())
        done = store.done_keys()
        unreachable = [s.name for s in scenes if not math.isfinite(s.dijkstra)]
        work: deque[tuple[SceneInfo, dict[str, Any], str, list[tuple[int, int]]]] = deque()
        total = skipped = 0
        for s in scenes:
            if s.name in unreachable:
                continue
            for v in variants:
                pk = params_key(v)
                todo = [(k, seed) for k, seed in enumerate(seeds) if (s.hash, pk, seed) not in done]
                total += len(seeds)
                skipped += len(seeds) - len(todo)
                if todo:
                    work.append((s, v, pk, todo))
        for name in unreachable:
            print(f"sweep: {name}: target unreachable, skipped", file=log)
        if skipped:
            print(f"sweep: resuming: {skipped} of {total} runs already in {store.path}",
                  file=log)
        bar = Progress(total, skipped, log, enabled=progress)
        try:
            serial = workers == 1 if serial is None else serial
            ran, tasks, task_s = _execute(work, store, study, workers, scheduler, task_seconds,
                                          bar, log, serial)
        finally:
            bar.close()
        return StudyOutcome(total=total, skipped=skipped, ran=ran, tasks=tasks,
                            wall_s=time.perf_counter() - t0, task_s=task_s, scenes=scenes,
                            keys=keys, store_path=store.path, unreachable=unreachable)
    finally:
        store.close()


def _execute(work: deque, store: StudyStore, study: Study, workers: int,
             scheduler: str | None, task_seconds: float, bar: Progress,
             log: TextIO, serial: bool) -> tuple[int, int, float]:
    """Feed tasks to a back end until ``work`` is empty; returns (runs, tasks, task time)."""
    if not work:
        return 0, 0, 0.0
    remaining = sum(len(w[3]) for w in work)
    make = backend_factory(scheduler, workers, serial, log)
    backend = make()
    per_unit: list[float] = []  # measured seconds per cost unit (all finished runs)
    in_flight: dict[Any, tuple] = {}
    ran = tasks = restarts = 0
    task_s = 0.0
    try:
        while work or in_flight:
            try:
                while work and len(in_flight) < 2 * backend.workers:
                    s, v, pk, todo = work.popleft()
                    if per_unit:  # enough runs to fill task_seconds, but spread the tail
                        est = sorted(per_unit)[len(per_unit) // 2] * _cost(s, v)
                        size = max(1, int(task_seconds / max(est, 1e-9)))
                        size = min(size, max(1, math.ceil(remaining / (2 * backend.workers))))
                    else:
                        size = 1  # first wave: measure before sizing
                    chunk, rest = todo[:size], todo[size:]
                    if rest:
                        work.appendleft((s, v, pk, rest))
                    task = {"scene": s.data, "hash": s.hash, "start": list(s.route.start),
                            "target": list(s.route.target),
                            "portals": s.route.portals.tolist(), "params": v, "runs": chunk}
                    if v.get("corridors", 1) > 1:  # --corridors K: the K candidates' portals
                        task["corridors"] = s.corridors_for(int(v["corridors"]))
                    try:
                        fut = backend.submit(task)
                    except BrokenProcessPool:  # the pool broke since the last wait
                        work.appendleft((s, v, pk, chunk))
                        raise
                    in_flight[fut] = (s, v, pk, chunk)
                broken = False
                for fut in backend.wait(list(in_flight)):
                    s, v, pk, chunk = in_flight.pop(fut)
                    try:
                        res = fut.result()
                    except BrokenProcessPool:  # lost; store the others that did finish
                        in_flight[fut] = (s, v, pk, chunk)
                        broken = True
                        continue
                    rows = [_row(s, v, pk, r) for r in res["results"]]
                    store.add_runs(rows)
                    for r in res["results"]:
                        per_unit.append(r["elapsed_s"] / _cost(s, v))
                    del per_unit[:-200]  # recent runs only: the machine's load changes
                    ran += len(rows)
                    remaining -= len(rows)
                    tasks += 1
                    task_s += res["wall_s"]
                    bar.update(len(rows), f"{s.name} {_label(v, study)}")
                if broken:
                    raise BrokenProcessPool("a worker died")
            except BrokenProcessPool:  # a worker died: the tasks in flight are lost
                if restarts >= MAX_POOL_RESTARTS:
                    raise
                restarts += 1
                lost = list(in_flight.values())
                print(f"sweep: a worker died; restarting the pool, re-queueing "
                      f"{len(lost)} task(s) in flight", file=log)
                in_flight.clear()
                backend.close(abort=True)
                work.extendleft(lost)
                backend = make()
    except KeyboardInterrupt:
        backend.close(abort=True)
        raise Interrupted(store.count(), bar.total) from None
    except BaseException:
        backend.close(abort=True)
        raise
    backend.close()
    return ran, tasks, task_s


def _label(v: dict[str, Any], study: Study) -> str:
    return " ".join(f"{n}={v[n]}" for n in study.swept)[:60]


def _row(s: SceneInfo, v: dict[str, Any], pk: str, r: dict[str, Any]) -> dict[str, Any]:
    from planner.runs.pipeline import grid_yardstick

    # the yardstick of this grid (kept by the route); the colony never sees it
    g = grid_yardstick(s.route, v["grid"]).length
    return {"scene": s.name, "scene_hash": s.hash, "params": pk, **v, **r,
            "dijkstra": s.dijkstra, "grid_optimum": g, "corridor": s.corridor,
            "global_optimum": s.global_opt, "gap_grid_pct": gap_pct(r["length"], g),
            "gap_corridor_pct": gap_pct(r["length"], s.corridor),
            "gap_global_pct": gap_pct(r["length"], s.global_opt), "finished_at": time.time()}
