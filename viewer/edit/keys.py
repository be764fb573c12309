"""The Edit tab's keyboard shortcuts: viser commands that press the tab's buttons.

Each shortcut is a command (``gui.add_command``) with the hotkey of one button: Esc cancels
the drawing, Enter closes it, Delete or Backspace deletes the selection, Ctrl/Cmd+Z undoes,
Ctrl/Cmd+Shift+Z or Ctrl/Cmd+Y redoes. A trigger records the button's own request, so the
editor serves a key exactly like a click, and refuses it in the same words when the state does
not allow it (a trigger can be forged, or overtake the worker); a held key's repeats do not
pile up (:meth:`~viewer.requests.RequestQueue.put` ``once``). A command is disabled whenever
its button is (:meth:`~viewer.edit.panel.EditPanel.show_state`): the browser then binds no key
for it and viser drops its triggers, so a key does nothing where its button cannot be pressed.

Scope follows the GUI the panel is built in, like its buttons: ``client.gui`` registers a
tab's commands for that tab only, ``server.gui`` (``--shared``) for every tab. The browser
(Mantine ``useHotkeys``) ignores keys typed into an input, a text area or a select, so typing a
scene name or a seed never deletes or undoes anything. The command palette (Ctrl/Cmd+K) lists
the commands with their keys.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Shortcut:
    """One key of one Edit tab button."""

    button: str
    """The :class:`~viewer.edit.panel.EditPanel` button it presses (also its request kind)."""
    key: str
    """viser's ``HotkeyKey``."""
    modifier: str | None
    """viser's ``KeyModifier`` (``"cmd/ctrl"``: Ctrl, or Cmd on a Mac); None: no modifier."""
    name: str
    """How the help texts write the key."""


SHORTCUTS: tuple[Shortcut, ...] = (
    Shortcut("cancel", "escape", None, "Esc"),
    Shortcut("close", "enter", None, "Enter"),
    Shortcut("delete", "delete", None, "Delete"),
    Shortcut("delete", "backspace", None, "Backspace"),
    Shortcut("undo", "Z", "cmd/ctrl", "Ctrl+Z"),
    Shortcut("redo", "Z", "cmd/ctrl+shift", "Ctrl+Shift+Z"),
    Shortcut("redo", "Y", "cmd/ctrl", "Ctrl+Y"),
)
"""Every shortcut, by button; the help texts list them in this order."""


def keys_of(button: str) -> str:
    """The keys of one button as the help texts write them ("Delete or Backspace")."""
    return " or ".join(k.name for k in SHORTCUTS if k.button == button)


def help_markdown(labels: dict[str, str]) -> str:
    """The Edit tab's line on the keys; ``labels`` are the buttons' labels by button."""
    seen: list[str] = []
    for k in SHORTCUTS:
        if k.button not in seen:
            seen.append(k.button)
    keys = "; ".join(f"**{keys_of(b).replace(' or ', '** or **')}**: {labels[b].lower()}"
                     for b in seen)
    return (f"**Keys** (not while typing in a text or number box; Cmd for Ctrl on a Mac): "
            f"{keys}. **Ctrl+K** lists them.")


def hint(button: str, what: str) -> str:
    """A button's hint: what it does and its keys."""
    keys = keys_of(button)
    return f"{what} ({'keys' if ' or ' in keys else 'key'}: {keys})"


def add_commands(gui: Any, buttons: dict[str, Any], what: dict[str, str],
                 request: Any) -> dict[str, Any]:
    """Register the shortcuts of ``buttons`` (handles by button) in ``gui``.

    ``what`` says what each button does (the palette's description); ``request(kind)`` returns
    a callback recording the button's request. Returns the command handles by key name
    ("Esc", "Ctrl+Z", ...), each disabled like its button now is.
    """
    out: dict[str, Any] = {}
    for k in SHORTCUTS:
        button = buttons[k.button]
        handle = gui.add_command(button.label, description=what[k.button], hotkey=k.key,
                                 modifier=k.modifier, icon=button.icon,
                                 disabled=bool(button.disabled))
        handle.on_trigger(request(k.button))
        out[k.name] = handle
    return out
