"""The pacer, the step rate and the shared frame budget (viewer/pacing.py) on a fake clock:
no server, no sleeps."""

from __future__ import annotations

import pytest

from viewer.pacing import (
    BACKLOG_S,
    DIJKSTRA_HZ,
    DRAW_HZ,
    MIN_DRAW_HZ,
    MIN_STATS_HZ,
    STATS_HZ,
    TOTAL_DRAW_HZ,
    TOTAL_STATS_HZ,
    Pacer,
    Playing,
    StepRate,
    frame_rates,
    step_interval,
)
from viewer.state import ViewState


class Clock:
    """A clock the test moves by hand."""

    def __init__(self, t: float = 100.0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t


def test_a_new_pacer_is_due_at_once() -> None:
    clock = Clock()
    pacer = Pacer(clock)
    assert pacer.due()
    assert pacer.wait() == 0.0


def test_steps_come_at_the_interval() -> None:
    clock = Clock()
    pacer = Pacer(clock)
    pacer.stepped(0.1)
    assert not pacer.due()
    assert pacer.wait() == pytest.approx(0.1)
    clock.t += 0.05
    assert not pacer.due()
    assert pacer.wait() == pytest.approx(0.05)
    clock.t += 0.05
    assert pacer.due()


def test_the_pace_holds_when_a_step_is_late_by_less_than_the_backlog() -> None:
    """A late step does not shift the schedule: the next is due one interval after the last
    due time, so the pace averages out."""
    clock = Clock()
    pacer = Pacer(clock)
    pacer.stepped(0.1)  # next due at 100.1
    clock.t = 100.15  # 50 ms late
    pacer.stepped(0.1)
    assert pacer.next == pytest.approx(100.2)
    assert pacer.wait() == pytest.approx(0.05)


def test_a_backlog_longer_than_backlog_s_is_dropped() -> None:
    """A session that fell far behind (a slow frame, a busy machine) does not race to catch
    up: the next step is due now, not a burst of them."""
    clock = Clock()
    pacer = Pacer(clock)
    pacer.stepped(0.01)
    clock.t += 10 * BACKLOG_S
    pacer.stepped(0.01)
    assert pacer.next == clock.t
    pacer.stepped(0.01)
    assert pacer.next == pytest.approx(clock.t + 0.01)


def test_interval_zero_is_as_fast_as_possible() -> None:
    clock = Clock()
    pacer = Pacer(clock)
    for _ in range(5):
        pacer.stepped(0.0)
        assert pacer.due()


def test_now_makes_the_next_step_due() -> None:
    clock = Clock()
    pacer = Pacer(clock)
    pacer.stepped(5.0)
    assert not pacer.due()
    pacer.now()
    assert pacer.due()


def test_step_interval() -> None:
    assert step_interval(False, 20.0, False) == pytest.approx(1 / 20)
    assert step_interval(False, 20.0, True) == 0.0  # unlimited
    assert step_interval(True, 240.0, True) == pytest.approx(1 / DIJKSTRA_HZ)  # capped
    assert step_interval(True, 2.0, False) == pytest.approx(1 / 2)
    assert step_interval(True, 0.1, False) == 1.0  # at least one step a second


def test_step_rate_counts_the_last_second() -> None:
    clock = Clock()
    rate = StepRate(clock)
    assert rate.per_second() == 0.0
    for _ in range(30):
        rate.stepped()
        clock.t += 0.02  # 50 it/s for 0.6 s
    assert rate.per_second() == 30.0
    clock.t += 0.95  # now 101.55: only those at 100.56 and 100.58 are within a second
    assert rate.per_second() == 2.0
    clock.t += 5.0
    assert rate.per_second() == 0.0


def test_frame_rates_shrink_with_the_playing_sessions_down_to_the_floors() -> None:
    assert frame_rates(1) == (DRAW_HZ, STATS_HZ)
    draw, stats = frame_rates(10)
    assert draw == pytest.approx(TOTAL_DRAW_HZ / 10)
    assert stats == pytest.approx(TOTAL_STATS_HZ / 10)
    assert frame_rates(1000) == (MIN_DRAW_HZ, MIN_STATS_HZ)
    assert frame_rates(0) == frame_rates(1)


def test_the_view_state_registers_playing_sessions_in_its_budget() -> None:
    budget = Playing()
    a, b = ViewState(budget=budget), ViewState(budget=budget)
    assert budget.count() == 0
    a.playing = True
    b.playing = True
    a.playing = True  # twice is once
    assert budget.count() == 2
    b.playing = False
    assert budget.count() == 1 and a.playing and not b.playing
    a.leave_budget()  # closing: out of the budget (its flag is the worker's business)
    assert budget.count() == 0
