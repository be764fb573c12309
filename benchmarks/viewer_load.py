"""Viewer load: iterations/s streamed to 1 and to 10 clients, and idle server CPU.

Run from the repository root::

    python benchmarks/viewer_load.py            # all figures, about a minute
    python benchmarks/viewer_load.py --clients 10 --seconds 8 --json bench-out/viewer.json
    python benchmarks/viewer_load.py --race     # every session races two colonies

A real server on a free loopback port in this process; the clients run in a separate process
(as browsers would), each a websocket client speaking viser's protocol
(``tests/support/viewer_fixtures.py``) that decodes every frame it receives, like a browser minus
the rendering. Each client gets its own session (the default per-tab mode) on the paper scene with
40 ants (Table I), the Dijkstra animation off and a budget large enough never to finish during the
run. Each load is measured at unlimited speed and at a capped speed (``--speed``, default 60 it/s, a
slider setting). Sessions are driven through ``Session.request``, the same entry point the GUI
callbacks use.

Figures: colony iterations per second per session, frames drawn per session, what reached each
client (websocket messages, ``/antlink/ants`` point updates, KiB/s), and this server process's
CPU as % of one core (``time.process_time``; the clients are elsewhere). viser sends only
changed values: once the colony has converged, every ant walks the same tour, a frame changes
nothing in the ants node and none is sent, so the ant updates drop while the text and plot
updates go on.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from tests.support.viewer_fixtures import FakeBrowser, wait_for  # noqa: E402


# ---------------------------------------------------------------- client process
def ant_frames(b: FakeBrowser) -> int:
    """Frames of ant tours that reached the client (one ``points`` update per drawn frame)."""
    return sum(1 for m in b.of_type("SceneNodeUpdateMessage")
               if m.get("name") == "/antlink/ants" and "points" in (m.get("updates") or {}))


def client_process(port: int, n: int) -> int:
    """Open ``n`` clients, then answer 'count' on stdin with per-client figures as JSON."""
    browsers = []
    for _ in range(n):
        browsers.append(FakeBrowser(port))
        time.sleep(0.05)
    print(json.dumps({"ready": n}), flush=True)
    for line in sys.stdin:
        cmd = line.strip()
        if cmd == "count":
            for b in browsers:
                if b.error is not None and not isinstance(b.error, ConnectionError):
                    print(f"client reader stopped: {b.error!r}", file=sys.stderr, flush=True)
            print(json.dumps([[ant_frames(b), b.bytes_received, b.windows_received]
                              for b in browsers]), flush=True)
        elif cmd == "quit":
            break
    for b in browsers:
        b.close()
    return 0


class Clients:
    """A client process holding ``n`` websocket clients."""

    def __init__(self, port: int, n: int) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, __file__, "--client-process", str(port), str(n)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd=ROOT)
        assert self.proc.stdout is not None
        json.loads(self.proc.stdout.readline())

    def count(self) -> list[list[int]]:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write("count\n")
        self.proc.stdin.flush()
        return json.loads(self.proc.stdout.readline())

    def close(self) -> None:
        try:
            assert self.proc.stdin is not None
            self.proc.stdin.write("quit\n")
            self.proc.stdin.flush()
            self.proc.wait(15)
        except Exception:
            self.proc.kill()


# ---------------------------------------------------------------- measurements
BUDGET = 20000
"""The viewer's largest iteration budget (its own range): never reached while measuring."""


def prepare(sessions: list, race: bool = False) -> None:
    for s in sessions:
        s.request("animate", False)
        s.request("param", ("iterations", BUDGET))
        if race:
            s.request("race", True)
    wait_for(lambda: all(s.phase == "colony" and s.params.iterations == BUDGET
                         and (s.run.params_b is not None) == race for s in sessions),
             timeout=60)


def measure_playing(sessions: list, clients: list[Clients], seconds: float,
                    speed: int | None) -> dict:
    """Play every session (``speed`` it/s, None = unlimited) and measure for ``seconds``."""
    for s in sessions:
        s.request("unlimited", speed is None)
        if speed is not None:
            s.request("speed", speed)
        s.request("play")
    wait_for(lambda: all(s.playing for s in sessions), timeout=30)
    time.sleep(1.0)  # warm up
    c0 = [row for c in clients for row in c.count()]
    it0 = [s.iterations_done for s in sessions]
    dr0 = [s.draw_count for s in sessions]
    cpu0, t0 = time.process_time(), time.perf_counter()
    time.sleep(seconds)
    dt = time.perf_counter() - t0
    cpu = time.process_time() - cpu0
    its = [(s.iterations_done - a) / dt for s, a in zip(sessions, it0)]
    draws = [(s.draw_count - a) / dt for s, a in zip(sessions, dr0)]
    c1 = [row for c in clients for row in c.count()]
    frames = [(b[0] - a[0]) / dt for a, b in zip(c0, c1)]
    kibs = [(b[1] - a[1]) / dt / 1024 for a, b in zip(c0, c1)]
    windows = [(b[2] - a[2]) / dt for a, b in zip(c0, c1)]
    for s in sessions:
        s.request("pause")
    wait_for(lambda: not any(s.playing for s in sessions), timeout=30)
    return {
        "clients": len(sessions),
        "speed_setting": "unlimited" if speed is None else speed,
        "iterations_per_s_min": round(min(its), 1),
        "iterations_per_s_median": round(statistics.median(its), 1),
        "iterations_per_s_total": round(sum(its), 1),
        "frames_drawn_per_s_median": round(statistics.median(draws), 1),
        "ant_updates_received_per_s_median": round(statistics.median(frames), 1),
        "websocket_messages_received_per_s_median": round(statistics.median(windows), 1),
        "kib_per_s_per_client_median": round(statistics.median(kibs), 1),
        "server_cpu_percent_of_one_core": round(100.0 * cpu / dt, 1),
        "seconds": round(dt, 2),
    }


def measure_idle(sessions: list, seconds: float) -> dict:
    for s in sessions:
        s.wait_idle(10)
    time.sleep(0.5)
    draws0 = sum(s.draw_count for s in sessions)
    cpu0, t0 = time.process_time(), time.perf_counter()
    time.sleep(seconds)
    dt = time.perf_counter() - t0
    return {
        "clients": len(sessions),
        "server_cpu_percent_of_one_core": round(100.0 * (time.process_time() - cpu0) / dt, 2),
        "redraws_while_idle": sum(s.draw_count for s in sessions) - draws0,
        "seconds": round(dt, 2),
    }


def cpu_share(seconds: float = 2.0) -> float:
    """Share of one core a busy Python loop gets right now (1.0 on an idle machine).

    The figures below are bounded by it: on a shared or oversubscribed VM (CPU steal) the
    server cannot use more than this, so the report carries it next to the figures.
    """
    t, c = time.perf_counter(), time.process_time()
    while time.perf_counter() - t < seconds:
        pass
    return round((time.process_time() - c) / (time.perf_counter() - t), 2)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clients", type=int, default=10)
    ap.add_argument("--seconds", type=float, default=6.0)
    ap.add_argument("--speed", type=int, default=60,
                    help="the capped speed setting measured besides unlimited (it/s)")
    ap.add_argument("--race", action="store_true",
                    help="every session races two colonies (A classic, B improved); an "
                         "iteration is then one step of both")
    ap.add_argument("--json", type=Path, default=None, help="also write the figures here")
    ap.add_argument("--client-process", nargs=2, type=int, metavar=("PORT", "N"),
                    help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.client_process:
        return client_process(*args.client_process)

    from viewer.app import start_server

    app = start_server("paper", port=0)
    results: dict[str, object] = {"cpus": os.cpu_count(), "race": args.race,
                                  "loadavg_before": [round(x, 2) for x in os.getloadavg()],
                                  "cpu_share_of_one_core_available": cpu_share()}
    print("cpu share of one core available:", results["cpu_share_of_one_core_available"])
    procs: list[Clients] = []
    try:
        def phase(total: int, label: str, idle_key: str, idle_label: str, timeout: float) -> None:
            """Bring the client count to ``total``, then measure playing and idle."""
            procs.append(Clients(app.port, total - len(app.sessions)))
            sessions = list(wait_for(lambda: len(app.sessions) == total and app.sessions,
                                     timeout).values())
            prepare(sessions, args.race)
            for speed in (None, args.speed):
                key = f"{label}_{'unlimited' if speed is None else speed}"
                results[key] = measure_playing(sessions, procs, args.seconds, speed)
                print(f"{key}:", results[key], flush=True)
            results[idle_key] = measure_idle(sessions, args.seconds)
            print(f"{idle_label}:", results[idle_key], flush=True)

        phase(1, "one_client", "idle_one_client", "idle_one_client", 60)
        phase(args.clients, f"{args.clients}_clients", "idle_many_clients",
              f"idle_{args.clients}_clients", 120)
    finally:
        for p in procs:
            p.close()
        app.stop()
    results["loadavg_after"] = [round(x, 2) for x in os.getloadavg()]
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
