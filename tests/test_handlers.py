"""The request handlers and the worker's rounds against a fake run and a fake session: no
server, no browser, no threads. What each handler does to the run, the view state, the
controls and the notifications; how the dispatch table turns failures into notifications;
when the worker wakes, what it steps and when it pauses."""

from __future__ import annotations

from typing import Any

import pytest

from planner.colony.params import ColonyParams
from planner.runs.run import Phase
from planner.scene.errors import SceneError
from viewer import dispatch, handlers, teaching
from viewer.pacing import Pacer, Playing, StepRate
from viewer.requests import LIST_KINDS, ORDER
from viewer.state import ViewState


class Handle:
    """A GUI handle: whatever the handler assigns stays readable."""

    def __init__(self, value: Any = None, **props: Any) -> None:
        self.value = value
        self.__dict__.update(props)


class FakeRun:
    """The part of planner.runs.run.Run the handlers use, recording what they call."""

    def __init__(self, phase: Phase = Phase.COLONY, iteration: int = 10) -> None:
        self.phase = phase
        self.iteration = iteration
        self.params = ColonyParams()
        self.params_b: ColonyParams | None = None
        self.snapshot: object | None = object()
        self.animate = True
        self.start, self.target = (0.0, 0.0), (10.0, 10.0)
        self.calls: list[Any] = []
        self.ends_at: int | None = None  # the colony's last iteration (None: never)

    @property
    def finished(self) -> bool:
        return self.phase in (Phase.DONE, Phase.NOPATH)

    def advance(self) -> None:
        self.calls.append("advance")
        if self.phase is Phase.COLONY:
            self.iteration += 1
            if self.iteration == self.ends_at:
                self.phase = Phase.DONE

    def restart_colony(self) -> None:
        self.calls.append("restart_colony")
        self.phase, self.iteration = Phase.COLONY, 0

    def skip_dijkstra(self) -> None:
        self.calls.append("skip_dijkstra")
        self.phase = Phase.COLONY

    def plan(self) -> None:
        self.calls.append("plan")

    def move(self, key: str, pos: Any) -> None:
        x, y = pos
        if not (0.0 <= x <= 100.0 and 0.0 <= y <= 100.0):
            raise SceneError(f"{key} ({x}, {y}) lies outside the field")
        self.calls.append(("move", key, (x, y)))
        if key == "S":
            self.start = (x, y)
        else:
            self.target = (x, y)

    def set_params(self, lane: str = "A", **changes: Any) -> bool:
        self.calls.append(("set_params", lane, changes))
        if lane == "B":
            assert self.params_b is not None
            self.params_b = self.params_b.replace(**changes)
        else:
            self.params = self.params.replace(**changes)
        return False

    def set_race(self, params_b: ColonyParams | None) -> None:
        self.calls.append(("set_race", params_b))
        self.params_b = params_b


class FakeDrawing:
    def __init__(self) -> None:
        self.calls: list[Any] = []
        self.visible = {"links": True, "ants": True}

    def __getattr__(self, name: str) -> Any:
        def record(*args: Any, **kwargs: Any) -> None:
            self.calls.append((name, *args))
        return record


class FakePanels:
    def __init__(self) -> None:
        self.speed = Handle(20, min=1, max=240)
        self.unlimited = Handle(False)
        self.animate = Handle(True)
        self.timeline = Handle(0)
        self.race = Handle(False)
        self.lane = Handle("A", visible=False)
        self.reveal = Handle(False)
        self.inspect = Handle("off")
        self.layers = {"links": Handle(True), "ants": Handle(True)}
        self.shown_params: list[ColonyParams] = []
        self.shown_endpoints: list[Any] = []

    def show_params(self, params: ColonyParams) -> None:
        self.shown_params.append(params)

    def show_endpoints(self, start: Any, target: Any) -> None:
        self.shown_endpoints.append((start, target))


class FakeSession:
    """What the handlers use of viewer.session.Session."""

    name = "fake"

    def __init__(self, run: FakeRun | None = None) -> None:
        self.run = run if run is not None else FakeRun()
        self.budget = Playing()
        self.view_state = ViewState(budget=self.budget)
        self.t = 0.0
        self.pacer = Pacer(lambda: self.t)
        self.rate = StepRate(lambda: self.t)
        self.panels = FakePanels()
        self.drawing = FakeDrawing()
        self.notes: list[tuple[Any, str, str]] = []
        self.marks: list[bool] = []
        self.plans = 0
        self.dragged: list[str | None] = []
        self.errors = 0

    def notify(self, client: Any, title: str, body: str, color: str = "red") -> None:
        self.notes.append((client, title, body))

    def mark_dirty(self, stats_only: bool = False) -> None:
        self.marks.append(stats_only)

    def after_plan(self, dragged: str | None = None) -> None:
        self.plans += 1
        self.dragged.append(dragged)

    def count_error(self) -> None:
        self.errors += 1

    def link_names(self) -> list[str]:
        return ["V2", "V6"]

    def titles(self) -> list[str]:
        return [title for _, title, _ in self.notes]


@pytest.fixture
def session() -> FakeSession:
    return FakeSession()


# ---------------------------------------------------------------- the dispatch table
def test_the_table_serves_every_kind_the_queue_orders() -> None:
    """Every kind a batch is served in has a handler and every handler a place in the order
    (upload_file is served by upload, file by file)."""
    assert set(ORDER) == set(dispatch.HANDLERS) - {"upload_file"}
    assert LIST_KINDS <= set(ORDER)
    assert len(ORDER) == len(set(ORDER))
    assert dispatch.HANDLERS["seek"] is handlers.on_seek  # with the other run handlers


@pytest.mark.parametrize("error, title", [(SceneError("S in an obstacle"), "Not possible"),
                                          (ValueError("bad value"), "Refused"),
                                          (KeyError("x"), "Refused"),
                                          (RuntimeError("boom"), "Request failed")])
def test_serve_turns_failures_into_notifications(session, monkeypatch, error, title) -> None:
    def failing(*_: Any) -> None:
        raise error

    monkeypatch.setitem(dispatch.HANDLERS, "play", failing)
    dispatch.serve(session, "play", None, "client-1")
    assert session.notes[0][:2] == ("client-1", title)
    assert session.errors == (1 if title == "Request failed" else 0)  # only the unexpected


def test_serve_ignores_an_unknown_kind(session) -> None:
    dispatch.serve(session, "format_disk", None, None)
    assert session.notes == [] and session.errors == 0 and session.run.calls == []


# ---------------------------------------------------------------- play, pause, step, replay
def test_advance_steps_counts_colony_iterations_and_pauses_at_the_end(session) -> None:
    view = session.view_state
    view.playing, view.cursor = True, 3
    handlers.advance(session)
    assert session.run.calls == ["advance"] and view.cursor is None and view.playing
    assert session.rate.per_second() == 1.0 and session.marks == [False]
    session.run.phase = Phase.DONE
    handlers.advance(session)
    assert not view.playing and session.budget.count() == 0


def test_advance_in_dijkstra_is_not_an_iteration(session) -> None:
    session.run.phase = Phase.DIJKSTRA
    handlers.advance(session)
    assert session.rate.per_second() == 0.0


def test_play_registers_in_the_budget_and_makes_a_step_due(session) -> None:
    session.pacer.stepped(10.0)
    handlers.on_play(session, None, None)
    assert session.view_state.playing and session.budget.count() == 1
    assert session.pacer.due() and session.run.calls == []


def test_play_after_the_end_starts_a_new_colony(session) -> None:
    session.run.phase = Phase.DONE
    handlers.on_play(session, None, None)
    assert session.run.calls == ["restart_colony"] and session.view_state.playing


def test_play_in_a_replay_goes_back_to_live_without_a_restart(session) -> None:
    session.run.phase = Phase.DONE
    session.view_state.cursor = 4
    session.panels.timeline.value = 4
    handlers.on_play(session, None, None)
    assert session.view_state.cursor is None and session.panels.timeline.value == 0
    assert session.run.calls == [] and session.view_state.playing


def test_play_without_a_path_does_nothing(session) -> None:
    session.run.phase = Phase.NOPATH
    handlers.on_play(session, None, None)
    assert not session.view_state.playing and session.marks == []


def test_pause_stops_the_walk_too(session) -> None:
    view = session.view_state
    view.playing, view.walk = True, (0.0, 1.0, object())
    handlers.on_pause(session, None, None)
    assert not view.playing and view.walk is None and session.budget.count() == 0


def test_step_pauses_and_advances_once(session) -> None:
    session.view_state.playing = True
    handlers.on_step(session, None, None)
    assert session.run.calls == ["advance"] and not session.view_state.playing


def test_step_in_a_replay_walks_the_replay_on(session) -> None:
    session.view_state.cursor = 3
    handlers.on_step(session, None, None)
    assert session.view_state.cursor == 4 and session.run.calls == []
    assert session.panels.timeline.value == 4  # not from the slider: shown there


def test_step_after_the_end_does_nothing(session) -> None:
    session.run.phase = Phase.DONE
    handlers.on_step(session, None, None)
    assert session.run.calls == []


def test_seek_pauses_on_a_past_iteration_and_zero_is_live(session) -> None:
    view = session.view_state
    view.playing = True
    handlers.on_seek(session, 6.4, "client")
    assert view.cursor == 6 and not view.playing
    assert session.panels.timeline.value == 0  # from the slider itself: not written back
    handlers.on_seek(session, 0, "client")
    assert view.cursor is None


def test_seek_beyond_the_run_snaps_the_slider_back_to_live(session) -> None:
    handlers.on_seek(session, 3, None)
    assert session.view_state.cursor == 3
    session.panels.timeline.value = 50
    handlers.on_seek(session, 50, "client")  # iteration 10 is the latest
    assert session.view_state.cursor is None and session.panels.timeline.value == 0


def test_seek_before_the_colony_stays_live(session) -> None:
    session.run.snapshot = None
    handlers.on_seek(session, 2, None)
    assert session.view_state.cursor is None


# ---------------------------------------------------------------- pacing controls
def test_speed_is_clamped_to_the_slider_and_written_back_only_when_it_must(session) -> None:
    slider = session.panels.speed
    handlers.on_speed(session, 60, "client")
    assert session.view_state.speed == 60.0 and slider.value == 20  # the browser's own value
    handlers.on_speed(session, 1000, "client")
    assert session.view_state.speed == 240.0 and slider.value == 240  # clamped: corrected
    handlers.on_speed(session, 0.2, "client")
    assert session.view_state.speed == 1.0 and slider.value == 1
    handlers.on_speed(session, 30, None)
    assert slider.value == 30  # from elsewhere: shown on the slider


@pytest.mark.parametrize("bad", [0, -5, float("nan"), float("inf")])
def test_speed_refuses_what_is_not_a_positive_number(session, bad) -> None:
    with pytest.raises(ValueError):
        handlers.on_speed(session, bad, "client")
    assert session.view_state.speed == 20.0


def test_unlimited_and_animate(session) -> None:
    handlers.on_unlimited(session, 1, None)
    assert session.view_state.unlimited is True and session.panels.unlimited.value is True
    session.run.phase = Phase.DIJKSTRA
    handlers.on_animate(session, False, "client")
    assert session.view_state.animate is False and session.run.animate is False
    assert session.run.calls == ["skip_dijkstra"] and session.panels.animate.value is True


def test_reset_replans_with_the_animation_setting(session) -> None:
    session.view_state.playing = True
    session.view_state.animate = False
    handlers.on_reset(session, None, None)
    assert session.run.calls == ["plan"] and session.run.animate is False
    assert session.plans == 1 and not session.view_state.playing


# ---------------------------------------------------------------- parameters
def test_a_parameter_reaches_the_run(session) -> None:
    handlers.on_param(session, ("alpha", 2.5), "client")
    assert session.run.calls == [("set_params", "A", {"alpha": 2.5})]
    assert session.run.params.alpha == 2.5 and session.marks == [False]
    assert session.panels.shown_params == []  # from its own control: not written back


def test_a_parameter_from_elsewhere_is_shown_on_the_controls(session) -> None:
    handlers.on_param(session, ("grid", "21"), None)  # the dropdown's string
    assert session.run.params.grid == 21
    assert session.panels.shown_params == [session.run.params]


def test_an_unchanged_parameter_changes_nothing(session) -> None:
    handlers.on_param(session, ("ants", 40.0), "client")
    assert session.run.calls == [] and session.marks == []


@pytest.mark.parametrize("raw", [2001, 10**6, float("nan"), "many", -1])
def test_a_refused_parameter_puts_the_control_back(session, raw) -> None:
    before = session.run.params
    handlers.on_param(session, ("ants", raw), "client")
    assert session.run.calls == [] and session.run.params is before
    assert session.panels.shown_params == [before]
    assert session.notes[0][:2] == ("client", "Invalid parameter")
    if raw != "many":  # (a word is refused in float()'s words)
        assert "ants" in session.notes[0][2]


def test_beyond_the_viewer_range_says_so(session) -> None:
    handlers.on_param(session, ("ants", 1500), "client")  # the CLI allows 2000
    assert "viewer's range" in session.notes[0][2]


def test_an_unknown_parameter_is_refused(session) -> None:
    with pytest.raises(ValueError, match="unknown parameter"):
        handlers.on_param(session, ("gamma", 1), None)


def test_in_a_race_the_controls_edit_the_chosen_colony(session) -> None:
    teaching.on_race(session, True, None)
    run = session.run
    assert run.params.variant == "classic" and run.params_b is not None
    assert run.params_b.variant == "improved" and session.panels.lane.visible
    teaching.on_lane(session, "B", "client")
    handlers.on_param(session, ("beta", 4.0), "client")
    assert run.calls[-1] == ("set_params", "B", {"beta": 4.0}) and run.params.beta == 3.5
    teaching.on_race(session, False, None)
    assert session.view_state.lane == "A" and not session.panels.lane.visible


def test_without_a_race_the_lane_stays_a(session) -> None:
    teaching.on_lane(session, "B", None)
    assert session.view_state.lane == "A" and session.panels.lane.value == "A"
    with pytest.raises(ValueError):
        teaching.on_lane(session, "C", None)


# ---------------------------------------------------------------- S and T
def test_a_move_replans(session) -> None:
    handlers.on_move(session, ("S", (5.0, 6.0), True), "client")
    assert session.run.start == (5.0, 6.0) and session.plans == 1 and session.notes == []


def test_a_dragged_gizmo_is_not_written_back_a_typed_move_is(session) -> None:
    handlers.on_move(session, ("S", (5.0, 6.0), False, True), None)  # a drag update
    handlers.on_move(session, ("S", (5.0, 7.0), True, True), None)  # its end
    handlers.on_move(session, ("T", (8.0, 8.0), True), None)  # the number fields
    assert session.dragged == ["S", "S", None]
    with pytest.raises(ValueError, match="a move is"):
        handlers.on_move(session, ("S", (5.0, 6.0), True, True, "extra"), None)


def test_a_refused_drag_snaps_back_later_and_a_refused_end_at_once(session) -> None:
    handlers.on_move(session, ("T", (500.0, 6.0), False), "client")
    assert ("mark_endpoint", "T", False) in session.drawing.calls
    assert session.view_state.snap_backs["T"][1] == "client" and session.notes == []
    handlers.on_move(session, ("T", (500.0, 6.0), True), "client")
    assert "T" not in session.view_state.snap_backs
    assert session.titles() == ["Invalid target T"] and "outside the field" in session.notes[0][2]
    assert ("set_endpoint", "T", (10.0, 10.0)) in session.drawing.calls  # back where it was
    assert session.run.target == (10.0, 10.0) and session.plans == 0


def test_a_valid_move_cancels_a_pending_snap_back(session) -> None:
    handlers.on_move(session, ("S", (-1.0, 6.0), False), None)
    handlers.on_move(session, ("S", (1.0, 6.0), False), None)
    assert session.view_state.snap_backs == {}


def test_a_move_while_playing_plays_the_new_search(session) -> None:
    session.view_state.playing = True
    handlers.on_move(session, ("S", (5.0, 6.0), True), None)
    assert session.view_state.playing


def test_unknown_end_point_is_refused(session) -> None:
    with pytest.raises(ValueError):
        handlers.on_move(session, ("X", (1.0, 1.0), True), None)
    with pytest.raises(ValueError):
        handlers.on_place(session, "X", None)


def test_click_to_place_moves_the_armed_end_point_where_the_ray_meets_the_ground(session):
    handlers.on_click(session, ((1.0, 2.0, 10.0), (0.0, 0.0, -1.0)), "client")
    assert session.run.calls == []  # not armed: a click does nothing
    handlers.on_place(session, "T", "client")
    assert session.view_state.placing == "T" and session.titles() == ["Place T"]
    handlers.on_click(session, ((20.0, 20.0, 10.0), (1.0, 2.0, -1.0)), "client")
    assert session.run.target == pytest.approx((30.0, 40.0))
    assert session.view_state.placing is None


@pytest.mark.parametrize("ray", [((0.0, 0.0, 10.0), (0.0, 0.0, 1.0)),
                                 ((0.0, float("nan"), 10.0), (0.0, 0.0, -1.0))])
def test_a_click_that_misses_the_ground_keeps_place_armed(session, ray) -> None:
    handlers.on_place(session, "S", None)
    with pytest.raises(ValueError):
        handlers.on_click(session, ray, None)
    assert session.view_state.placing == "S" and session.run.calls == []


# ---------------------------------------------------------------- teaching tools
def test_reveal_shows_the_optima_and_redraws_the_numbers_only(session) -> None:
    teaching.on_reveal(session, True, None)
    assert session.view_state.revealed and session.panels.reveal.value is True
    assert ("set_revealed", True) in session.drawing.calls and session.marks == [True]


def test_inspect_picks_a_link_of_the_route(session) -> None:
    teaching.on_inspect(session, "V6", "client")
    assert session.view_state.inspecting == "V6" and session.marks == [True]
    teaching.on_inspect(session, "off", None)
    assert session.view_state.inspecting is None and session.panels.inspect.value == "off"
    with pytest.raises(ValueError):
        teaching.on_inspect(session, "V3", None)


def test_layers(session) -> None:
    handlers.on_layer(session, ("ants", False), None)
    assert ("set_layer", "ants", False) in session.drawing.calls
    assert session.panels.layers["ants"].value is False
    with pytest.raises(ValueError):
        handlers.on_layer(session, ("secrets", True), None)


# ---------------------------------------------------------------- the worker's rounds
class FakeRenderer:
    def __init__(self) -> None:
        self.pending: list[float] = []
        self.ticks = 0

    def waits(self, now: float, draw_hz: float, stats_hz: float) -> list[float]:
        return list(self.pending)

    def tick(self, draw_hz: float, stats_hz: float) -> None:
        self.ticks += 1


def worker_for(session: FakeSession) -> Any:
    from viewer.requests import RequestQueue
    from viewer.worker import Worker

    session.renderer = FakeRenderer()
    session.queue = RequestQueue()
    return Worker(session)


def test_a_paused_and_drawn_session_sleeps_until_woken(session) -> None:
    worker = worker_for(session)
    assert worker.timeout() is None  # the condition's wait without a timeout: no CPU
    session.renderer.pending = [0.03]
    assert worker.timeout() == pytest.approx(0.03)
    session.renderer.pending = [-1.0]  # overdue: at once, never a negative wait
    assert worker.timeout() == 0.0


def test_a_playing_session_wakes_for_its_next_step(session) -> None:
    worker = worker_for(session)
    session.view_state.playing = True
    session.pacer.stepped(0.25)
    assert worker.timeout() == pytest.approx(0.25)


def test_a_due_snap_back_puts_the_end_point_back(session) -> None:
    import time

    worker = worker_for(session)
    session.view_state.snap_backs["S"] = (time.monotonic() - 0.01, "client")
    session.view_state.snap_backs["T"] = (time.monotonic() + 60.0, "client")
    assert worker.timeout() == 0.0
    worker.tick()
    assert list(session.view_state.snap_backs) == ["T"]  # T is not due yet
    assert session.titles() == ["Invalid start S"] and session.renderer.ticks == 1
    assert ("set_endpoint", "S", (0.0, 0.0)) in session.drawing.calls


def test_playing_steps_while_due_and_pauses_at_the_end(session) -> None:
    worker = worker_for(session)
    run = session.run
    run.ends_at = 13
    session.view_state.playing = True
    session.view_state.unlimited = True  # interval 0: every step is due at once
    worker.play(batch_end=float("inf"))
    assert run.calls == ["advance"] * 3 and run.phase is Phase.DONE
    assert not session.view_state.playing and session.rate.per_second() == 3.0


def test_a_waiting_request_ends_the_batch_after_one_step(session) -> None:
    worker = worker_for(session)
    session.view_state.playing = True
    session.view_state.unlimited = True
    session.queue.put("pause")
    worker.play(batch_end=float("inf"))
    assert session.run.calls == ["advance"] and session.view_state.playing


def test_slow_speeds_walk_the_ants_within_the_iteration(session) -> None:
    worker = worker_for(session)
    session.view_state.playing = True
    session.view_state.speed = 2.0
    worker.play(batch_end=float("inf"))  # one step, then the next is half a second away
    assert session.run.calls == ["advance"]
    walk = session.view_state.walk
    assert walk is not None and walk[1] == pytest.approx(0.75 * 0.5)
    assert walk[2] is session.run.snapshot
