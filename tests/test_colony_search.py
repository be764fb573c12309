"""The colony's search: stagnation measure, restarts, transition terms, live parameters."""

from __future__ import annotations

import numpy as np
import pytest

from planner.aco import Colony, tour_stagnation
from planner.params import ColonyParams
from tests.test_aco import OBSTACLES, PORTALS, S, T


def test_tour_stagnation_extremes() -> None:
    same = np.zeros((8, 3), dtype=int)
    assert tour_stagnation(same, 5) == 1.0
    spread = np.tile(np.arange(5), 2)[:, None].repeat(3, axis=1)  # 10 ants, 2 per point
    assert tour_stagnation(spread, 5) == pytest.approx(0.0, abs=1e-12)
    assert tour_stagnation(np.zeros((1, 3), dtype=int), 5) == 1.0  # one ant: one tour
    half = np.array([[0], [0], [1], [1]])
    assert 0.0 < tour_stagnation(half, 4) < 1.0


def test_snapshot_stagnation_matches_the_ants_points() -> None:
    c = Colony(S, T, PORTALS, OBSTACLES, ColonyParams(grid="paper", ants=10, iterations=40))
    for _ in range(40):
        snap = c.step()
        idx = np.rint(snap.lambdas * 10).astype(int) - 1  # paper grid: 0.1 .. 1.0
        assert snap.stagnation == pytest.approx(tour_stagnation(idx, 10), abs=1e-12)
    assert snap.stagnation_history.shape == (40,)
    assert snap.stagnation_history[-1] == snap.stagnation
    assert not snap.stagnation_history.flags.writeable


@pytest.mark.parametrize("variant", ["classic", "improved"])
def test_transition_terms(variant: str) -> None:
    c = Colony(S, T, PORTALS, OBSTACLES, ColonyParams(variant=variant, iterations=20))
    for _ in range(3):
        c.step()
    for layer, point in ((0, 0), (3, 4), (5, 10)):
        t = c.transition_terms(layer, point)
        assert set(t) == {"tau_alpha", "eta_beta", "gamma_epsilon", "probability", "q0"}
        w = t["tau_alpha"] * t["eta_beta"] * t["gamma_epsilon"]
        np.testing.assert_allclose(t["probability"], w / w.sum(), rtol=1e-12)
        assert t["probability"].shape == (11,)
    expect_q0 = 0.5 * (20 - 4) / 20 if variant == "improved" else 0.0
    assert c.transition_terms(1, 1)["q0"] == pytest.approx(expect_q0)
    if variant == "classic":
        assert np.all(c.transition_terms(1, 1)["gamma_epsilon"] == 1.0)
    for bad in ((-1, 0), (6, 0), (0, 1), (2, 11)):
        with pytest.raises(ValueError):
            c.transition_terms(*bad)


def test_restart_on_stagnation_and_off_switch() -> None:
    p = ColonyParams(grid="paper", ants=10, seed=3, mmas="off", local_search="off")
    on = Colony(S, T, PORTALS, OBSTACLES, p)
    flags = [on.step().restarted for _ in range(p.iterations)]
    snap = on.snapshot
    assert snap.restarts == sum(flags) > 0
    off = Colony(S, T, PORTALS, OBSTACLES, p.replace(restart="off")).run()
    assert off.restarts == 0 and not off.restarted
