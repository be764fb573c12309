"""The Edit tab: draw, select, move and delete obstacles, undo/redo, robot radius, random
scenes, save/download/upload.

Like every panel, its callbacks only record a request for the session's worker with the
callbacks it is given (:mod:`viewer.edit.handlers` and :mod:`viewer.edit.files` serve them);
writes made by the worker itself do not come back.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import viser

from planner.scene.edit import MAX_DRAWN_VERTICES
from viewer.edit import keys as edit_keys
from viewer.edit.uploads import Uploads

if TYPE_CHECKING:  # the callback types the session hands in (viewer.requests sits above)
    from viewer.requests import Press, Record

RANDOM_OBSTACLES = (3, 40, 12)
"""Range and default of the Random button's obstacle count."""

WHAT = {"close": "finish the polygon being drawn", "cancel": "drop the polygon being drawn",
        "delete": "remove the selected obstacle", "undo": "take back the last edit",
        "redo": "make the undone edit again"}
"""What the buttons with keys do (their hints, the command palette's descriptions)."""


class EditPanel:
    """Handles of the Edit tab's controls (built inside the tab's context)."""

    def __init__(self, gui: Any, record: Record, press: Press) -> None:
        self.gui = gui
        self.record = record
        self.press = press
        gui.add_markdown("Turn on **edit mode**, then drag an obstacle to move it, or click "
                         "it to select it and click one of its corners to move that corner "
                         "with its gizmo; **Shift+click** deletes one. **Draw obstacle**: "
                         "click its corners on the ground, then click the first corner, "
                         "double-click, or *Close polygon*.")
        self.mode = gui.add_checkbox("edit mode (click to select)", False,
                                     hint="clicks on the field select obstacles and corners")
        self.draw = gui.add_button("Draw obstacle", icon=viser.Icon.POLYGON, color="orange",
                                   hint=f"click up to {MAX_DRAWN_VERTICES} corners on the "
                                        "ground")
        self.close = gui.add_button("Close polygon", icon=viser.Icon.CHECK, disabled=True,
                                    hint=edit_keys.hint("close", WHAT["close"]))
        self.cancel = gui.add_button("Cancel drawing", icon=viser.Icon.X, disabled=True,
                                     hint=edit_keys.hint("cancel", WHAT["cancel"]))
        self.delete = gui.add_button("Delete selected", icon=viser.Icon.TRASH, color="red",
                                     disabled=True, hint=edit_keys.hint("delete", WHAT["delete"]))
        self.undo = gui.add_button("Undo", icon=viser.Icon.ARROW_BACK_UP, disabled=True,
                                   hint=edit_keys.hint("undo", WHAT["undo"]))
        self.redo = gui.add_button("Redo", icon=viser.Icon.ARROW_FORWARD_UP, disabled=True,
                                   hint=edit_keys.hint("redo", WHAT["redo"]))
        buttons = {b: getattr(self, b) for b in WHAT}
        self.help = gui.add_markdown(
            edit_keys.help_markdown({b: h.label for b, h in buttons.items()}))
        self.keys = edit_keys.add_commands(gui, buttons, WHAT, self._key)
        self.status = gui.add_markdown("")
        with gui.add_folder("Robot radius"):
            self.radius = gui.add_slider(
                "robot radius R", 0.0, 10.0, 0.1, 0.0,
                hint="plan for a round robot: obstacles grow by R (drawn translucent), walls "
                     "move in by R")
        with gui.add_folder("Random scene", expand_by_default=False):
            lo, hi, n = RANDOM_OBSTACLES
            self.random_n = gui.add_slider("obstacles", lo, hi, 1, n)
            self.random_seed = gui.add_number("seed", 1, min=0, max=2**31 - 1, step=1,
                                              hint="same seed, same scene")
            self.random = gui.add_button("Random", icon=viser.Icon.DICE,
                                         hint="a new random scene (the seed then moves on)")
        with gui.add_folder("Save and load"):
            self.name = gui.add_text("name", "", hint="letters, digits, space, _ . + -")
            self.save_as = gui.add_button("Save as", icon=viser.Icon.DEVICE_FLOPPY,
                                          hint="keep this scene in your scene directory "
                                               "(listed in the scene picker as user/<name>)")
            self.download = gui.add_button("Download scene", icon=viser.Icon.DOWNLOAD,
                                           hint="this scene as a scene file")
            self.upload = gui.add_upload_button(
                "Upload scene or map", icon=viser.Icon.UPLOAD,
                hint="a scene file (.json, .geojson, .wkt), or a ROS map: one .zip of its "
                     ".yaml and image, or the .yaml and the image one after the other")
            self.uploads = Uploads()
            self.restore = gui.add_button("Reopen my last autosave", icon=viser.Icon.HISTORY,
                                          hint="the newest autosaved edit (also in the scene "
                                               "picker as user/autosave-...)")
            self.where = gui.add_markdown("")
        self._wire()

    def _wire(self) -> None:
        for handle, kind in ((self.draw, "draw"), (self.close, "close"),
                             (self.cancel, "cancel"), (self.delete, "delete"),
                             (self.undo, "undo"), (self.redo, "redo"),
                             (self.download, "download"), (self.restore, "restore"),
                             (self.random, "random")):
            handle.on_click(self._simple(kind))
        self.save_as.on_click(self._read(self.name, "save_as"))
        self.mode.on_update(self._value("edit_mode"))
        self.upload.on_upload(self._upload)
        self.radius.on_update(self._value("radius"))

    def _simple(self, kind: str) -> Callable[[Any], None]:
        def cb(event: Any) -> None:
            self.record(kind, None, event.client)
        return cb

    def _key(self, kind: str) -> Callable[[Any], None]:
        def cb(event: Any) -> None:  # the button's request; a held key's repeats merge
            self.press(kind, event.client)
        return cb

    def _value(self, kind: str) -> Callable[[Any], None]:
        def cb(event: Any) -> None:
            self.record(kind, event.target.value, event.client)
        return cb

    def _upload(self, event: Any) -> None:
        # the file waits in self.uploads: two quick uploads (a map's YAML, then its image)
        # would otherwise coalesce into one request and the first be lost
        self.uploads.put(event.target.value, event.client)
        self.record("upload", None, event.client)

    def _read(self, field: Any, kind: str) -> Callable[[Any], None]:
        def cb(event: Any) -> None:
            self.record(kind, field.value, event.client)
        return cb

    # Writes from the worker.
    def show_state(self, *, drawing: bool, selected: bool, can_undo: bool,
                   can_redo: bool) -> None:
        """Enable what can be done now: the buttons and their keys."""
        enabled = {"close": drawing, "cancel": drawing, "delete": selected, "undo": can_undo,
                   "redo": can_redo}
        for kind, on in enabled.items():
            handle = getattr(self, kind)
            if handle.disabled == on:
                handle.disabled = not on
        for k in edit_keys.SHORTCUTS:
            command = self.keys[k.name]
            if command.disabled == enabled[k.button]:
                command.disabled = not enabled[k.button]

    def show_radius(self, radius: float, extent: float) -> None:
        """The slider's range follows the field (0 .. 5 % of its size) and shows ``radius``."""
        hi = float(f"{0.05 * extent:.3g}")
        step = float(f"{hi / 200:.2g}")
        if self.radius.max != hi:
            self.radius.max = hi
            self.radius.step = step
        shown = min(float(radius), hi)
        if self.radius.value != shown:
            self.radius.value = shown
