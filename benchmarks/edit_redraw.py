"""Edit -> redraw in the viewer: from the browser's last request of an edit to the new scene,
links, route and restarted colony drawn.

Run from the repository root::

    python benchmarks/edit_redraw.py                      # every shipped scene, 5 edits per kind
    python benchmarks/edit_redraw.py --scenes paper forest --edits 8 --json bench-out/edit.json
    python benchmarks/edit_redraw.py --scenes forest-150    # 150 random obstacles, 200 m field

A real server on a free loopback port and a websocket client speaking viser's protocol
(``tests/support/viewer_fixtures.py``). Each edit goes through the same requests the Edit tab sends:
*add* (Draw obstacle, three ground clicks, Close polygon), *move* (click the obstacle in edit
mode, drag end of its gizmo), *corner* (click a corner, drag end) and *delete* (click, Delete
selected). The edits are drawn from a seeded generator and checked with ``planner.scene.edit``
first so that every measured one is accepted; each builds a scene never seen before (no cache
hit).

Figures per edit kind: the handler's own time (edit validated, problem built, run restarted,
nodes assigned: ``Editor.last_edit_s``), the wall time from the request to the next frame
drawn (the worker has served it and assigned the new links, route and colony; viser sends
them within its next 1/60 s window), and this process's CPU time over the same interval
(``time.process_time``: the server's threads plus the client's decoding thread), the wall
time until the client has received and decoded the new link lines (what a browser then draws
in its next animation frame), with the load average. Medians and maxima.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from planner.formats.load import list_scenes  # noqa: E402
from planner.scene.edit import (  # noqa: E402
    add_obstacle,
    delete_obstacle,
    move_obstacle,
    move_vertex,
)
from planner.scene.errors import SceneError  # noqa: E402
from tests.support.viewer_fixtures import connect, wait_for  # noqa: E402

KINDS = ("add", "move", "corner", "delete")


def down(s, x: float, y: float) -> None:
    """A click straight down onto (x, y), as the browser's ray."""
    s.request("edit_click", ((float(x), float(y), 1e3), (0.0, 0.0, -1.0), time.monotonic()),
              None)


def pick_edit(kind: str, scene, rng: np.random.Generator):
    """A random edit of ``kind`` that the scene accepts: (what to click, the target)."""
    xmin, ymin, xmax, ymax = scene.bounds
    size = max(xmax - xmin, ymax - ymin)
    for _ in range(200):
        if kind == "add":
            c = rng.uniform((xmin, ymin), (xmax, ymax))
            ring = c + 0.02 * size * np.array([[-1.0, -0.6], [1.0, -0.6], [0.0, 1.0]])
            try:
                add_obstacle(scene, ring)
            except SceneError:
                continue
            return ring
        if not scene.obstacles:
            return None
        i = int(rng.integers(len(scene.obstacles)))
        poly = scene.obstacles[i]
        try:
            if kind == "move":
                d = rng.normal(0.0, 0.01 * size, 2)
                new = move_obstacle(scene, i, *d)
                if len(new.obstacles) != len(scene.obstacles):
                    continue  # a merge: renumbers, keep the edits comparable
                return i, d
            if kind == "corner":
                ring = np.asarray(poly.exterior.coords[:-1])
                j = int(rng.integers(len(ring)))
                p = ring[j] + rng.normal(0.0, 0.01 * size, 2)
                new = move_vertex(scene, i, j, p)
                if len(new.obstacles) != len(scene.obstacles):
                    continue
                return i, j, p
            delete_obstacle(scene, i)
            return i
        except SceneError:
            continue
    return None


def select(s, i: int, j: int | None = None) -> None:
    """Click obstacle i (and then its corner j) in edit mode; wait until selected."""
    ed = s.editor
    poly = ed.stack.current.obstacles[i]
    p = poly.representative_point()
    down(s, p.x, p.y)
    wait_for(lambda: ed.selected == i and ed.vertex is None, 30)
    if j is not None:
        x, y = poly.exterior.coords[j]
        down(s, x, y)
        wait_for(lambda: ed.vertex == j, 30)
    assert s.wait_idle(60)


LINKS = "/antlink/links"
"""The link lines' node (viewer.draw.layers.node_name("links"))."""


def one_edit(s, browser, kind: str, rng: np.random.Generator) -> dict | None:
    ed = s.editor
    target = pick_edit(kind, ed.scene, rng)
    if target is None:
        return None
    before = ed.edits
    if kind == "add":
        s.request("draw", None, None)
        for x, y in target:
            down(s, x, y)
        wait_for(lambda: ed.draft is not None and len(ed.draft) == 3, 30)
        assert s.wait_idle(60)
        last = ("close", None)
    elif kind == "move":
        i, d = target
        select(s, i)
        last = ("edit_drag", (tuple(ed.anchor + d), "end"))
    elif kind == "corner":
        i, j, p = target
        select(s, i, j)
        last = ("edit_drag", (tuple(p), "end"))
    else:
        select(s, target)
        last = ("delete", None)
    drawn = s.draw_count
    seen = len(browser.messages)
    links_before = np.asarray(s.problem.free_space.links)
    c0, t0 = time.process_time(), time.perf_counter()
    s.request(*last, None)
    # drawn: the edit served and the next frame (links, route, restarted colony) assigned
    wait_for(lambda: ed.edits > before and s.draw_count > drawn and not s.dirty, 120, 0.002)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    # received: the browser stand-in holds the new link lines (decoded from the socket); an
    # edit that leaves them as they were (a corner no link ends at) sends other nodes only
    same = np.array_equal(np.asarray(s.problem.free_space.links), links_before)
    wait_for(lambda: _node_update(browser, seen, None if same else LINKS), 20, 0.002)
    got = time.perf_counter() - t0
    assert s.wait_idle(120)
    return {"handler_ms": 1000 * ed.last_edit_s, "wall_ms": 1000 * wall, "cpu_ms": 1000 * cpu,
            "received_ms": 1000 * got}


def _node_update(browser, seen: int, name: str | None) -> bool:
    """True once a message after the first ``seen`` updates the points of node ``name``
    (None: touches any of the viewer's nodes)."""
    with browser._lock:
        fresh = browser.messages[seen:]
    if name is None:  # a mesh re-added, a node removed or updated
        return any(str(m.get("name")).startswith("/antlink/") for m in fresh)
    return any(m.get("type") == "SceneNodeUpdateMessage" and m.get("name") == name
               and "points" in (m.get("updates") or {}) for m in fresh)


def measure(scene: str, edits: int, seed: int) -> dict:
    from edit_speed import _scene  # a shipped scene or forest-N

    from viewer.app import start_server

    app = start_server(_scene(scene), port=0,
                       scenes_dir=tempfile.mkdtemp(prefix="antlink-bench-"))
    try:
        browser, s, _ = connect(app, 120)
        assert s.wait_idle(120)
        s.request("animate", False, None)
        s.request("edit_mode", True, None)
        assert s.wait_idle(60)
        rng = np.random.default_rng(seed)
        out: dict = {"scene": scene, "obstacles": len(s.scene.obstacles),
                     "links": len(s.problem.free_space.links)}
        for kind in KINDS:
            rows = [r for r in (one_edit(s, browser, kind, rng) for _ in range(edits)) if r]
            if rows:
                out[kind] = {k: {"median": statistics.median(r[k] for r in rows),
                                 "max": max(r[k] for r in rows)}
                             for k in ("handler_ms", "wall_ms", "cpu_ms", "received_ms")}
                out[kind]["n"] = len(rows)
            for _ in rows:  # back to the scene as it was, for the next kind
                s.request("undo", None, None)
            wait_for(lambda: not s.editor.stack.can_undo, 120)
            assert s.wait_idle(120)
        browser.close()
        return out
    finally:
        app.stop()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="*", default=[p.stem for p in list_scenes()],
                    help="shipped scene names, or forest-N (N random obstacles, 200 m field)")
    ap.add_argument("--edits", type=int, default=5, help="edits per kind and scene")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    results = {"loadavg_before": [round(x, 2) for x in os.getloadavg()], "scenes": []}
    print("| scene | obstacles / links | edit | handler ms (median / max) | wall ms to drawn | "
          "CPU ms | wall ms to received |")
    print("|---|---|---|---|---|---|---|")
    for name in args.scenes:
        r = measure(name, args.edits, args.seed)
        results["scenes"].append(r)
        for kind in KINDS:
            if kind not in r:
                continue
            k = r[kind]
            print(f"| {name} | {r['obstacles']} / {r['links']} | {kind} ({k['n']}) | "
                  f"{k['handler_ms']['median']:.0f} / {k['handler_ms']['max']:.0f} | "
                  f"{k['wall_ms']['median']:.0f} / {k['wall_ms']['max']:.0f} | "
                  f"{k['cpu_ms']['median']:.0f} / {k['cpu_ms']['max']:.0f} | "
                  f"{k['received_ms']['median']:.0f} / {k['received_ms']['max']:.0f} |",
                  flush=True)
    results["loadavg_after"] = [round(x, 2) for x in os.getloadavg()]
    print(f"load average before {results['loadavg_before']}, after {results['loadavg_after']}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
