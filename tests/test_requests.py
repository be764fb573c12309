"""The request queue's coalescing of S/T moves (viewer/requests.py)."""

from __future__ import annotations

from viewer.requests import RequestQueue, latest_moves


def test_a_drag_end_wins_over_updates_recorded_after_it() -> None:
    """viser runs a drag's callbacks on a thread pool: an update may be recorded last."""
    items = [(("S", (20.0, 120.0), False), "c"), (("S", (20.0, 100.0), True), "c"),
             (("S", (20.0, 150.0), False), "c"), (("T", (1.0, 2.0), False), "c")]
    out = dict((v[0], v) for v, _ in latest_moves(items))
    assert out["S"] == ("S", (20.0, 100.0), True)
    assert out["T"] == ("T", (1.0, 2.0), False)


def test_without_an_end_the_latest_update_wins() -> None:
    items = [(("S", (1.0, 1.0), False), None), (("S", (2.0, 2.0), False), None)]
    assert latest_moves(items) == [(("S", (2.0, 2.0), False), None)]


def test_forged_move_values_do_not_break_coalescing() -> None:
    items = [((), None), (None, None), (("S",), None), (("S", (1.0, 1.0), True), None)]
    # the unreadable ones share one "?" slot (the latest of them), the real move is kept
    assert latest_moves(items) == [(("S",), None), (("S", (1.0, 1.0), True), None)]


def test_queue_serves_the_final_move() -> None:
    q = RequestQueue()
    q.put("move", ("T", (5.0, 5.0), True), "a")
    q.put("move", ("T", (4.0, 4.0), False), "a")
    with q.cond:
        served = q.take()
    assert served == [("move", ("T", (5.0, 5.0), True), "a")]


def test_once_records_a_kind_only_while_none_waits() -> None:
    """A held key's repeats (``once``) merge while one waits; the next counts once it is taken;
    plain requests of a list kind still accumulate."""
    q = RequestQueue()
    for _ in range(30):
        q.put("undo", None, "a", once=True)
    q.put("redo", None, "a", once=True)
    with q.cond:
        assert q.take() == [("undo", None, "a"), ("redo", None, "a")]
    q.put("undo", None, "a", once=True)
    q.put("undo", None, "b")
    q.put("undo", None, "a", once=True)
    with q.cond:
        assert q.take() == [("undo", None, "a"), ("undo", None, "b")]
