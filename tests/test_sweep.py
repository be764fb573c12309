"""``antlink sweep`` and its engine: the study, seeds, store, resume, back ends, report.

Tiny studies only (Nc 20-50, ants 5-10, few seeds): these check behaviour, never speed.
"""

from __future__ import annotations

import io
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time

import numpy as np
import pytest

from planner.cli.main import main
from planner.study.backends import run_task
from planner.study.design import Study, StudyError, params_key
from planner.study.engine import load_scenes, run_study
from planner.study.store import TIMING_COLUMNS, StudyStore
from tests.support.helpers import ROOT

TINY = {"iterations": [20], "ants": [6]}


def _comparable(directory) -> list[dict]:
    """Every stored run without the columns that differ between executions (timings)."""
    with StudyStore(directory) as store:
        return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in store.rows()]


@pytest.fixture(scope="module")
def paper_scenes():
    return load_scenes(["paper"])


# ------------------------------------------------------------------------------ the study
def test_study_is_the_cartesian_product_of_the_lists():
    st = Study(scenes=("paper",), params={"alpha": [0.5, 2], "beta": [1, 3.5, 6],
                                          "variant": ["classic"]}, seeds=4)
    variants = list(st.variants())
    assert st.n_variants == 6 == len(variants) == len({params_key(v) for v in variants})
    assert st.swept == ("alpha", "beta")
    assert {(v["alpha"], v["beta"]) for v in variants} == {(a, b) for a in (0.5, 2.0)
                                                          for b in (1.0, 3.5, 6.0)}
    assert all(v["variant"] == "classic" and v["rho"] == 0.6 for v in variants)
    assert Study.from_dict(st.to_dict()) == st


def test_run_seeds_come_from_seed_sequence_spawning():
    st = Study(seeds=5, seed=7)
    expected = [int(c.generate_state(1, dtype=np.uint32)[0])
                for c in np.random.SeedSequence(7).spawn(5)]
    assert st.run_seeds() == expected
    assert len(set(expected)) == 5
    # a longer study keeps the first runs' seeds: extending --seeds reuses stored runs
    assert Study(seeds=8, seed=7).run_seeds()[:5] == expected
    assert Study(seeds=3, seed=10, seeding="consecutive").run_seeds() == [10, 11, 12]


@pytest.mark.parametrize("params, fragment", [
    ({"alpha": []}, "alpha: empty list"),
    ({"rho": [0.5, 2]}, "rho=2: out of range [0, 1]"),
    ({"ants": [0]}, "ants=0: out of range [1, 2000]"),
    ({"grid": ["fine"]}, "grid='fine'"),
    ({"wings": [2]}, "unknown colony parameter(s): wings"),
    ({"seed": [1, 2]}, "the study's seed is 'seed' at the top level"),
    ({"beta": [[1]]}, "nested list"),
])
def test_invalid_study_names_the_value(params, fragment):
    with pytest.raises(StudyError) as info:
        Study(params=params)
    assert fragment in str(info.value)


# ------------------------------------------------------------------------- command line
BAD_ARGS = {
    "empty_list": (["--alpha"], "argument --alpha: expected at least one argument"),
    "out_of_range": (["--rho", "0.5", "2"], "argument --rho: '2': out of range [0, 1]"),
    "not_a_number": (["--beta", "x"], "argument --beta: 'x': expected a number"),
    "bad_choice": (["--variants", "classic", "fancy"], "invalid choice: 'fancy'"),
    "unknown_scene": (["no-such-scene"], "no-such-scene: no such scene file or shipped scene"),
    "seeds_0": (["--seeds", "0"], "argument --seeds: '0': out of range"),
    "workers_0": (["--workers", "0"], "argument --workers: '0': out of range"),
}


@pytest.mark.parametrize("case", sorted(BAD_ARGS))
def test_bad_flags_are_one_line_exit_2(case, capsys, tmp_path):
    args, fragment = BAD_ARGS[case]
    argv = ["sweep", *args, "--out", str(tmp_path), "--iterations", "20"]
    if case != "unknown_scene":
        argv.insert(1, "paper")
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and fragment in err, err
    assert err.startswith("antlink sweep: error:"), err


@pytest.mark.parametrize("content, fragment", [
    ('{"params": {"alpha": []}}', "alpha: empty list"),
    ('{"params": {"rho": [3]}}', "rho=3: out of range"),
    ('{"scenes": ["paper"], "sweeps": 3}', "unknown study key(s): sweeps"),
    ('{"params": [1]}', "params: expected an object"),
    ('{"seeds": 0}', "seeds=0"),
    ("[1, 2]", "a study must be a JSON object"),
    ('{"params": {"alpha": [1', "invalid JSON"),
])
def test_bad_study_file_is_one_line_exit_2(content, fragment, capsys, tmp_path):
    path = tmp_path / "study.json"
    path.write_text(content)
    assert main(["sweep", "--config", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and fragment in err and str(path) in err, err


def test_every_colony_parameter_has_a_list_flag():
    """The flags are generated from planner/colony/params.py: one per parameter but the seed."""
    import argparse

    from planner.cli.sweep import add_sweep_arguments
    from planner.colony.params import COLONY_PARAMS

    sweep = argparse.ArgumentParser()
    add_sweep_arguments(sweep)
    for p in COLONY_PARAMS:
        if p.name != "seed":  # each flag takes a list: two values given, two values read
            value = ("on" if p.default else "off") if p.kind == "bool" else str(p.default)
            assert len(getattr(sweep.parse_args([p.flag, value, value]), p.name)) == 2, p.flag


def test_config_file_and_flags_give_the_same_study(tmp_path, capsys):
    study = {"scenes": ["paper"], "params": {"alpha": [0.5, 2], **TINY}, "seeds": 2}
    path = tmp_path / "study.json"
    path.write_text(json.dumps(study))
    assert main(["sweep", "--config", str(path), "--out", str(tmp_path / "a"),
                 "--workers", "1", "--no-report", "--quiet"]) == 0
    assert main(["sweep", "paper", "--alpha", "0.5", "2", "--iterations", "20", "--ants", "6",
                 "--seeds", "2", "--out", str(tmp_path / "b"), "--workers", "1",
                 "--no-report", "--quiet"]) == 0
    assert _comparable(tmp_path / "a") == _comparable(tmp_path / "b")
    assert len(_comparable(tmp_path / "a")) == 4
    # flags override the file: one more alpha on top of the config's
    assert main(["sweep", "--config", str(path), "--alpha", "0.5", "1", "2",
                 "--out", str(tmp_path / "a"), "--workers", "1", "--no-report",
                 "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "= 6 runs: 2 run now" in out and "4 from earlier" in out


# ------------------------------------------------------------------------------ engine
def test_rows_hold_the_run_and_its_yardsticks(tmp_path, paper_scenes):
    st = Study(scenes=("paper",), params={**TINY, "grid": [11, "paper"]}, seeds=2)
    run_study(st, tmp_path, workers=1, progress=False, scenes=paper_scenes)
    with StudyStore(tmp_path) as store:
        rows = store.rows()
    assert len(rows) == 4
    for r in rows:
        assert r["scene"] == "paper" and r["scene_hash"] == paper_scenes[0].hash
        assert r["seed"] == st.run_seeds()[r["run_index"]]
        assert r["length"] >= r["grid_optimum"] - 1e-9 >= r["corridor"] - 2e-9
        assert r["gap_grid_pct"] == pytest.approx(100 * (r["length"] / r["grid_optimum"] - 1))
        assert r["gap_global_pct"] >= 0 and len(r["history"]) == 20
        assert r["history"][-1] == pytest.approx(r["length"])
        assert r["dijkstra"] == pytest.approx(229.0611, abs=1e-4)
        assert r["global_optimum"] == pytest.approx(168.3719, abs=1e-4)
    # the paper grid's optimum is the published 173.8157, the 11-point grid's the global one
    assert {round(r["grid_optimum"], 4) for r in rows} == {173.8157, 168.3719}


def test_a_run_equals_antlink_solve_with_its_seed(tmp_path, paper_scenes):
    """A stored run is the colony ``antlink solve --seed K`` runs (same numbers)."""
    from planner.colony.colony import run_colony
    from planner.colony.params import ColonyParams
    from planner.formats.load import load_scene

    st = Study(scenes=("paper",), params={**TINY, "variant": ["classic"]}, seeds=1)
    run_study(st, tmp_path, workers=1, progress=False, scenes=paper_scenes)
    (row,) = _comparable(tmp_path)
    scene, route = load_scene("paper"), paper_scenes[0].route
    params = ColonyParams(variant="classic", iterations=20, ants=6, seed=row["seed"])
    direct = run_colony(route.start, route.target, route.portals, scene.obstacles, params)
    assert row["length"] == direct["length"] and row["history"] == direct["history"]


def test_same_rows_with_any_number_of_workers_and_on_a_dask_cluster(tmp_path, paper_scenes):
    """Acceptance: a study in one process, on a local pool, and on a real LocalCluster
    started here gives identical SQLite contents (timings aside)."""
    distributed = pytest.importorskip("distributed")
    st = Study(scenes=("paper",), params={**TINY, "alpha": [0.5, 2.0],
                                          "variant": ["classic", "improved"]}, seeds=3)
    run_study(st, tmp_path / "one", workers=1, progress=False, scenes=paper_scenes)
    run_study(st, tmp_path / "pool", workers=2, progress=False, scenes=paper_scenes,
              task_seconds=0.05)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        run_study(st, tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False,
                  scenes=paper_scenes, task_seconds=0.05)
    one = _comparable(tmp_path / "one")
    assert len(one) == 12
    assert _comparable(tmp_path / "pool") == one
    assert _comparable(tmp_path / "dask") == one


def test_scheduler_local_starts_a_local_cluster(tmp_path, capsys):
    pytest.importorskip("distributed")
    argv = ["sweep", "paper", "--iterations", "20", "--ants", "6", "--seeds", "2", "--quiet",
            "--no-report"]
    assert main([*argv, "--out", str(tmp_path / "dask"), "--scheduler", "local",
                 "--workers", "1"]) == 0
    captured = capsys.readouterr()
    assert "Dask scheduler tcp://127.0.0.1:" in captured.err and "dashboard" in captured.err
    assert main([*argv, "--out", str(tmp_path / "one"), "--workers", "1"]) == 0
    assert _comparable(tmp_path / "dask") == _comparable(tmp_path / "one")


def test_unreachable_scheduler_is_one_line_exit_2(tmp_path, capsys, monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr("planner.study.backends.CONNECT_TIMEOUT_S", 1)
    assert main(["sweep", "paper", "--iterations", "20", "--seeds", "1", "--out",
                 str(tmp_path), "--scheduler", "tcp://127.0.0.1:9", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "--scheduler tcp://127.0.0.1:9: cannot connect" in err


def test_resume_skips_stored_runs(tmp_path, paper_scenes):
    st = Study(scenes=("paper",), params={**TINY, "beta": [1.0, 3.5]}, seeds=3)
    first = run_study(st, tmp_path, workers=1, progress=False, scenes=paper_scenes)
    assert (first.total, first.ran, first.skipped) == (6, 6, 0)
    again = run_study(st, tmp_path, workers=2, progress=False, scenes=paper_scenes)
    assert (again.ran, again.skipped, again.tasks) == (0, 6, 0)
    more = Study(scenes=("paper",), params={**TINY, "beta": [1.0, 3.5]}, seeds=5)
    grown = run_study(more, tmp_path, workers=1, progress=False, scenes=paper_scenes)
    assert (grown.ran, grown.skipped) == (4, 6)
    assert len(_comparable(tmp_path)) == 10


def _sweep_process(out, *extra: str) -> subprocess.Popen:
    # 4000 iterations: enough work (~50 ms a run, ~0.6 s on 2 workers) that the study cannot
    # finish between two polls of _wait_for_some_runs (400 did: 5 ms a run, once the colony
    # and the route got faster; 40 before that).
    cmd = [sys.executable, "-m", "planner.cli", "sweep", "paper", "--iterations", "4000",
           "--ants", "8", "--alpha", "0.5", "1.2", "2", "--seeds", "8", "--workers", "2",
           "--task-seconds", "0.05", "--no-report", "--out", str(out), *extra]
    # own process group: the kill reaches the pool's workers too, as a lost machine would
    return subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)


def _stored(out) -> int:
    try:
        with sqlite3.connect(out / "study.sqlite", timeout=10) as db:
            return db.execute("SELECT count(*) FROM runs").fetchone()[0]
    except sqlite3.OperationalError:  # not created yet
        return 0


def _wait_for_some_runs(proc: subprocess.Popen, out, total: int) -> None:
    deadline = time.monotonic() + 120
    while _stored(out) == 0:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no run stored in 120 s"
        time.sleep(0.05)
    assert _stored(out) < total, "the study finished before it could be killed"


@pytest.mark.parametrize("how", ["SIGKILL", "SIGINT"])
def test_killed_study_resumes_with_no_run_done_twice(tmp_path, how):
    """Acceptance: kill a real study half way (the whole process group: parent and workers,
    or Ctrl-C), re-run the same command: it completes, and no run is done twice."""
    total = 3 * 8
    proc = _sweep_process(tmp_path)
    _wait_for_some_runs(proc, tmp_path, total)
    os.killpg(proc.pid, getattr(signal, how))
    _, err = proc.communicate(timeout=60)
    if how == "SIGINT":
        assert proc.returncode == 130, err
        assert "run the same command again to resume" in err and "Traceback" not in err
    kept = _stored(tmp_path)
    assert 0 < kept < total
    again = _sweep_process(tmp_path)
    out, err = again.communicate(timeout=300)
    assert again.returncode == 0, err
    assert f"{total - kept} run now" in out and f"{kept} from earlier" in out, out
    with sqlite3.connect(tmp_path / "study.sqlite") as db:
        n, distinct = db.execute("SELECT count(*), count(DISTINCT scene_hash || params || "
                                 "seed) FROM runs").fetchone()
    assert n == distinct == total


_real_run_task = run_task


def _dying_once(marker: str, task: dict) -> dict:
    """A task that kills its worker the first time (as the OOM killer would)."""
    if not os.path.exists(marker):
        open(marker, "w").close()
        os._exit(9)
    return _real_run_task(task)


def test_a_dead_worker_loses_only_its_tasks_and_the_study_completes(tmp_path, paper_scenes,
                                                                    monkeypatch):
    import functools

    from planner.study.backends import Pool

    dying = functools.partial(_dying_once, str(tmp_path / "died"))
    monkeypatch.setattr(Pool, "submit", lambda self, task: self.executor.submit(dying, task))
    st = Study(scenes=("paper",), params={**TINY, "alpha": [0.5, 2.0]}, seeds=3)
    log = io.StringIO()
    out = run_study(st, tmp_path / "s", workers=2, progress=False, scenes=paper_scenes,
                    log=log)
    assert "a worker died; restarting the pool" in log.getvalue()
    assert (tmp_path / "died").exists() and out.ran == 6
    run_study(st, tmp_path / "ref", workers=1, progress=False, scenes=paper_scenes)
    assert _comparable(tmp_path / "s") == _comparable(tmp_path / "ref")


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.mark.parametrize("tty", [True, False])
def test_progress_is_a_bar_on_a_terminal_and_lines_in_a_log(tty, monkeypatch):
    from planner.study.engine import Progress

    monkeypatch.delenv("CI", raising=False)
    stream = _Terminal() if tty else io.StringIO()
    bar = Progress(8, 2, stream)
    for _ in range(6):
        bar.update(1, "paper alpha=0.5")
    bar.close()
    text = stream.getvalue()
    if tty:  # tqdm: counts, rate, ETA on one redrawn line
        assert "8/8" in text and "run/s" in text and "\r" in text
    else:
        lines = text.splitlines()
        assert lines[-1].startswith("sweep: 8/8 runs (100 %)") and "runs/s, eta" in lines[-1]
        assert all(line.startswith("sweep: ") for line in lines) and "\r" not in text


def test_progress_is_plain_in_ci(monkeypatch):
    from planner.study.engine import Progress

    monkeypatch.setenv("CI", "true")
    stream = _Terminal()
    bar = Progress(1, 0, stream)
    bar.update(1, "x")
    bar.close()
    assert stream.getvalue().startswith("sweep: 1/1 runs (100 %)")


# ------------------------------------------------------------------------------- report
def test_report_and_summary(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    assert main(["sweep", "paper", "--alpha", "0.5", "2", "--beta", "1", "3.5", "--rho",
                 "0.3", "0.6", "--iterations", "20", "--ants", "5", "--seeds", "2",
                 "--workers", "1", "--out", str(tmp_path), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "= 16 runs: 16 run now" in out and " best " in out and " worst " in out
    assert len(out.splitlines()) < 25  # one screen
    report = tmp_path / "report"
    names = {p.name for p in report.iterdir()}
    for pair in ("alpha-beta", "alpha-rho", "beta-rho"):
        assert f"heatmap-{pair}.png" in names
    assert {"effect-alpha.png", "summary.csv", "index.html"} <= names
    assert any(n.startswith("convergence-") for n in names)
    index = (report / "index.html").read_text()
    for n in names - {"index.html"}:
        assert n in index
    lines = (report / "summary.csv").read_text().splitlines()
    assert len(lines) == 1 + 8 and lines[0].startswith("scene,alpha,beta,rho,runs")


def test_report_without_matplotlib_says_how_to_get_pictures(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import fails as if not installed
    assert main(["sweep", "paper", "--alpha", "0.5", "2", "--iterations", "20", "--ants", "5",
                 "--seeds", "1", "--workers", "1", "--out", str(tmp_path), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "pictures need matplotlib: pip install 'antlink[plot]'" in out
    assert {p.name for p in (tmp_path / "report").iterdir()} == {"summary.csv", "index.html"}


# -------------------------------------------------------------------------------- bench
def test_bench_is_a_preset_of_the_engine(tmp_path, capsys):
    """bench keeps its outputs and seeds (--seed .. --seed + N - 1) and now resumes."""
    argv = ["bench", "paper", "--seeds", "2", "--seed", "5", "--iterations", "20", "--ants",
            "6", "--variants", "classic", "--grids", "11", "--no-plot", "--workers", "1",
            "--out", str(tmp_path)]
    assert main(argv) == 0
    runs = (tmp_path / "runs.csv").read_text().splitlines()
    assert runs[0].startswith("scene,variant,grid,refine,seed,length")
    assert [r.split(",")[4] for r in runs[1:]] == ["5", "6"]
    assert (tmp_path / "summary.csv").exists() and (tmp_path / "study.sqlite").exists()
    first = capsys.readouterr()
    assert main(argv) == 0
    second = capsys.readouterr()
    assert "resuming: 2 of 2 runs" in second.err
    assert (tmp_path / "runs.csv").read_text().splitlines() == runs
    assert first.out.splitlines()[:3] == second.out.splitlines()[:3]
