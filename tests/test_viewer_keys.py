"""The Edit tab's keyboard shortcuts through a real server and a websocket "browser".

A key press reaches the server as viser's ``CommandTriggerMessage`` (the web client binds the
hotkeys of the commands it was sent and sends the uuid of the one pressed), so triggering the
command is what a browser does when its key is pressed. Covered: every key does what its
button does, the commands' ``disabled`` flags follow the buttons' (as the browser sees them),
triggers in the wrong state change nothing, and each tab's commands are its own.
"""

from __future__ import annotations

import logging

import pytest

from planner.formats.load import load_scene
from tests.support.viewer_fixtures import connect, wait_for
from tests.test_viewer_edit import SQUARE, draw, ground_click, n_obstacles, select, settle
from viewer.edit.keys import SHORTCUTS

pytestmark = pytest.mark.filterwarnings("ignore:Queued a .* on a closed connection:UserWarning")

TRIANGLE = [(90.0, 90.0), (110.0, 90.0), (100.0, 105.0)]


def seen_disabled(browser, command) -> bool:
    """The command's ``disabled`` flag as the browser has it (registration, then updates)."""
    uuid = command._impl.uuid
    state = None
    with browser._lock:
        for m in browser.messages:
            if m.get("uuid") != uuid:
                continue
            if m.get("type") == "RegisterCommandMessage":
                state = bool(m["props"]["disabled"])
            elif m.get("type") == "CommandUpdateMessage" and "disabled" in m["updates"]:
                state = bool(m["updates"]["disabled"])
    assert state is not None, f"{command.label}: never registered with this browser"
    return state


def in_step(browser, s) -> None:
    """Every key is enabled exactly when its button is, on the server and in the browser."""
    panel = s.panels.edit
    for k in SHORTCUTS:
        button, command = getattr(panel, k.button), panel.keys[k.name]
        assert command.disabled == button.disabled, k.name
        wait_for(lambda c=command, b=button: seen_disabled(browser, c) == b.disabled)


def start_drawing(browser, s, corners) -> None:
    browser.click(s.panels.edit.draw)
    wait_for(lambda: s.editor.draft == [])
    for x, y in corners:
        ground_click(browser, x, y)
    wait_for(lambda: len(s.editor.draft or ()) == len(corners))
    settle(s)


def press(browser, s, command, obstacles: int) -> None:
    """Press a key and wait until the scene has ``obstacles`` obstacles and all is drawn."""
    browser.trigger(command)
    wait_for(lambda: n_obstacles(s) == obstacles)
    settle(s)


def test_commands_registered_with_their_keys(tab):
    browser, s, _ = tab
    settle(s)
    sent = {m["uuid"]: m["props"] for m in browser.of_type("RegisterCommandMessage")}
    for k in SHORTCUTS:
        command = s.panels.edit.keys[k.name]
        props = sent[command._impl.uuid]
        assert (props["hotkey"], props["modifier"]) == (k.key, k.modifier)
        assert props["label"] == getattr(s.panels.edit, k.button).label
        assert props["disabled"]  # nothing drawn, selected or done yet
    # the help texts name the keys
    assert "**Esc**" in s.panels.edit.help.content
    assert "Ctrl+Shift+Z" in s.panels.edit.redo.hint and "Esc" in s.panels.edit.cancel.hint
    in_step(browser, s)


def test_every_key_does_what_its_button_does(tab):
    browser, s, _ = tab
    settle(s)
    keys = s.panels.edit.keys
    paper = load_scene("paper").to_dict()["obstacles"]
    # Enter closes the polygon being drawn
    start_drawing(browser, s, TRIANGLE)
    in_step(browser, s)
    assert not keys["Enter"].disabled and not keys["Esc"].disabled
    press(browser, s, keys["Enter"], 5)
    assert s.editor.draft is None
    in_step(browser, s)
    # Esc drops the polygon being drawn; the scene stays
    start_drawing(browser, s, [(20.0, 60.0), (30.0, 60.0)])
    assert len(s.editor.view.draft_points.points) == 2
    browser.trigger(keys["Esc"])
    wait_for(lambda: s.editor.draft is None)
    settle(s)
    assert len(s.editor.view.draft_points.points) == 0 and n_obstacles(s) == 5
    assert "cancelled" in s.panels.edit.status.content
    in_step(browser, s)
    # Ctrl+Z undoes, Ctrl+Shift+Z and Ctrl+Y redo
    press(browser, s, keys["Ctrl+Z"], 4)
    assert s.scene.to_dict()["obstacles"] == paper
    in_step(browser, s)
    assert keys["Ctrl+Z"].disabled and not keys["Ctrl+Y"].disabled
    press(browser, s, keys["Ctrl+Shift+Z"], 5)
    press(browser, s, keys["Ctrl+Z"], 4)
    press(browser, s, keys["Ctrl+Y"], 5)
    in_step(browser, s)
    edited = s.scene.to_dict()["obstacles"]
    # Delete and Backspace delete the selected obstacle
    for name, xy, i in (("Delete", (140.0, 55.0), 3), ("Backspace", (60.0, 140.0), 0)):
        select(browser, s, xy, (i, None))  # obstacle 4 (a triangle), then obstacle 1
        in_step(browser, s)
        press(browser, s, keys[name], n_obstacles(s) - 1)
        assert s.editor.selected is None
        in_step(browser, s)
    # and two undos bring both back (one at a time: a press while the previous one still
    # waits merges with it, as a held key's repeats do)
    press(browser, s, keys["Ctrl+Z"], 4)
    press(browser, s, keys["Ctrl+Z"], 5)
    assert s.scene.to_dict()["obstacles"] == edited


def test_triggers_in_the_wrong_state_change_nothing(tab, caplog):
    """Nothing drawn, selected or to undo: a disabled key is dropped by viser; one whose flag
    is stale (forced on here, as a trigger overtaking the worker would find it) is refused by
    the editor like its button; the session lives on."""
    browser, s, _ = tab
    settle(s)
    keys = s.panels.edit.keys
    before = s.scene.to_dict()
    with caplog.at_level(logging.WARNING):
        for command in keys.values():
            browser.trigger(command)
        browser.send("CommandTriggerMessage", uuid="no-such-command")
        browser.click(s.panels.edit.draw)  # served after the triggers
        wait_for(lambda: s.editor.draft == [])
        browser.click(s.panels.edit.cancel)
        wait_for(lambda: s.editor.draft is None)
        settle(s)
        assert browser.notifications().count("Not possible") == 0  # viser dropped them all
        assert "Refused" not in browser.notifications()
        for command in keys.values():
            command.disabled = False  # stale: the state says otherwise
        for command in keys.values():
            browser.trigger(command)
        # refused in the buttons' words (Delete and Backspace may coalesce into one request)
        for kind in ("close", "delete", "undo", "redo"):
            wait_for(lambda kind=kind: any(f"refused {kind}" in r.getMessage()
                                           for r in caplog.records))
        settle(s)  # the notifications are on their way (viser sends them in its next window)
        wait_for(lambda: {"Not possible", "Refused"} <= set(browser.notifications()))
    assert s.alive and s.errors == 0
    assert s.scene.to_dict() == before and s.editor.draft is None
    assert s.editor.selected is None and not s.editor.stack.can_undo
    assert not any(r.exc_info for r in caplog.records)
    assert all("\n" not in r.getMessage() for r in caplog.records)
    # the next state change puts the flags back in step, and the keys still work
    draw(browser, s, SQUARE)
    in_step(browser, s)
    browser.trigger(keys["Ctrl+Z"])
    wait_for(lambda: n_obstacles(s) == 4)


def test_a_tab_cannot_press_another_tabs_keys(app):
    b1, s1, _ = connect(app)
    b2, s2, _ = connect(app)
    try:
        settle(s1)
        draw(b1, s1, SQUARE)
        undo1 = s1.panels.edit.keys["Ctrl+Z"]
        assert not undo1.disabled
        mine = {m["uuid"] for m in b2.of_type("RegisterCommandMessage")}
        assert undo1._impl.uuid not in mine  # registered for tab 1 only
        assert s2.panels.edit.keys["Ctrl+Z"]._impl.uuid in mine
        b2.trigger(undo1)
        b2.click(s2.panels.edit.draw)  # served after the forged trigger
        wait_for(lambda: s2.editor.draft == [])
        settle(s1)
        assert n_obstacles(s1) == 5 and s1.editor.stack.can_undo
        b1.trigger(undo1)
        wait_for(lambda: n_obstacles(s1) == 4)
        assert s1.alive and s2.alive and s1.errors == s2.errors == 0
    finally:
        b1.close()
        b2.close()


def test_shared_session_keys_for_every_tab(tmp_path):
    """--shared: the commands are server-wide; a tab that comes later gets them too."""
    from viewer.app import start_server

    app = start_server("paper", port=0, shared=True, scenes_dir=tmp_path)
    try:
        b1, s, _ = connect(app)
        settle(s)
        draw(b1, s, SQUARE)
        b2, s2, _ = connect(app)
        assert s2 is s
        undo = s.panels.edit.keys["Ctrl+Z"]
        assert not seen_disabled(b2, undo)  # registered and enabled for the late tab
        b2.trigger(undo)
        wait_for(lambda: n_obstacles(s) == 4)
        settle(s)
        wait_for(lambda: seen_disabled(b1, undo) and seen_disabled(b2, undo))
        b1.close()
        b2.close()
    finally:
        app.stop()


def test_a_held_key_does_not_pile_up(tab):
    """A held Ctrl+Z repeats ~30 times a second: the repeats merge while one waits, so it
    stops when the edits run out with at most one "nothing to undo" (not one per repeat)."""
    browser, s, _ = tab
    settle(s)
    draw(browser, s, SQUARE)
    draw(browser, s, TRIANGLE[:2] + [(100.0, 80.0)], close="button")
    assert s.editor.stack.depth == 2
    undo = s.panels.edit.keys["Ctrl+Z"]
    for _ in range(30):
        browser.trigger(undo)
    wait_for(lambda: s.editor.stack.depth < 2)
    settle(s)
    assert browser.notifications().count("Refused") <= 1
    assert s.alive and s.errors == 0
