"""Colony speed: iterations/s and ant-steps/s, vectorised colony vs the per-ant loop baseline.

    python benchmarks/aco_speed.py [--repeats 7] [--baseline-iterations 20] [--out FILE]
    python benchmarks/aco_speed.py --compare OLD_ACO.py [--repeats 15]
    python benchmarks/aco_speed.py --headline [--cli-runs 10]

``--compare`` times only the paper run (m 40, Nc 500, both grids), alternating run by run
between ``planner/colony/colony.py`` and another version of that file (e.g. ``git show
REV:planner/colony/colony.py > /tmp/old_aco.py``), so both see the same load; it reports process and
wall time of each. A version from before the colony's split (618b304 and older: one
self-contained file) calls the compiled loop with its old positional arguments, so compare
it with ``ANTLINK_KERNEL=numpy`` (the reference), or time both trees' ``--headline`` instead.

Routes: the paper route (scenes/paper.json, 6 link lines) at m = 10, 40, 200, and synthetic
zig-zag corridors crossing 5, 20 and 50 link lines at m = 40. An ant-step is one ant choosing
one point on one link line. Each configuration is timed ``--repeats`` times (the machine is
shared, so both the best and the median are reported); the baseline runs fewer iterations and
its rates are per iteration, so they compare directly. Colony time = ``Colony(...)`` set-up
plus all iterations (what ``run_colony`` reports as ``elapsed_s``).

Also reports the headline figure: the paper run (m 40, Nc 500, Table I) in ms of colony time,
both wall time (``elapsed_s``, perf_counter) and CPU time of this process (``time.process_time``
around the same call, which other sessions' load on the shared machine distorts less), and the
issue's second figure: the CPU time (user + system) of a whole ``antlink solve paper`` process,
median and best of ``--cli-runs`` runs (``--headline`` prints only these figures).
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from aco_loop_baseline import run_loop_colony  # noqa: E402

from planner.colony.colony import Colony, run_colony  # noqa: E402
from planner.colony.kernel import default_kernel
from planner.colony.params import ColonyParams  # noqa: E402

PAPER_DYNAMICS = {"restart": "off", "mmas": "off", "local_search": "off"}
"""The improved variant without our additions: what the per-ant loop baseline implements."""


def paper_route():
    """S, T, portals, obstacles of the paper scene's Dijkstra route (the lead's API)."""
    from planner.formats.load import load_scene
    from planner.freespace.build import build_free_space
    from planner.search.route import plan_route

    scene = load_scene("paper")
    route = plan_route(build_free_space(scene), scene.start, scene.target)
    return (np.asarray(scene.start, float), np.asarray(scene.target, float),
            np.asarray(route.portals, float), list(scene.obstacles))


def zigzag_route(n: int):
    """A synthetic corridor crossing ``n`` vertical link lines (no obstacles)."""
    portals = np.array([[(10.0 * (k + 1), 0.0 if k % 2 else 10.0),
                         (10.0 * (k + 1), 20.0 if k % 2 else 30.0)] for k in range(n)])
    return np.array([0.0, 10.0]), np.array([10.0 * (n + 1), 15.0]), portals, []


def compare(old_path: Path, repeats: int) -> list[str]:
    """Interleaved paper runs: ``planner/colony/colony.py`` against the module in ``old_path``."""
    import importlib.util

    import planner.colony.colony as new

    spec = importlib.util.spec_from_file_location("aco_compare_old", old_path)
    old = importlib.util.module_from_spec(spec)
    sys.modules["aco_compare_old"] = old  # dataclasses look the module up
    spec.loader.exec_module(old)
    s, t, portals, obstacles = paper_route()
    lines = [f"load average at start {os.getloadavg()[0]:.2f}", "",
             "| grid | version | process median / best (ms) | wall median / best (ms) |",
             "|---|---|---|---|"]
    for grid in (11, "paper"):
        times: dict[str, tuple[list[float], list[float]]] = {"old": ([], []), "new": ([], [])}
        for k in range(repeats):
            for label, mod in (("old", old), ("new", new)):
                p = ColonyParams(grid=grid, seed=k)
                c0, w0 = time.process_time(), time.perf_counter()
                mod.Colony(s, t, portals, obstacles, p).run()
                times[label][0].append(time.process_time() - c0)
                times[label][1].append(time.perf_counter() - w0)
        for label, (cpu, wall) in times.items():
            lines.append(f"| {grid} | {label} | {1000 * statistics.median(cpu):.1f} / "
                         f"{1000 * min(cpu):.1f} | {1000 * statistics.median(wall):.1f} / "
                         f"{1000 * min(wall):.1f} |")
    lines.append(f"load average at end {os.getloadavg()[0]:.2f}; {repeats} seeds each")
    return lines


def cli_cpu_times(runs: int) -> list[float]:
    """CPU time (user + system, s) of ``runs`` whole ``antlink solve paper`` processes.

    The interpreter's own start-up is included (what a user waits for). Python only reads
    the planner's compiled bytecode if it was written once (``PYTHONDONTWRITEBYTECODE`` set
    in this project's sessions prevents that): the first run writes it here, and is not
    counted, so the figures are those of an installed package."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    cmd = [sys.executable, "-m", "planner.cli", "solve", "paper"]
    root = Path(__file__).resolve().parents[1]
    out = []
    for k in range(runs + 1):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        subprocess.run(cmd, cwd=root, env=env, check=True, stdout=subprocess.DEVNULL)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        if k:
            out.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return out


def headline(repeats: int, cli_runs: int) -> list[str]:
    """The issue's two figures: the paper run's colony CPU time and the whole CLI process."""
    s, t, portals, obstacles = paper_route()
    lines = [f"load average at start {os.getloadavg()[0]:.2f}; default kernel: "
             f"{default_kernel()}"]
    kernels = [default_kernel()] + (["numpy"] if default_kernel() != "numpy" else [])
    for kernel, grid, label, extra in (
            *((k, 11, "default", {}) for k in kernels), (kernels[0], "paper", "default", {}),
            (kernels[0], 11, "paper's dynamics", PAPER_DYNAMICS),
            (kernels[0], "paper", "paper's dynamics", PAPER_DYNAMICS)):
        p = ColonyParams(grid=grid, iterations=500, **extra)
        runs, cpu = [], []
        for k in range(max(repeats, 10)):
            c0, w0 = time.process_time(), time.perf_counter()
            Colony(s, t, portals, obstacles, p.replace(seed=k), kernel=kernel).run()
            runs.append(time.perf_counter() - w0)
            cpu.append(time.process_time() - c0)
        lines.append(
            f"paper run ({label}, {kernel} kernel, m 40, Nc 500, grid {grid}), {len(runs)} "
            f"seeds: wall best "
            f"{1000 * min(runs):.1f} ms, median {1000 * statistics.median(runs):.1f} ms; "
            f"process time best {1000 * min(cpu):.1f} ms, median "
            f"{1000 * statistics.median(cpu):.1f} ms"
        )
    if cli_runs:
        cli = cli_cpu_times(cli_runs)
        lines.append(f"antlink solve paper, whole process, {len(cli)} runs: CPU (user + system) "
                     f"best {min(cli):.3f} s, median {statistics.median(cli):.3f} s")
    lines.append(f"load average at end {os.getloadavg()[0]:.2f}")
    return lines


def scenes_table(repeats: int) -> list[str]:
    """Every shipped scene, default colony: colony CPU time per kernel (median / best)."""
    from planner.formats.load import list_scenes
    from planner.runs.problem import problem_for
    from planner.search.route import plan_route

    lines = [f"load average at start {os.getloadavg()[0]:.2f}", "",
             "| scene | links n | c kernel median / best (ms) | numpy kernel median / best (ms) "
             "| speed-up (median) |", "|---|---|---|---|---|"]
    for path in sorted(list_scenes()):
        prob = problem_for(path.stem)
        sc = prob.scene
        route = plan_route(prob.free_space, sc.start, sc.target)
        cpu: dict[str, list[float]] = {"c": [], "numpy": []}
        for k in range(repeats):
            for kernel in cpu:
                c0 = time.process_time()
                Colony(sc.start, sc.target, route.portals, sc.obstacles,
                       ColonyParams(seed=k), kernel=kernel).run()
                cpu[kernel].append(1000 * (time.process_time() - c0))
        med = {k: statistics.median(v) for k, v in cpu.items()}
        lines.append(f"| {path.stem} | {len(route.portals)} | {med['c']:.1f} / {min(cpu['c']):.1f}"
                     f" | {med['numpy']:.0f} / {min(cpu['numpy']):.0f} | "
                     f"{med['numpy'] / med['c']:.1f} x |")
    lines.append(f"\nload average at end {os.getloadavg()[0]:.2f}")
    return lines


def time_runs(fn, repeats: int) -> list[float]:
    return [fn()["elapsed_s"] for _ in range(repeats)]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--iterations", type=int, default=500)
    ap.add_argument("--baseline-iterations", type=int, default=20)
    ap.add_argument("--out", type=Path, default=None, help="also write the markdown here")
    ap.add_argument("--compare", type=Path, default=None,
                    help="another planner/colony/colony.py: interleaved paper runs, old vs new")
    ap.add_argument("--scenes", action="store_true",
                    help="every shipped scene: colony CPU time of both kernels")
    ap.add_argument("--headline", action="store_true",
                    help="only the issue's figures: paper run CPU time and the CLI process")
    ap.add_argument("--cli-runs", type=int, default=10,
                    help="whole 'antlink solve paper' processes to time (0: none)")
    ns = ap.parse_args(argv)
    if ns.scenes:
        print("\n".join(scenes_table(max(ns.repeats, 3))))
        return 0
    if ns.headline:
        text = "\n".join(headline(ns.repeats, ns.cli_runs))
        print(text)
        if ns.out:
            ns.out.write_text(text + "\n")
        return 0
    if ns.compare:
        text = "\n".join(compare(ns.compare, ns.repeats))
        print(text)
        if ns.out:
            ns.out.write_text(text + "\n")
        return 0

    lines = [
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"python {platform.python_version()}, numpy {np.__version__}; "
        f"load average at start {os.getloadavg()[0]:.2f}",
        "",
        f"| route | links n | ants m | colony ({default_kernel()} kernel), paper's dynamics: "
        "it/s (best / median) "
        "| ant-steps/s (best) | loop baseline it/s (best) | speed-up (best / median) "
        "| colony, default (MMAS + restart + local search): it/s (best / median) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    paper = paper_route()
    configs = [("paper", paper, m) for m in (10, 40, 200)]
    configs += [(f"zigzag-{n}", zigzag_route(n), 40) for n in (5, 20, 50)]
    for name, (s, t, portals, obstacles), m in configs:
        n = len(portals)
        p = ColonyParams(ants=m, iterations=ns.iterations, **PAPER_DYNAMICS)
        pb = p.replace(iterations=ns.baseline_iterations)
        vec = time_runs(lambda: run_colony(s, t, portals, obstacles, p), ns.repeats)  # noqa: B023
        pd = ColonyParams(ants=m, iterations=ns.iterations)
        dflt = time_runs(lambda: run_colony(s, t, portals, obstacles, pd),  # noqa: B023
                         ns.repeats)
        loop = time_runs(lambda: run_loop_colony(s, t, portals, obstacles, pb),  # noqa: B023
                         max(1, ns.repeats // 3))
        v_best = ns.iterations / min(vec)
        v_med = ns.iterations / statistics.median(vec)
        l_best = ns.baseline_iterations / min(loop)
        l_med = ns.baseline_iterations / statistics.median(loop)
        lines.append(
            f"| {name} | {n} | {m} | {v_best:,.0f} / {v_med:,.0f} | {v_best * m * n:,.0f} "
            f"| {l_best:,.1f} | {v_best / l_best:,.0f}x / {v_med / l_med:,.0f}x "
            f"| {ns.iterations / min(dflt):,.0f} / {ns.iterations / statistics.median(dflt):,.0f} |"
        )
        print(lines[-1], flush=True)
    # headline: the paper run, Table I, m 40, Nc 500, both grids; the whole CLI process
    s, t, portals, obstacles = paper
    lines.append("")
    lines += headline(ns.repeats, ns.cli_runs)[1:-1]
    # correctness cross-check: same seed, same history
    p = ColonyParams(iterations=ns.baseline_iterations, seed=11, **PAPER_DYNAMICS)
    same = (run_loop_colony(s, t, portals, obstacles, p)["history"]
            == run_colony(s, t, portals, obstacles, p)["history"])
    lines.append(f"loop baseline and vectorised colony give the same history on seed 11: {same}")
    lines.append(f"load average at end {os.getloadavg()[0]:.2f}; "
                 f"finished {time.strftime('%H:%M:%S')}")
    text = "\n".join(lines)
    print(text)
    if ns.out:
        ns.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
