"""Study engine speed: a 200-run study on 1, 2 and 4 workers, and the per-task overhead.

    python benchmarks/sweep_speed.py [--workers 1 2 4] [--repeats 3] [--sessions]

The study: paper and forest, improved colony, alpha in {0.5, 0.9, 1.2, 1.6, 2.0}, m 20,
Nc 500 (Table I; ``--iterations``), 20 seeds = 2 x 5 x 20 = 200 runs, each into a fresh
directory (no resume). For each
worker count it reports wall time, the speed-up over one process (``workers == 1`` runs in
this process, no pool), and CPU time (this process plus its reaped children, from
``os.times``). The rows must be identical for every worker count; the script checks that.

Per-task overhead: the same study on a *one-process pool*: its worker is never idle (two
tasks in flight), so ``wall - sum(task time inside the worker)`` is what the engine adds
around the work: pool start, pickling, result transfer, SQLite writes. Reported per task
and as a fraction of the mean task time.

The machine is shared (other sessions' load shows in ``uptime``, printed before and after);
a loaded machine gives the pool less than its cores, so the speed-ups are lower bounds. With
Linux autogroup on, all processes of one session share one CPU slice, so a pool's workers
cannot get more than the single process did; ``--sessions`` puts each pool worker in a session
of its own (``os.setsid``, this script only), so each competes for the CPU like one process,
as it would on a machine the study had to itself.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from planner.study.design import Study  # noqa: E402
from planner.study.engine import load_scenes, run_study  # noqa: E402
from planner.study.store import TIMING_COLUMNS, StudyStore  # noqa: E402


def _load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f} {five:.2f} {fifteen:.2f} ({os.cpu_count()} cores)"


def _autogroup() -> str:
    """Linux autogroup gives each session one share of the CPU, however many processes it runs:
    on a loaded machine that, not the engine, bounds the speed-up."""
    try:
        on = Path("/proc/sys/kernel/sched_autogroup_enabled").read_text().strip() == "1"
    except OSError:
        return "autogroup unknown"
    return "kernel autogroup on (one CPU share per session)" if on else "autogroup off"


def _cpu() -> float:
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def _rows(directory: Path) -> list[dict]:
    with StudyStore(directory) as store:
        return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in store.rows()]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2, 4])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--iterations", type=int, default=500)  # Table I's budget
    ap.add_argument("--repeats", type=int, default=1, help="rounds (median wall reported)")
    ap.add_argument("--sessions", action="store_true",
                    help="each pool worker in its own session (see the docstring)")
    args = ap.parse_args()
    if args.sessions:
        import planner.study.backends as backends

        plain = backends.ignore_sigint

        def own_session() -> None:
            plain()
            os.setsid()

        backends.ignore_sigint = own_session  # the pool's initializer, looked up at start
    study = Study(scenes=("paper", "forest"),
                  params={"alpha": [0.5, 0.9, 1.2, 1.6, 2.0], "ants": [20],
                          "iterations": [args.iterations]}, seeds=args.seeds)
    runs = 2 * study.n_variants * study.seeds
    scenes = load_scenes(study.scenes)
    print(f"# sweep_speed: {runs} runs (paper + forest, improved, 5 alphas, m 20, "
          f"Nc {args.iterations}, {args.seeds} seeds); python {platform.python_version()}")
    print(f"# before: {_load()}; {_autogroup()}"
          + ("; pool workers in their own sessions" if args.sessions else ""))
    results: dict[int, list[tuple[float, float, int]]] = {w: [] for w in args.workers}
    reference = None
    with tempfile.TemporaryDirectory() as tmp:
        # rounds interleave the worker counts, so a change in the others' load hits them all
        for k in range(args.repeats):
            for w in args.workers:
                out = Path(tmp) / f"r{k}-w{w}"
                c0, t0 = _cpu(), time.perf_counter()
                o = run_study(study, out, workers=w, progress=False, scenes=scenes)
                wall, cpu = time.perf_counter() - t0, _cpu() - c0
                rows = _rows(out)
                reference = rows if reference is None else reference
                assert rows == reference, f"workers={w}: rows differ from the first run"
                results[w].append((wall, cpu, o.tasks))
                print(f"round {k + 1} workers {w}: wall {wall:6.1f} s  cpu {cpu:6.1f} s  "
                      f"cores used {cpu / wall:4.2f}  tasks {o.tasks:3d}  "
                      f"{runs / wall:5.2f} runs/s  ({_load()})")
        med = {w: statistics.median(r[0] for r in rs) for w, rs in results.items()}
        base = med[min(med)]
        print("speed-up over one process (median wall): " + "  ".join(
            f"{w} workers {base / m:.2f}x" for w, m in med.items()))
        out = Path(tmp) / "pool1"
        t0 = time.perf_counter()
        o = run_study(study, out, workers=1, serial=False, progress=False, scenes=scenes)
        wall = time.perf_counter() - t0
        over = wall - o.task_s
        mean = o.task_s / o.tasks
        print(f"one-process pool: wall {wall:.2f} s, {o.tasks} tasks, mean task {mean:.3f} s, "
              f"overhead {over:.3f} s = {1000 * over / o.tasks:.1f} ms per task = "
              f"{100 * over / o.task_s:.2f} % of task time")
    print(f"# after: {_load()}")
    print("# the machine is shared: speed-ups are lower bounds of what idle cores give")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
