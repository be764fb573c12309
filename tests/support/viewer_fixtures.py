"""A browser stand-in for viewer tests: a real websocket client speaking viser's protocol.

Why not only the server-side API: what a browser sends arrives as msgpack messages on viser's
event loop and reaches our callbacks through viser's thread pool; driving the app through the
socket tests that whole path (types cast by viser, owner-scoped gizmo dispatch, per-client
notifications) without a browser.

Wire format (viser 1.1.x, ``viser/infra/_infra.py``): client -> server is one msgpack map with
a ``type`` key per websocket message; server -> client is a window of messages:
``[u64 msgpack size][u64 zstd size][zstd(msgpack {"messages": [...], ...})][binary buffers]``.
The first ``ViewerCameraMessage`` registers the client and fires ``on_client_connect``.
"""

from __future__ import annotations

import threading
import time
import uuid
from collections.abc import Callable
from typing import Any

import msgspec
import viser
import websockets.sync.client
import zstandard

# A shared 2-core machine under load runs the server 5 - 10 x slower than an idle one: waits
# are generous (a condition that holds returns at once; only a failing test waits this long).
WAIT_SCALE = 3.0


def wait_for(cond: Callable[[], Any], timeout: float = 30.0, interval: float = 0.01,
             describe: Callable[[], Any] | None = None) -> Any:
    """Poll ``cond`` until it returns something truthy; raise AssertionError on timeout
    (``timeout`` x WAIT_SCALE), with what ``describe()`` says about the state then."""
    timeout *= WAIT_SCALE
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = cond()
        if value:
            return value
        time.sleep(interval)
    state = "" if describe is None else f": {describe()}"
    raise AssertionError(f"timed out after {timeout} s waiting for {cond}{state}")


class FakeBrowser:
    """Connects to a viser server, registers as a client, records every message it receives."""

    def __init__(self, port: int, width: int = 1280, height: int = 800) -> None:
        self.ws = websockets.sync.client.connect(
            f"ws://127.0.0.1:{port}", subprotocols=[f"viser-v{viser.__version__}"],
            max_size=None, open_timeout=10)
        self.messages: list[dict[str, Any]] = []
        self._lock = threading.Lock()
        self._dctx = zstandard.ZstdDecompressor()
        self.closed = threading.Event()
        self.bytes_received = 0
        self.windows_received = 0  # websocket messages (viser sends one per ~1/60 s window)
        self.error: BaseException | None = None
        self.reader_tid: int | None = None  # native id, to tell its CPU time from the server's
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self.send("ViewerCameraMessage", wxyz=(1.0, 0.0, 0.0, 0.0), position=(100.0, -100.0, 200.0),
                  fov=0.9, near=0.1, far=5000.0, image_height=height, image_width=width,
                  look_at=(100.0, 100.0, 0.0), up_direction=(0.0, 0.0, 1.0))

    def _read(self) -> None:
        self.reader_tid = threading.get_native_id()
        try:
            while True:
                raw = self.ws.recv()
                if not isinstance(raw, bytes) or len(raw) < 16:
                    continue
                self.bytes_received += len(raw)
                self.windows_received += 1
                size = int.from_bytes(raw[0:8], "little")
                csize = int.from_bytes(raw[8:16], "little")
                inner = self._dctx.decompress(raw[16:16 + csize], max_output_size=size)
                window = msgspec.msgpack.decode(inner)
                with self._lock:
                    self.messages.extend(window.get("messages", ()))
        except Exception as exc:  # a closed socket ends the reader; anything else is kept
            self.error = exc
        finally:
            self.closed.set()

    def send(self, type_name: str, **fields: Any) -> None:
        """Send one client -> server message."""
        self.ws.send(msgspec.msgpack.encode({"type": type_name, **fields}))

    def of_type(self, type_name: str) -> list[dict[str, Any]]:
        """Received messages of one type, oldest first."""
        with self._lock:
            return [m for m in self.messages if m.get("type") == type_name]

    def notifications(self) -> list[str]:
        """Titles of the notifications this client was sent."""
        return [str((m.get("props") or {}).get("title", ""))
                for m in self.of_type("NotificationShowMessage")]

    def gui_uuid(self, label: str, kind: str = "") -> str:
        """The uuid of the GUI element created with this label (for a server in another
        process, whose handles the test cannot reach); ``kind`` narrows by message type."""
        with self._lock:
            for m in self.messages:
                t = str(m.get("type", ""))
                if (t.startswith("Gui") and kind in t
                        and (m.get("props") or {}).get("label") == label):
                    return str(m["uuid"])
        raise KeyError(f"no GUI element labelled {label!r}")

    def has_node(self, name: str) -> bool:
        """True once a scene node of this name was created."""
        with self._lock:
            return any(m.get("name") == name for m in self.messages)

    def gui_sent(self, handle: Any) -> bool:
        """True once this browser was sent the GUI element of ``handle``."""
        uuid = handle._impl.uuid  # the element's id as the client knows it (viser keeps it there)
        with self._lock:
            return any(m.get("uuid") == uuid and str(m.get("type", "")).startswith("Gui")
                       for m in self.messages)

    def download(self, start: dict[str, Any]) -> bytes | None:
        """The file of a ``FileTransferStartDownload`` once all its parts are here, else None."""
        parts = [m for m in self.of_type("FileTransferPart")
                 if m.get("transfer_uuid") == start["transfer_uuid"]]
        data = b"".join(m["content"] for m in sorted(parts, key=lambda m: m["part_index"]))
        return data if len(data) == start["size_bytes"] else None

    def send_value(self, uuid: str, value: Any) -> None:
        """Change a GUI input by uuid."""
        self.send("GuiUpdateMessage", uuid=uuid, updates={"value": value})

    # GUI and gizmo interaction, as the web client does it.
    def set_value(self, handle: Any, value: Any) -> None:
        """Change a GUI input (slider, checkbox, dropdown, number)."""
        self.send("GuiUpdateMessage", uuid=handle._impl.uuid, updates={"value": value})

    def click(self, handle: Any) -> None:
        """Click a GUI button."""
        self.send("GuiUpdateMessage", uuid=handle._impl.uuid, updates={"value": True})

    def trigger(self, command: Any) -> None:
        """Trigger a command (a hotkey press or a command palette pick): the web client sends
        its uuid, nothing else (``CommandPalette.tsx``)."""
        self.send("CommandTriggerMessage", uuid=command._impl.uuid)

    def drag(self, gizmo_name: str, positions: list[tuple[float, float]], owner: str,
             end: bool = True) -> None:
        """Drag a transform gizmo through ``positions`` (z = 0), optionally releasing it."""
        self.send("TransformControlsDragStartMessage", name=gizmo_name, owner=owner)
        for x, y in positions:
            self.send("TransformControlsUpdateMessage", name=gizmo_name,
                      wxyz=(1.0, 0.0, 0.0, 0.0), position=(float(x), float(y), 0.0), owner=owner)
        if end:
            self.send("TransformControlsDragEndMessage", name=gizmo_name, owner=owner)

    def close(self) -> None:
        """Close the socket like a closing tab."""
        try:
            self.ws.close()
        finally:
            self.closed.wait(5)


def connect(app: Any, timeout: float = 15.0) -> tuple[FakeBrowser, Any, Any]:
    """Connect a FakeBrowser to a ViewerApp; returns (browser, session, client id).

    In per-tab mode the session is the one created for this client; in shared mode the
    shared session.
    """
    before = set(app.server.get_clients())
    browser = FakeBrowser(app.port)
    new = wait_for(lambda: set(app.server.get_clients()) - before, timeout)
    cid = next(iter(new))
    session = wait_for(lambda: app.session_for(cid), timeout)
    # the tab is ready when its S/T gizmos exist (a drag sent before the server made them is
    # dropped by viser) and the session has drawn what it was asked to
    wait_for(lambda: browser.has_node("/antlink/S") and browser.has_node("/antlink/T"), timeout)
    if hasattr(session, "wait_idle"):
        session.wait_idle(timeout)
    return browser, session, cid


def barrier(browser: FakeBrowser, session: Any, timeout: float = 30.0) -> None:
    """Return once the session has served everything ``browser`` sent before this call, and is
    idle: for tests that check that *nothing* happened (a sleep passes while messages still
    wait in the socket, viser's loop or the session's queue).

    It clicks Export and waits for the download: viser reads one socket's messages in order
    and hands their callbacks to its pool in that order; each callback only records a request,
    and the worker serves a whole batch (in ``ORDER``, Export near the end) before the next.
    So when the download arrives, every request sent before Export has been served. Export
    changes nothing (no redraw, no state); its download is the answer to this browser only.
    """
    before = len(browser.of_type("FileTransferStartDownload"))
    browser.click(session.panels.export)
    wait_for(lambda: len(browser.of_type("FileTransferStartDownload")) > before, timeout)
    assert session.wait_idle(timeout * WAIT_SCALE), "the session did not become idle"


def send_upload(browser, handle, name: str, content: bytes, parts: int = 1,
           mime: str = "application/octet-stream") -> None:
    """Send a file to an upload button as viser's web client does (start, then parts)."""
    tid = uuid.uuid4().hex
    src = handle._impl.uuid  # the button's id as the client knows it (viser keeps it there)
    size = max(1, -(-len(content) // parts))
    chunks = [content[i * size:(i + 1) * size] for i in range(parts)] if content else []
    browser.send("FileTransferStartUpload", source_component_uuid=src, transfer_uuid=tid,
                 filename=name, mime_type=mime, part_count=len(chunks),
                 size_bytes=len(content))
    for k, c in enumerate(chunks):
        browser.send("FileTransferPart", source_component_uuid=src, transfer_uuid=tid,
                     part_index=k, content=c)
