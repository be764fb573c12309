"""Scene loading time and memory for big legal scenes (not a test).

    python benchmarks/load_speed.py [--repeats 5]

Times ``load_scene`` on a file (read with limits + JSON + validation) for star-shaped polygons
of 1000, 3000 and 10 000 vertices and grid forests of 1000 and 10 000 obstacles (the largest
accepted sizes are 10 000 vertices per obstacle and 10 000 obstacles). Medians of process time
(``time.process_time``) next to wall time, peak Python allocation during one load
(tracemalloc), and the load average when measured. Building the free space is not included:
that is ``benchmarks/core_speed.py``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from planner.formats.load import load_scene  # noqa: E402
from tests.support.big_scenes import grid_forest_scene, star_polygon_scene  # noqa: E402

SCENES = [
    ("polygon, 1000 vertices", lambda: star_polygon_scene(1000)),
    ("polygon, 3000 vertices", lambda: star_polygon_scene(3000)),
    ("polygon, 10 000 vertices", lambda: star_polygon_scene(10_000)),
    ("forest, 1000 obstacles", lambda: grid_forest_scene(1000)),
    ("forest, 10 000 obstacles", lambda: grid_forest_scene(10_000)),
]


def measure(path: Path, repeats: int) -> dict:
    cpu, wall = [], []
    for _ in range(repeats):
        c0, w0 = time.process_time(), time.perf_counter()
        scene = load_scene(path)
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    tracemalloc.start()
    load_scene(path)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return {"obstacles": len(scene.obstacles),
            "vertices": sum(len(o.exterior.coords) - 1 for o in scene.obstacles),
            "bytes": path.stat().st_size, "cpu_ms": statistics.median(cpu) * 1e3,
            "wall_ms": statistics.median(wall) * 1e3, "peak_mb": peak / 2**20}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    print(f"load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} "
          f"{os.getloadavg()[2]:.2f}; {args.repeats} repeats, medians")
    print("| scene | obstacles | vertices | file | load CPU ms | load wall ms | peak MB |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        for label, make in SCENES:
            path = Path(tmp) / "scene.json"
            path.write_text(json.dumps(make()))
            r = measure(path, args.repeats)
            print(f"| {label} | {r['obstacles']} | {r['vertices']} | "
                  f"{r['bytes'] / 2**20:.2f} MB | {r['cpu_ms']:.1f} | {r['wall_ms']:.1f} | "
                  f"{r['peak_mb']:.1f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
