"""What one browser tab may cost the server, measured on a real server in its own process.

The server runs in a subprocess so that its resident memory is its own (this test process
holds pytest, hypothesis, the other tests' servers). The tab is a FakeBrowser sending what a
hostile page could: values the controls never offer, beyond the CLI's ranges, the biggest
values the viewer accepts, negative speeds, garbage. Linux only (reads /proc).
"""

from __future__ import annotations

import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from planner.colony.params import PARAMS_BY_NAME
from tests.support.viewer_fixtures import FakeBrowser, wait_for
from viewer.app import bind_error, run_server
from viewer.panels import param_label

MB = 1024 * 1024
TAB_BUDGET = 300 * MB
"""Issue 8 item 9: one tab, whatever it sends, stays under this much server memory."""

pytestmark = pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs /proc")

SERVER = (
    "import time\n"
    "from viewer.app import start_server\n"
    "app = start_server('paper', port=0)\n"
    "print('PORT', app.port, flush=True)\n"
    "closed = 0\n"
    "while True:\n"  # tell the test each tab whose session has ended (and freed its memory)
    "    time.sleep(0.05)\n"
    "    if app.closed_sessions != closed:\n"
    "        closed = app.closed_sessions\n"
    "        print('CLOSED', closed, flush=True)\n"
)


def _status(pid: int, key: str) -> int:
    """A size field (VmRSS, VmHWM) of /proc/<pid>/status, in bytes."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return int(line.split()[1]) * 1024
    raise KeyError(key)


def _collect(stream, lines: list[str]) -> None:
    for line in stream:
        lines.append(line)


@pytest.fixture
def server(tmp_path):
    err = open(tmp_path / "server.err", "w+")  # noqa: SIM115 - read after the test
    proc = subprocess.Popen([sys.executable, "-c", SERVER], stdout=subprocess.PIPE,
                            stderr=err, text=True, cwd=Path(__file__).resolve().parents[1])
    try:
        line = ""
        while not line.startswith("PORT"):  # viser prints its banner on stdout first
            line = proc.stdout.readline()
            assert line, "the server exited"
        port = int(line.split()[1])
        lines: list[str] = []  # what the server prints from now on (its CLOSED lines)
        threading.Thread(target=_collect, args=(proc.stdout, lines), daemon=True).start()
        yield proc, port, tmp_path / "server.err", lines
    finally:
        proc.kill()
        proc.wait(10)
        err.close()


def _open_forest(port: int) -> FakeBrowser:
    b = FakeBrowser(port)
    wait_for(lambda: b.has_node("/antlink/obstacles/3"), 30)
    b.send_value(b.gui_uuid("scene"), "forest")
    wait_for(lambda: b.has_node("/antlink/obstacles/119"), 60)
    return b


@pytest.mark.slow  # 8 s of the tab running, by design
def test_one_hostile_tab_is_bounded_and_freed(server):
    proc, port, err_path, lines = server
    # Warm-up: the scenes' free spaces are built once per server and shared by every tab
    # (server memory, not a tab's): open forest once, then measure from there.
    warm = _open_forest(port)
    warm.close()
    wait_for(lambda: "CLOSED 1\n" in lines)  # its session has ended
    base = _status(proc.pid, "VmRSS")
    Path(f"/proc/{proc.pid}/clear_refs").write_text("5")  # reset the peak (VmHWM)

    b = _open_forest(port)
    label = {name: param_label(PARAMS_BY_NAME[name]) for name in ("ants", "grid", "iterations")}
    # Beyond the CLI's ranges, beyond the viewer's, values no control offers, wrong types.
    # (viser itself refuses "many" and None for an int slider: its cast fails.)
    for name, value in (("ants", 2000), ("grid", "1001"), ("grid", 1001), ("iterations", 100000),
                        ("ants", 1e300), ("ants", "many"), ("grid", "-3"), ("ants", None)):
        b.send_value(b.gui_uuid(label[name]), value)
    b.send_value(b.gui_uuid("speed (iterations/s)"), -5)
    # The biggest colonies the viewer accepts, racing, at unlimited speed (the replay keeps
    # its frames meanwhile).
    b.send_value(b.gui_uuid(label["ants"]), int(PARAMS_BY_NAME["ants"].viewer_hi))
    b.send_value(b.gui_uuid(label["grid"]), str(int(PARAMS_BY_NAME["grid"].viewer_hi)))
    b.send_value(b.gui_uuid(label["iterations"]), int(PARAMS_BY_NAME["iterations"].viewer_hi))
    b.send_value(b.gui_uuid("unlimited speed"), True)
    b.send_value(b.gui_uuid("animate Dijkstra"), False)
    b.send_value(b.gui_uuid("Race: A classic vs B improved"), True)  # two such colonies
    b.send("GuiUpdateMessage", uuid=b.gui_uuid("Play"), updates={"value": True})
    peak_rss = 0
    # Time is the subject: the peak is sampled over 8 s of the hostile tab running.
    end = time.monotonic() + 8.0
    while time.monotonic() < end:
        peak_rss = max(peak_rss, _status(proc.pid, "VmRSS"))
        time.sleep(0.05)
    peak = max(peak_rss, _status(proc.pid, "VmHWM"))
    notes = b.notifications()
    b.ws.send(b"\x00garbage")  # not msgpack: viser drops the connection, like a closed tab
    b.close()
    assert proc.poll() is None, "the server died"
    # Each refusal is notified; how many arrive depends on timing (a callback reads the
    # control's value when it runs, and the refusal of the previous value may have put it
    # back already), so only the count of the certain ones is checked.
    assert notes.count("Invalid parameter") >= 3, notes
    assert peak - base < TAB_BUDGET, f"one tab cost {(peak - base) / MB:.0f} MB"
    # Closed: the memory goes back (within a tolerance for allocator slack).
    wait_for(lambda: _status(proc.pid, "VmRSS") - base < 12 * MB, 20, 0.2)
    print(f"base {base / MB:.0f} MB, tab peak +{(peak - base) / MB:.0f} MB, "
          f"after close +{(_status(proc.pid, 'VmRSS') - base) / MB:.0f} MB")
    log = err_path.read_text()
    assert "Traceback" not in log, log[-3000:]
    assert "refused parameter ants" in log  # one-line warnings instead
    # The server still serves a new tab.
    again = FakeBrowser(port)
    wait_for(lambda: again.has_node("/antlink/obstacles/3"), 30)
    again.close()


def test_unbindable_host_fails_in_one_line(capsys):
    assert bind_error("127.0.0.1") is None
    assert "10.255.255.1" in bind_error("10.255.255.1")
    assert run_server("paper", host="10.255.255.1", port=0) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot listen on 10.255.255.1" in err[0], err
    assert run_server("paper", host="no-such-host.invalid", port=0) == 1
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_cli_serve_unbindable_host_exits_1():
    """``antlink serve --host <not this machine>`` ends at once with one line (viser hung)."""
    proc = subprocess.run([sys.executable, "-m", "planner.cli", "serve", "--host", "10.255.255.1"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "10.255.255.1" in lines[0], proc.stderr


def test_viewer_ranges_are_tighter_than_the_cli():
    from planner.colony.params import COLONY_PARAMS, validate_value, validate_viewer_value

    tight = [p for p in COLONY_PARAMS if p.viewer_hi is not None]
    assert {p.name for p in tight} >= {"ants", "grid", "iterations"}
    for p in tight:
        assert p.lo <= p.viewer_hi < p.hi
        assert validate_value(p, int(p.hi)) == int(p.hi)  # the CLI takes it
        with pytest.raises(ValueError, match="viewer's range"):
            validate_viewer_value(p, int(p.hi))
        assert validate_viewer_value(p, int(p.viewer_hi)) == int(p.viewer_hi)
    assert validate_viewer_value(PARAMS_BY_NAME["grid"], "paper") == "paper"
