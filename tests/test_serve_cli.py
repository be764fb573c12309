"""``antlink serve`` on your own map and on a busy port (issue 17, item 5).

A SLAM map's YAML has no start or target: ``serve map.yaml --start X Y --target X Y`` loads it
once with the flags and answers HTTP 200; without the flags S and T are placed on free ground
(printed). A port that is taken is one line and exit 1, never a silent move to the next one;
``--port 0`` takes any free port and prints the real URL.
"""

from __future__ import annotations

import math
import os
import signal
import socket
import subprocess
import sys
import urllib.request
from collections.abc import Iterator
from contextlib import contextmanager

import pytest
import shapely

from planner.cli.main import main
from planner.formats.endpoints import load_with_endpoints
from tests.support.slam_map import FREE_S, FREE_T, ROOM, write_slam_map

pytestmark = pytest.mark.filterwarnings("ignore:Queued a .* on a closed connection:UserWarning")


def busy_port_message(port: int) -> str:
    return (f"antlink: error: port {port} on 127.0.0.1 is in use; give --port N or --port 0 "
            f"for any free port")


@contextmanager
def listening() -> Iterator[int]:
    """A port some other program listens on (127.0.0.1)."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        sock.listen()
        yield sock.getsockname()[1]


@contextmanager
def served(*args: str, cwd=None) -> Iterator[tuple[str, subprocess.Popen]]:
    """``antlink serve ARGS`` in a subprocess until it prints its URL: (url, process)."""
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "planner.cli", "serve", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=cwd, env=env)
    try:
        url = None
        for line in proc.stdout:
            if "open http://" in line:
                url = line.split("open ", 1)[1].split()[0]
                break
        assert url is not None, proc.stderr.read() if proc.poll() is not None else "no URL"
        yield url, proc
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(10)


def get(url: str) -> int:
    with urllib.request.urlopen(url, timeout=60) as resp:
        assert b"<html" in resp.read(2000).lower()
        return resp.status


def test_serve_a_slam_map_with_start_and_target_flags(tmp_path):
    """The issue's failure: the map's YAML has no start/target, the flags give them."""
    path = write_slam_map(tmp_path)
    with served(str(path), "--start", *map(str, FREE_S), "--target", *map(str, FREE_T),
                "--port", "0", "--scenes-dir", str(tmp_path / "scenes")) as (url, proc):
        port = int(url.rsplit(":", 1)[1])
        assert url == f"http://127.0.0.1:{port}" and port != 0  # the real port of --port 0
        assert get(url) == 200
        proc.send_signal(signal.SIGINT)
        assert proc.wait(30) == 0
        err = proc.stderr.read()
    assert "Traceback" not in err and "has no start" not in err


def test_serve_a_slam_map_without_flags_places_s_and_t(tmp_path):
    path = write_slam_map(tmp_path)
    with served(str(path), "--port", "0", "--scenes-dir", str(tmp_path / "scenes")) as (url, p):
        assert get(url) == 200
        p.send_signal(signal.SIGINT)
        assert p.wait(30) == 0
        err = p.stderr.read()
    placed = [line for line in err.splitlines() if "placed" in line]
    assert len(placed) == 1 and "lab.yaml has no start or target: placed S at (" in placed[0]
    assert "--start X Y --target X Y" in placed[0]


def _counted(monkeypatch, target: str) -> list:
    """Count the calls of the function at ``target`` (a dotted name looked up at call time)."""
    import importlib

    module, name = target.rsplit(".", 1)
    real = getattr(importlib.import_module(module), name)
    calls: list = []
    monkeypatch.setattr(target, lambda *a, **k: calls.append(1) or real(*a, **k))
    return calls


def test_serve_loads_the_scene_once_with_every_flag(tmp_path, monkeypatch):
    """--start/--target/--radius/--unknown reach the one load; the server gets that Scene, and
    its session reads no file and builds no free space again (one route: the session's)."""
    import viewer.app

    path = write_slam_map(tmp_path)
    seen = {}

    def fake_run_server(scene, **kw):
        seen.update(kw, scene=scene)
        return 0

    reads = _counted(monkeypatch, "planner.formats.load.read_scene_data")
    builds = _counted(monkeypatch, "planner.freespace.build.build_free_space")
    routes = _counted(monkeypatch, "planner.runs.run.plan_route")  # the session's S/T
    points = [_counted(monkeypatch, f"planner.scene.{m}.check_point")
              for m in ("model", "validate")]
    clears = [_counted(monkeypatch, f"planner.scene.{m}.check_clearance")
              for m in ("model", "cspace")]
    monkeypatch.setattr(viewer.app, "run_server", fake_run_server)
    assert main(["serve", str(path), "--start", *map(str, FREE_S), "--target",
                 *map(str, FREE_T), "--radius", "0.1", "--unknown", "free", "--port", "0"]) == 0
    scene = seen["scene"]
    assert (scene.start, scene.target, scene.radius) == (FREE_S, FREE_T, 0.1)
    assert "start" not in seen and "target" not in seen  # applied once, in the load
    assert (len(reads), len(builds), len(routes)) == (1, 1, 0)
    app = viewer.app.start_server(scene, port=0, shared=True, scenes_dir=tmp_path / "user")
    try:
        assert (len(reads), len(builds), len(routes)) == (1, 1, 1)
        # S and T checked twice each: on load against the real obstacles (a point check and
        # R's clearance), and once more on the grown ones when the configuration scene is
        # made (the clearance again, kept for Scenes built by hand, and the point snapped onto
        # the grown obstacles); the session's route checks nothing again.
        assert (sum(map(len, points)), sum(map(len, clears))) == (4, 4)
    finally:
        app.stop()
    # --unknown free: the unknown space around the room is no obstacle (by default it is)
    occupied = load_with_endpoints(path, start=FREE_S, target=FREE_T)[0]
    assert shapely.union_all(scene.obstacles).area < 0.5 * shapely.union_all(
        occupied.obstacles).area


def test_serve_flags_in_an_obstacle_exit_2(tmp_path, capsys):
    path = write_slam_map(tmp_path)
    assert main(["serve", str(path), "--start", "0", "0", "--target", *map(str, FREE_T),
                 "--port", "0"]) == 2  # the pillar
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "start (0, 0)" in err[0] and "lab.yaml" in err[0], err


def test_default_endpoints_are_free_far_apart_and_deterministic(tmp_path):
    from planner.freespace.build import build_free_space
    from planner.search.route import plan_route

    path = write_slam_map(tmp_path)
    scene, placed = load_with_endpoints(path)
    again, _ = load_with_endpoints(path)
    assert placed == ("start", "target") and (scene.start, scene.target) == (again.start,
                                                                             again.target)
    room = shapely.box(*ROOM)
    for p in (scene.start, scene.target):
        pt = shapely.Point(p)
        assert room.contains(pt)  # inside the room, not in the unknown space around it
        assert min(o.distance(pt) for o in scene.obstacles) >= 0.1  # off the walls
    width = ROOM[2] - ROOM[0]
    assert math.dist(scene.start, scene.target) >= 0.75 * width  # far apart
    assert scene.start[0] < scene.target[0]  # S the left one
    assert plan_route(build_free_space(scene), scene.start, scene.target).reachable
    # one given: kept, the other placed far from it
    kept, which = load_with_endpoints(path, start=FREE_S)
    assert which == ("target",) and kept.start == FREE_S
    assert math.dist(kept.start, kept.target) >= 0.5 * width
    # a robot radius is kept from everything
    wide, _ = load_with_endpoints(path, radius=0.3)
    assert min(o.distance(shapely.Point(wide.target)) for o in wide.obstacles) >= 0.3


def test_busy_port_is_one_line_and_exit_1():
    with listening() as port:
        proc = subprocess.run([sys.executable, "-m", "planner.cli", "serve", "--port",
                               str(port)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1
    assert proc.stderr.strip().splitlines() == [busy_port_message(port)], proc.stderr
    assert "open http" not in proc.stdout


def test_busy_port_in_process(tmp_path, capsys):
    from viewer.app import run_server, start_server

    with listening() as port:
        assert run_server("paper", port=port, scenes_dir=tmp_path) == 1
        assert capsys.readouterr().err.strip().splitlines() == [busy_port_message(port)]
        with pytest.raises(OSError, match=f"port {port} on 127.0.0.1 is in use"):
            start_server("paper", port=port, scenes_dir=tmp_path)


def test_port_taken_after_the_check_is_refused_not_moved(tmp_path, monkeypatch):
    """The port is free when checked and taken before viser binds it: viser would move to
    the next port; the server is refused instead (stands in: a check that saw it free)."""
    import viewer.app

    monkeypatch.setattr(viewer.app, "port_error", lambda host, port: None)
    with listening() as port:
        with pytest.raises(OSError, match=f"port {port} on 127.0.0.1 is in use"):
            viewer.app.start_server("paper", port=port, scenes_dir=tmp_path)


def test_a_free_port_is_used_as_given(tmp_path):
    from viewer.app import port_error, start_server

    with socket.socket() as sock:  # a port nobody listens on (closed again at once)
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    assert port_error("127.0.0.1", port) is None and port_error("127.0.0.1", 0) is None
    app = start_server("paper", port=port, scenes_dir=tmp_path)
    try:
        assert app.port == port and app.url == f"http://127.0.0.1:{port}"
        assert get(app.url) == 200
        assert port_error("127.0.0.1", port) == busy_port_message(port).split(": ", 2)[2]
    finally:
        app.stop()


def test_a_map_without_endpoints_is_outlined_once(tmp_path, monkeypatch):
    """S and T placed from the cells the first read decoded: the map's outlines (the costly
    part of a map) are built once, as for a map that has S and T."""
    from planner.formats import rosmap

    path = write_slam_map(tmp_path)
    calls = []
    real = rosmap.grid_polygons
    monkeypatch.setattr(rosmap, "grid_polygons", lambda *a, **k: calls.append(1) or real(*a, **k))
    scene, placed = load_with_endpoints(path)
    assert placed == ("start", "target") and len(calls) == 1
    assert scene.start != scene.target


def test_max_cells_reaches_the_placement_of_s_and_t(tmp_path):
    """A map above the default cell limit, without S/T: --max-cells lets it be served."""
    import numpy as np
    from PIL import Image

    from planner.formats.rosmap import MAX_CELLS
    from planner.scene.errors import MapTooBig

    w, h = 2100, 2000  # 4.2 million cells
    assert w * h > MAX_CELLS
    img = np.full((h, w), 254, dtype=np.uint8)
    img[900:1100, 1000:1100] = 0  # one obstacle
    Image.fromarray(img).save(tmp_path / "big.pgm")
    (tmp_path / "big.yaml").write_text("image: big.pgm\nresolution: 0.05\n"
                                       "origin: [0.0, 0.0, 0.0]\n")
    with pytest.raises(MapTooBig):
        load_with_endpoints(tmp_path / "big.yaml")
    scene, placed = load_with_endpoints(tmp_path / "big.yaml", max_cells=w * h)
    assert placed == ("start", "target") and len(scene.obstacles) == 1
