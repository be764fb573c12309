"""The viser server of ``antlink serve``: sessions per tab (default) or one shared session.

``planner/cli/main.py`` calls :func:`run_server` (blocking, prints the URL, returns an exit code);
tests and benchmarks use :func:`start_server` (non-blocking, any port) and
:meth:`ViewerApp.stop`.

Per-tab mode draws into ``client.scene``/``client.gui`` (client-scoped nodes: a student's S, T,
parameters and colony are theirs alone) and ends the session when the tab closes. Shared mode
draws into ``server.scene``/``server.gui``, so every tab sees and drives the same session;
camera presets and notifications stay per browser.
"""

from __future__ import annotations

import ctypes
import errno
import gc
import logging
import socket
import sys
import threading
import time
import warnings
from pathlib import Path
from typing import Any

import viser

from planner.formats.load import load_scene
from planner.formats.userscenes import UserScenes
from planner.scene.errors import SceneError
from planner.scene.model import Scene
from viewer.draw.camera import camera_preset, set_view
from viewer.session import Session

log = logging.getLogger("antlink.viewer")

LOOPBACK = frozenset({"127.0.0.1", "localhost", "::1"})


class ViewerApp:
    """A running viewer: the viser server and its sessions.

    Attributes:
        server: the ``viser.ViserServer``.
        port: the port actually bound (the one asked for, or the OS's pick for 0).
        shared: one session for every tab when True.
        sessions: live sessions by client id (per-tab mode).
        shared_session: the session of shared mode (None otherwise).
        store: the user scene directory (autosaves, Save as, uploads).
    """

    def __init__(self, scene: Scene, host: str = "127.0.0.1", port: int = 0,
                 shared: bool = False, verbose: bool = False,
                 start: tuple[float, float] | None = None,
                 target: tuple[float, float] | None = None,
                 scenes_dir: str | Path | None = None) -> None:
        if start is not None or target is not None:  # checked here: SceneError, one line
            scene = scene.with_endpoints(start if start is not None else scene.start,
                                         target if target is not None else scene.target)
        self.scene = scene
        self.shared = shared
        self.host = host
        self.store = UserScenes(scenes_dir)
        self._lock = threading.Lock()
        self.sessions: dict[int, Session] = {}
        self.shared_session: Session | None = None
        self.closed_sessions = 0
        problem = bind_error(host) or port_error(host, port)
        if problem:  # viser would hang on an address that is not this machine's
            raise OSError(problem)
        quiet_browser_errors()
        self.server = viser.ViserServer(host=host, port=port, verbose=verbose)
        self.port = int(self.server.get_port())
        if port and self.port != port:
            # Taken between the check and viser's bind, viser moved on to the next port:
            # the user asked for this one (a bookmark, a firewall rule), so refuse instead.
            self.server.stop()
            raise OSError(port_in_use(host, port))
        self.server.gui.configure_theme(show_share_button=False, control_width="medium",
                                        titlebar_content=None)
        self.server.scene.world_axes.visible = False
        pos, look, fov, near, far = camera_preset(scene.bounds, "3D")
        cam = self.server.initial_camera
        cam.up = (0.0, 0.0, 1.0)
        cam.position = pos
        cam.look_at = look
        cam.fov = fov
        cam.near = near
        cam.far = far
        if shared:
            self.shared_session = Session(
                self.server.scene, self.server.gui, scene,
                clients=lambda: list(self.server.get_clients().values()),
                atomic=self.server.atomic, name="shared", shared=True,
                store=self.store).start()
        self.server.on_client_connect(self._on_connect)
        self.server.on_client_disconnect(self._on_disconnect)
        # Everything imported and built so far (~100k objects: modules, viser, numpy) lives as
        # long as the server, but every full pass of the cyclic collector scans it again: a
        # 40-45 ms pause that hit one forest edit in five. Frozen, a full pass costs 1-5 ms.
        # (Not collected first: that costs ~50 ms per server; stop() unfreezes.)
        gc.freeze()

    @property
    def url(self) -> str:
        """The address to open in a browser."""
        host = "127.0.0.1" if self.host in ("0.0.0.0", "") else self.host
        if ":" in host:
            host = f"[{host}]"
        return f"http://{host}:{self.port}"

    def session_for(self, client_id: int) -> Session | None:
        """The session a client sees (the shared one in shared mode)."""
        if self.shared_session is not None:
            return self.shared_session
        with self._lock:
            return self.sessions.get(client_id)

    def _on_connect(self, client: Any) -> None:
        try:
            set_view(client, self.scene.bounds if self.shared_session is None
                     else self.shared_session.scene.bounds, "3D")
            if self.shared_session is not None:
                return
            session = Session(client.scene, client.gui, self.scene,
                              clients=lambda: [client], atomic=client.atomic,
                              name=f"client-{client.client_id}", store=self.store)
            with self._lock:
                self.sessions[client.client_id] = session
            session.start()
            if client.client_id not in self.server.get_clients():
                # The tab closed while its session was being built: the disconnect callback
                # found nothing to end, so end it here.
                self._on_disconnect(client)
        except Exception as exc:
            log.exception("setting up client %s failed", getattr(client, "client_id", "?"))
            try:
                client.add_notification("Viewer error", f"could not start a session: {exc}",
                                        color="red")
            except Exception:
                pass

    def _on_disconnect(self, client: Any) -> None:
        with self._lock:
            session = self.sessions.pop(client.client_id, None)
        if session is not None:
            session.close()
            self.closed_sessions += 1
            release_memory()
        elif self.shared_session is not None and not self.server.get_clients():
            self.shared_session.request("pause")  # nobody watching: stop burning CPU

    def stop(self) -> None:
        """Stop every session and the server."""
        with self._lock:
            sessions = list(self.sessions.values())
            self.sessions.clear()
        if self.shared_session is not None:
            sessions.append(self.shared_session)
        for s in sessions:
            s.close()
        self.server.stop()
        gc.unfreeze()  # what was frozen at the start can be collected again


def host_warning(host: str) -> str | None:
    """The warning to print for a non-loopback address (None for loopback)."""
    if host in LOOPBACK:
        return None
    what = "every network interface" if host in ("0.0.0.0", "::", "") else host
    return (f"WARNING: listening on {what}: anyone who can reach this machine can use the "
            "viewer (no authentication). Use --host 127.0.0.1 to keep it local.")


class OneLine(logging.Filter):
    """Log what a browser's malformed message makes viser's event loop raise in one line.

    viser casts a GUI value to the control's type on its event loop (``int("many")``) and
    drops a connection that sends bytes that are not msgpack; asyncio and websockets then log
    the exception with a traceback. Nothing is broken (the server serves on), so it becomes a
    one-line warning.
    """

    def filter(self, record: logging.LogRecord) -> bool:
        exc = record.exc_info[1] if record.exc_info else None
        if exc is None and "exception" in getattr(record, "__dict__", {}):
            exc = record.__dict__.get("exception")
        context = getattr(record, "args", None)
        if exc is None and isinstance(context, dict):
            exc = context.get("exception")
        if exc is not None:
            first = record.getMessage().splitlines()[0] if record.msg else ""
            record.msg = "viser: %s (%s: %s)"
            record.args = (first[:80], type(exc).__name__, str(exc)[:200])
            record.exc_info = None
            record.exc_text = None
            record.levelno, record.levelname = logging.WARNING, "WARNING"
        return True


def quiet_browser_errors() -> None:
    """Install :class:`OneLine` on the loggers viser's loop reports through (idempotent)."""
    for name in ("asyncio", "websockets.server", "websockets"):
        logger = logging.getLogger(name)
        if not any(isinstance(f, OneLine) for f in logger.filters):
            logger.addFilter(OneLine())
    # The last frame of a tab that just closed is queued on a closed connection: expected.
    warnings.filterwarnings("ignore", message="Queued a .* on a closed connection")


def release_memory() -> None:
    """Give a closed session's memory back to the operating system.

    Dropping the last reference frees the arrays, but glibc keeps freed blocks of the worker
    threads' arenas (and large blocks below its adaptive mmap threshold) for reuse, so the
    process's resident size would stay at the closed tab's peak. ``malloc_trim`` returns them.
    """
    gc.collect()
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):  # not glibc: nothing to trim
        pass


def bind_error(host: str) -> str | None:
    """Why ``host`` cannot be listened on (None if it can).

    viser retries the next port on *any* bind error and never returns when the address itself
    is not one of this machine's (it tries 1000 ports, then waits forever), so the address is
    tried here first with a throw-away socket on an OS-chosen port.
    """
    try:
        infos = socket.getaddrinfo(host or None, 0, type=socket.SOCK_STREAM,
                                   flags=socket.AI_PASSIVE)
    except (socket.gaierror, UnicodeError, ValueError) as exc:
        return f"cannot resolve host {host!r}: {exc}"
    last = "no address"
    for family, kind, proto, _, addr in infos:
        try:
            with socket.socket(family, kind, proto) as sock:
                sock.bind(addr)
            return None
        except OSError as exc:
            last = exc.strerror or str(exc)
    return f"cannot listen on {host}: {last}"


def port_in_use(host: str, port: int) -> str:
    """The one line for a port that is taken."""
    return (f"port {port} on {host or 'every interface'} is in use; give --port N or --port 0 "
            f"for any free port")


def port_error(host: str, port: int) -> str | None:
    """Why ``port`` on ``host`` cannot be listened on (None if it can, or for 0: any port).

    viser silently moves to the next port when its bind fails, so the port is tried here
    first, as asyncio's ``create_server`` will bind it: every address of ``host``, with
    ``SO_REUSEADDR`` (a port a stopped server left in TIME_WAIT is free), IPv6 sockets
    IPv6-only, an address family this machine lacks skipped.
    """
    if port == 0:
        return None
    try:
        infos = socket.getaddrinfo(host or None, port, type=socket.SOCK_STREAM,
                                   flags=socket.AI_PASSIVE)
    except (socket.gaierror, UnicodeError, ValueError, OverflowError) as exc:
        return f"cannot resolve host {host!r}: {exc}"
    for family, kind, proto, _, addr in infos:
        try:
            sock = socket.socket(family, kind, proto)
        except OSError:
            continue
        with sock:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            if family == socket.AF_INET6 and hasattr(socket, "IPPROTO_IPV6"):
                sock.setsockopt(socket.IPPROTO_IPV6, socket.IPV6_V6ONLY, 1)
            try:
                sock.bind(addr)
            except OSError as exc:
                if exc.errno == errno.EADDRNOTAVAIL:
                    continue
                if exc.errno == errno.EADDRINUSE:
                    return port_in_use(host, port)
                return f"cannot listen on {host} port {port}: {exc.strerror or exc}"
    return None


def _load(scene: Scene | str | Path) -> Scene:
    return scene if isinstance(scene, Scene) else load_scene(scene)


def start_server(scene: Scene | str | Path = "paper", host: str = "127.0.0.1", port: int = 0,
                 shared: bool = False, verbose: bool = False,
                 start: tuple[float, float] | None = None,
                 target: tuple[float, float] | None = None,
                 scenes_dir: str | Path | None = None) -> ViewerApp:
    """Start the viewer without blocking (tests, benchmarks). ``port=0`` picks a free port;
    ``scenes_dir`` None is the user's scene directory (tests pass a temporary one).

    Raises:
        SceneError: if the scene cannot be loaded, or S/T is not in free space.
        OSError: if ``host`` cannot be listened on, or ``port`` (not 0) is in use.
    """
    return ViewerApp(_load(scene), host=host, port=port, shared=shared, verbose=verbose,
                     start=start, target=target, scenes_dir=scenes_dir)


def run_server(scene: Scene | str | Path = "paper", host: str = "127.0.0.1", port: int = 8080,
               shared: bool = False, start: tuple[float, float] | None = None,
               target: tuple[float, float] | None = None,
               scenes_dir: str | Path | None = None) -> int:
    """Serve until Ctrl-C; prints the URL (the real port for ``port=0``). Returns a process
    exit code (2: bad scene or S/T, 1: cannot listen, the port busy included).

    ``antlink serve`` passes a loaded Scene (its flags applied); ``start``/``target`` move
    the end points of the scene given here.
    """
    try:
        loaded = _load(scene)
        if start is not None or target is not None:
            loaded = loaded.with_endpoints(start if start is not None else loaded.start,
                                           target if target is not None else loaded.target)
    except SceneError as exc:
        print(f"antlink serve: {exc}", file=sys.stderr)
        return 2
    problem = bind_error(host) or port_error(host, port)
    if problem:
        print(f"antlink: error: {problem}", file=sys.stderr)
        return 1
    warning = host_warning(host)
    if warning:
        print(f"antlink serve: {warning}", file=sys.stderr)
    try:
        app = ViewerApp(loaded, host=host, port=port, shared=shared, scenes_dir=scenes_dir)
    except OSError as exc:
        print(f"antlink: error: {exc}".replace("\n", " "), file=sys.stderr)
        return 1
    mode = "one shared session" if shared else "one session per browser tab"
    try:  # the URL printed inside: a Ctrl-C the moment it is read is still a clean stop
        print(f"antlink serve: scene {loaded.name!r}, {mode}; your scenes in {app.store.dir}",
              flush=True)
        print(f"antlink serve: open {app.url}  (Ctrl-C to stop)", flush=True)
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        print("antlink serve: stopping", file=sys.stderr)
    finally:
        app.stop()
    return 0
