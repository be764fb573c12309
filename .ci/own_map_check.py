"""A user's own ROS map, used from outside the checkout (.ci/outside.sh, check_own_map).

Run with the Python of a venv that has antlink installed, from an empty directory:

    python own_map_check.py ANTLINK_EXECUTABLE

It draws a SLAM-like map (walls, a slanted wall, pillars, a door, speckle and an unknown
margin; 0.05 m cells) whose YAML has no start or target, then checks what a robot user does:

- ``antlink solve map.yaml --start .. --target .. --radius R --path-out FILE`` for the colony,
  Dijkstra and global paths, in CSV, GeoJSON and nav_msgs/Path YAML: every file is read back;
  it starts at S and ends at T, has no zero-length segment, and keeps R from the centre of
  every occupied or unknown cell of the image;
- ``antlink serve map.yaml --start .. --target .. --port 0`` answers ``GET /`` with 200.

Needs only what antlink installs (numpy, Pillow, PyYAML, shapely).
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import shapely
import yaml
from PIL import Image

RES = 0.05
ORIGIN = (-4.0, -3.0)
START = (-3.0, -2.0)
TARGET = (3.0, 2.0)
RADIUS = 0.105
SIZE = (160, 120)  # cells: x, y


def draw_map(folder: Path) -> np.ndarray:
    """map.yaml + map.pgm in ``folder``; returns the blocked cells (row 0 at the top)."""
    w, h = SIZE
    img = np.full((h, w), 254, dtype=np.uint8)  # free
    img[:, :6] = img[:, -6:] = 205  # unknown margins, beyond the scan
    img[:4, :] = img[-4:, :] = 0  # outer walls
    img[:, 6:9] = img[:, -9:-6] = 0
    img[20:100, 78:81] = 0  # a middle wall, with a door
    img[55:64, 78:81] = 254
    for k in range(40):  # a slanted wall (a staircase of cells)
        img[70 + k // 2, 20 + k] = 0
    for cx, cy in ((40, 30), (120, 40), (110, 90)):  # pillars
        img[cy - 4:cy + 4, cx - 4:cx + 4] = 0
    rng = np.random.default_rng(7)  # speckle: the noise a real scan has
    ys, xs = rng.integers(12, h - 12, 30), rng.integers(12, w - 12, 30)
    img[ys, xs] = 0
    for p in (START, TARGET):  # keep S and T on free ground
        i, j = int((p[0] - ORIGIN[0]) / RES), h - 1 - int((p[1] - ORIGIN[1]) / RES)
        img[j - 4:j + 5, i - 4:i + 5] = 254
    Image.fromarray(img).save(folder / "map.pgm")
    (folder / "map.yaml").write_text(
        f"image: map.pgm\nresolution: {RES}\norigin: [{ORIGIN[0]}, {ORIGIN[1]}, 0.0]\n"
        "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    p = (255 - img.astype(float)) / 255
    return p > 0.196  # occupied or unknown: both count as blocked by default


def blocked_centres(blocked: np.ndarray) -> np.ndarray:
    h, _ = blocked.shape
    rows, cols = np.nonzero(blocked)
    return np.column_stack([ORIGIN[0] + (cols + 0.5) * RES,
                            ORIGIN[1] + (h - 1 - rows + 0.5) * RES])


def read_path(path: Path) -> np.ndarray:
    if path.suffix == ".csv":
        with path.open() as f:
            rows = list(csv.reader(f))
        assert rows[0] == ["x", "y"], f"{path}: header {rows[0]}"
        return np.array(rows[1:], dtype=float)
    if path.suffix == ".geojson":
        feature = json.loads(path.read_text())
        assert feature["type"] == "Feature" and feature["geometry"]["type"] == "LineString"
        return np.array(feature["geometry"]["coordinates"], dtype=float)
    msg = yaml.safe_load(path.read_text())
    assert msg["header"]["frame_id"] == "map", msg["header"]
    return np.array([[p["pose"]["position"]["x"], p["pose"]["position"]["y"]]
                     for p in msg["poses"]], dtype=float)


def check_path(path: Path, centres: np.ndarray) -> str:
    pts = read_path(path)
    assert len(pts) >= 2, f"{path}: {len(pts)} points"
    assert np.allclose(pts[0], START) and np.allclose(pts[-1], TARGET), \
        f"{path}: ends {pts[[0, -1]]}"
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    assert seg.min() > 0, f"{path}: a zero-length segment"
    line = shapely.LineString(pts)
    clearance = float(shapely.distance(shapely.points(centres), line).min())
    assert clearance >= RADIUS - 1e-9, f"{path}: {clearance:.4f} m from a blocked cell centre"
    return f"{path.name}: {len(pts)} points, {seg.sum():.4f} m, {clearance:.4f} m clear"


def check_serve(antlink: str) -> str:
    proc = subprocess.Popen([antlink, "serve", "map.yaml", "--start", *map(str, START),
                             "--target", *map(str, TARGET), "--radius", str(RADIUS),
                             "--port", "0"], stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 120
        assert proc.stdout is not None
        for line in proc.stdout:
            if "open http://" in line:
                url = line.split("open ", 1)[1].split()[0]
                break
            if time.monotonic() > deadline:
                raise AssertionError("serve printed no URL in 120 s")
        else:
            raise AssertionError(f"serve exited {proc.wait()} before printing its URL")
        with urllib.request.urlopen(url, timeout=60) as reply:
            assert reply.status == 200, reply.status
        return f"serve map.yaml: GET {url}/ -> 200"
    finally:
        proc.terminate()
        proc.wait(30)


def main(antlink: str) -> int:
    here = Path.cwd()
    centres = blocked_centres(draw_map(here))
    flags = ["--start", *map(str, START), "--target", *map(str, TARGET), "--radius", str(RADIUS)]
    for which in ("colony", "dijkstra", "global"):
        for suffix in (".csv", ".geojson", ".yaml"):
            out = here / f"{which}{suffix}"
            subprocess.run([antlink, "solve", "map.yaml", *flags, "--path-out", str(out),
                            "--path-of", which], check=True, stdout=subprocess.DEVNULL)
            print("outside: own map:", check_path(out, centres), flush=True)
    print("outside: own map:", check_serve(antlink), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
