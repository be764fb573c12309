"""Where a study's tasks run: in this process, on a local process pool, or on a Dask cluster;
and the task itself (:func:`run_task`, what every back end runs on a worker).

A task is plain data in and out (a chunk of seeds of one scene and parameter set; the results
as dicts), so that each back end gives the same rows. Every back end has ``workers`` (how many
tasks run at once), ``submit(task) -> future``, ``wait(futures) -> the finished ones`` and
``close(abort=False)``; :func:`backend_factory` picks one for the engine
(``planner/study/engine.py``), which rebuilds a broken pool through it.

* :class:`Serial` (``workers == 1``): in this process (no pickling; the reference for the
  others);
* :class:`Pool`: a local process pool (``concurrent.futures``, all cores by default);
* :class:`Dask`: a Dask distributed cluster (``"local"`` starts a ``LocalCluster``, any other
  value is the address of a running scheduler); ``dask`` is imported only then.
"""

from __future__ import annotations

import functools
import signal
import time
from collections.abc import Callable
from typing import Any, Protocol, TextIO

from planner.study.design import StudyError

__all__ = ["Backend", "Serial", "Pool", "Dask", "backend_factory", "run_task", "ignore_sigint",
           "CONNECT_TIMEOUT_S"]

CONNECT_TIMEOUT_S = 10
"""How long ``--scheduler ADDRESS`` waits for the scheduler before giving up."""


class Backend(Protocol):
    """What the engine needs of a back end."""

    workers: int

    def submit(self, task: dict[str, Any]) -> Any: ...

    def wait(self, futures: list[Any]) -> list[Any]: ...

    def close(self, abort: bool = False) -> None: ...


def backend_factory(scheduler: str | None, workers: int, serial: bool,
                    log: TextIO) -> Callable[[], Backend]:
    """What makes the back end of a study (called again to replace a broken pool): Dask with
    a ``scheduler``, else this process when ``serial``, else a pool of ``workers``."""
    if scheduler is not None:
        return functools.partial(Dask, scheduler, workers, log)
    if serial:
        return Serial
    return functools.partial(Pool, workers)


# ------------------------------------------------------------------------------- the worker
_SCENES: dict[str, Any] = {}  # per process: scene hash -> (obstacles, portals), built once


def _scene_for(task: dict[str, Any]) -> tuple[Any, Any]:
    h = task["hash"]
    if h not in _SCENES:
        import numpy as np

        from planner.runs.pipeline import colony_obstacles
        from planner.scene.validate import scene_from_dict

        # The parent planned the route; the worker needs only the obstacles and the portals.
        scene = scene_from_dict(task["scene"], source=task["scene"].get("name", "scene"))
        # a robot radius: the colony sees grown obstacles (the pipeline's configuration step)
        _SCENES[h] = (colony_obstacles(scene),
                      np.asarray(task["portals"], dtype=float).reshape(-1, 2, 2))
    return _SCENES[h]


def run_task(task: dict[str, Any]) -> dict[str, Any]:
    """Run one task (a chunk of seeds of one scene and parameter set); plain data out.

    ``task``: ``scene`` (the scene as a dict), ``hash``, ``start``, ``target``, ``portals``
    (the route's links, from the parent), ``params`` (colony parameters without the seed),
    ``runs`` (``[run_index, seed]`` pairs). Returns ``results`` (one dict per run),
    ``wall_s`` and ``cpu_s`` of the whole task inside the worker.
    """
    from planner.colony.params import ColonyParams
    from planner.runs.pipeline import run_colonies

    t0, c0 = time.perf_counter(), time.process_time()
    obstacles, portals = _scene_for(task)
    # --corridors K: the K candidates' portals (from the parent); else the route's alone,
    # on which the search is the paper's single colony bit for bit
    corridors = task.get("corridors") or [portals]
    out = []
    for index, seed in task["runs"]:
        params = ColonyParams.from_dict({**task["params"], "seed": seed})
        c1 = time.process_time()
        r, _ = run_colonies(task["start"], task["target"], corridors, obstacles, params)
        out.append({"run_index": index, "seed": seed, "length": r["length"],
                    "best_iteration": r["best_iteration"], "iterations": r["iterations"],
                    "restarts": r["restarts"], "history": r["history"],
                    "elapsed_s": r["elapsed_s"], "cpu_s": time.process_time() - c1})
    return {"results": out, "wall_s": time.perf_counter() - t0,
            "cpu_s": time.process_time() - c0}


def ignore_sigint() -> None:
    """A pool worker's initializer: Ctrl-C is the parent's to handle."""
    # Ctrl-C goes to the whole process group: the parent alone decides what to do with it.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


# ------------------------------------------------------------------------------ back ends
class Serial:
    """Runs each task at submit time, in this process."""

    workers = 1

    def submit(self, task: dict[str, Any]) -> Any:
        from concurrent.futures import Future

        fut: Future = Future()
        fut.set_result(run_task(task))
        return fut

    def wait(self, futures: list[Any]) -> list[Any]:
        return list(futures)

    def close(self, abort: bool = False) -> None:
        pass


class Pool:
    """A local process pool; a worker's death breaks it (``BrokenProcessPool``)."""

    def __init__(self, workers: int) -> None:
        from concurrent.futures import ProcessPoolExecutor

        self.workers = workers
        self.executor = ProcessPoolExecutor(max_workers=workers, initializer=ignore_sigint)

    def submit(self, task: dict[str, Any]) -> Any:
        return self.executor.submit(run_task, task)

    def wait(self, futures: list[Any]) -> list[Any]:
        from concurrent.futures import FIRST_COMPLETED, wait

        return list(wait(futures, return_when=FIRST_COMPLETED).done)

    def close(self, abort: bool = False) -> None:
        if abort:
            for proc in list(getattr(self.executor, "_processes", {}).values()):
                proc.terminate()  # in-flight work is lost anyway; do not wait for it
        # Always join the executor's manager thread (it ends at once once the workers are
        # gone): left running, it wrote to a closed wake-up pipe at interpreter exit, and a
        # Ctrl-C of a study ended with an OSError traceback.
        self.executor.shutdown(wait=True, cancel_futures=True)


class Dask:
    """A Dask distributed cluster: ``"local"`` starts a LocalCluster, else an address."""

    def __init__(self, scheduler: str, workers: int, log: TextIO) -> None:
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise StudyError("--scheduler needs Dask: pip install 'antlink[dask]'") from None
        self._cluster = None
        if scheduler == "local":
            self._cluster = LocalCluster(n_workers=workers, threads_per_worker=1,
                                         processes=True, host="127.0.0.1",
                                         dashboard_address="127.0.0.1:8787")
            self._client = Client(self._cluster)
        else:
            try:
                self._client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
            except (OSError, ValueError, TypeError) as exc:
                raise StudyError(f"--scheduler {scheduler}: cannot connect "
                                 f"({' '.join(str(exc).split())[:200]})") from None
        info = self._client.scheduler_info()
        self.workers = max(1, sum(w.get("nthreads", 1) for w in info["workers"].values()))
        assert self._client.scheduler is not None  # None only before the client connects
        print(f"sweep: Dask scheduler {self._client.scheduler.address}, {self.workers} "
              f"worker threads, dashboard {self._client.dashboard_link}", file=log)

    def submit(self, task: dict[str, Any]) -> Any:
        return self._client.submit(run_task, task, pure=False)

    def wait(self, futures: list[Any]) -> list[Any]:
        from dask.distributed import wait

        return list(wait(futures, return_when="FIRST_COMPLETED").done)

    def close(self, abort: bool = False) -> None:
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()
