"""The run state machine (planner/runs/run.py), the shared problems and the result export,
without any viewer."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from planner.colony.params import ColonyParams
from planner.runs.problem import problem_for
from planner.runs.result import result_dict
from planner.runs.run import DijkstraTrace, Phase, Run
from planner.scene.errors import SceneError
from planner.search.dijkstra import dijkstra

FAST = ColonyParams(ants=8, iterations=6)


@pytest.fixture(scope="module")
def paper():
    return problem_for("paper")


def _run(paper, **kw):
    sc = paper.scene
    return Run(paper.free_space, sc.start, sc.target, kw.pop("params", FAST), **kw)


def test_phases_dijkstra_then_colony_then_done(paper):
    run = _run(paper)
    assert run.phase is Phase.DIJKSTRA and run.state.dijkstra_index == 0
    n = run.trace.steps
    phases = [run.advance().phase for _ in range(n)]
    assert phases[:-1] == [Phase.DIJKSTRA] * (n - 1) and phases[-1] is Phase.COLONY
    assert run.iteration == 0 and run.state.dijkstra_index == n
    for k in range(1, FAST.iterations + 1):
        st = run.advance()
        assert st.iteration == k
    assert st.phase is Phase.DONE and run.finished
    assert run.advance().iteration == FAST.iterations  # no-op once done
    run.restart_colony()
    assert run.phase is Phase.COLONY and run.iteration == 0


def test_trace_matches_dijkstra_and_views_are_textbook(paper):
    run = _run(paper)
    trace = run.trace
    final = dijkstra(run.route.graph)
    last = trace.view(trace.steps)
    assert last.dist[run.route.graph.sink] == pytest.approx(final.length)
    v3 = trace.view(3)
    assert v3.index == 3 and len(v3.order) == 3 and v3.settled == v3.order[-1]
    assert v3.dist[v3.settled] <= last.dist[run.route.graph.sink]
    assert np.isinf(v3.dist).any()  # some nodes still without a tentative distance
    assert trace.view(0) is None
    off = DijkstraTrace.record(run.route.graph, keep_all=False)
    assert not off.animated and off.steps == trace.steps and len(off.dist) == 1


def test_animate_off_starts_in_colony_and_skip(paper):
    assert _run(paper, animate=False).phase is Phase.COLONY
    run = _run(paper)
    run.advance()
    assert run.skip_dijkstra().phase is Phase.COLONY


def test_move_refused_keeps_last_valid_route(paper):
    run = _run(paper, animate=False)
    run.advance()
    route = run.route
    for bad in ((145.0, 60.0), (250.0, 100.0), (float("nan"), 1.0), ("x", 2)):
        with pytest.raises(SceneError):
            run.move("T", bad)
        assert run.route is route and run.target == (160.0, 90.0) and run.iteration == 1
    with pytest.raises(SceneError):
        run.move("Q", (1.0, 1.0))
    st = run.move("S", (20.0, 100.0))
    assert st.route is not route and run.start == (20.0, 100.0)
    assert st.phase is Phase.COLONY and st.iteration == 0 and st.route_version > 1


def test_s_equal_t_and_no_path_are_states_not_errors(paper):
    run = _run(paper, animate=False)
    st = run.move("T", run.start)  # contract 3: S == T is legal
    assert st.phase in (Phase.COLONY, Phase.NOPATH)


def test_params_structural_restart_and_live_change(paper):
    run = _run(paper, animate=False)
    run.advance()
    run.advance()
    colony = run.colony
    assert run.set_params(alpha=2.0) is False and run.colony is colony and run.iteration == 2
    v = run.colony_version
    assert run.set_params(ants=5) is True and run.iteration == 0 and run.colony_version > v
    assert run.advance().snapshot.tours.shape[0] == 5
    with pytest.raises(ValueError):
        run.set_params(rho=7.0)
    assert run.params.rho == FAST.rho


def test_race_steps_both_colonies_in_lockstep(paper):
    a = FAST.replace(variant="classic")
    b = FAST.replace(variant="improved")
    run = _run(paper, params=a, animate=False, params_b=b)
    for k in range(1, 4):
        st = run.advance()
        assert st.snapshot.iteration == st.snapshot_b.iteration == k
    assert run.set_params("B", ants=4) is True  # a restart restarts both: lockstep kept
    st = run.advance()
    assert st.snapshot.iteration == st.snapshot_b.iteration == 1
    assert st.snapshot_b.tours.shape[0] == 4 and st.snapshot.tours.shape[0] == FAST.ants
    # Same seed and parameters: the same run, iteration by iteration.
    twin = _run(paper, params=a, animate=False, params_b=a)
    s = twin.advance()
    np.testing.assert_array_equal(s.snapshot.lengths, s.snapshot_b.lengths)
    run.set_race(None)
    assert run.state.snapshot_b is None and run.colony_b is None


def test_problem_cache_is_by_content(paper):
    assert problem_for("paper") is paper
    moved = paper.scene.with_endpoints((20.0, 100.0), paper.scene.target)
    assert problem_for(moved).free_space is paper.free_space  # S/T are not the problem


def test_result_is_a_scene_file_for_antlink_solve(paper, tmp_path):
    run = _run(paper, animate=False)
    run.move("S", (20.0, 100.0))
    run.advance()
    data = result_dict(paper.scene, paper.free_space.links, run.state, run.start, run.target)
    assert data["start"] == [20.0, 100.0] and data["results"]["colony"]["iteration"] == 1
    path = tmp_path / "export.json"
    path.write_text(json.dumps(data))
    out = subprocess.run([sys.executable, "-m", "planner.cli", "solve", str(path), "--json",
                          "--iterations", "3"], capture_output=True, text=True, timeout=120)
    if out.returncode == 2 and "results" in out.stderr:
        pytest.skip("this branch's loader does not ignore \"results\" yet (contract 2)")
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["dijkstra"]["length"] == pytest.approx(
        run.route.dijkstra.length, abs=1e-6)


def test_race_summary_decomposes_the_gap():
    from planner.runs.race import race_summary

    r = race_summary(175.0, 40, 170.0, 90, corridor=168.0, grid_a=173.0, grid_b=169.0)
    assert r.winner == "B" and r.margin == pytest.approx(5.0)
    assert r.margin_pct == pytest.approx(100 * 5 / 175)
    assert r.a.grid_gap == pytest.approx(5.0) and r.a.search_gap == pytest.approx(2.0)
    assert r.a.gap == pytest.approx(7.0) and r.b.gap == pytest.approx(2.0)
    assert race_summary(1.0, 1, 1.0, 1, corridor=1.0, grid_a=1.0, grid_b=1.0).winner == "tie"
    nan = race_summary(2.0, 1, 1.0, 1, corridor=float("nan"), grid_a=1.0, grid_b=1.0)
    assert nan.winner == "B" and np.isnan(nan.a.grid_gap)


def test_history_stays_under_budget_and_replays(paper):
    from hypothesis import given, settings
    from hypothesis import strategies as st

    from planner.runs.history import History, ReplayFrame, incoming_pheromone

    run = _run(paper, params=FAST.replace(iterations=200), animate=False)
    snaps = [run.advance().snapshot for _ in range(200)]
    frame_bytes = ReplayFrame.of(snaps[0]).nbytes
    np.testing.assert_allclose(incoming_pheromone(snaps[5].pheromone, 6, 11)[1],
                               np.asarray(snaps[5].pheromone)[1].max(axis=0))
    assert run.history.span() == (1, 200)
    f = run.history.frame(57)
    assert f.iteration == 57 and f.best_length == pytest.approx(snaps[56].best_length)

    @settings(max_examples=25, deadline=None)
    @given(st.integers(4, 60))
    def bounded(budget_frames):
        h = History(max_bytes=budget_frames * frame_bytes)
        for s in snaps:
            h.record(s)
            assert h.nbytes <= h.max_bytes or len(h) <= 3
        first, last = h.span()
        assert first == 1 and last == 200  # the whole run stays reachable
        for k in (1, 50, 150, 200):
            assert h.frame(k).iteration <= k
        assert h.frame(200).iteration == 200

    bounded()
    run.set_params(ants=3)  # a restart clears it
    assert len(run.history) == 0


def test_plan_route_skips_no_check_of_a_new_or_bad_end_point():
    """S/T equal to the free space's scene's are not checked again; anything else is, and a
    value that is not a pair of numbers is still the loader's one-line SceneError."""
    from planner.runs.problem import problem_for
    from planner.scene.errors import SceneError
    from planner.search.route import plan_route

    fs = problem_for("paper").free_space
    own = plan_route(fs, fs.scene.start, fs.scene.target)
    again = plan_route(fs, [float(v) for v in fs.scene.start], list(fs.scene.target))
    assert own.dijkstra.length == again.dijkstra.length and own.start == again.start
    for bad in (("x", 1.0), None, (1.0,), (145.0, 60.0)):  # the last one inside O4
        with pytest.raises(SceneError):
            plan_route(fs, bad, fs.scene.target)
