"""A ROS map's obstacles cover every occupied (and unknown) cell, so paths keep the robot radius
from what the map says is blocked; the simplification stays within a cell and keeps passages.

The maps are SLAM-like, drawn here with numpy and Pillow from a seed: a room of slanted walls
one to three cells thick with gaps and unknown (grey) space behind them, thin inner walls with
doors, unknown patches and speckle noise.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from planner.cli.main import main
from planner.formats.load import load_scene
from planner.formats.outlines import TOLERANCE

FREE, OCCUPIED, UNKNOWN = 254, 0, 205
RES = 0.05


def slam_image(seed: int, size: int = 110) -> np.ndarray:
    """A SLAM-like occupancy image (row 0 at the top) drawn from ``seed``."""
    rng = np.random.default_rng(seed)
    rows, cols = np.mgrid[0:size, 0:size].astype(float)
    img = np.full((size, size), UNKNOWN, np.uint8)
    # a convex room with k slanted walls, each 1 to 3 cells thick, a little ragged
    k = int(rng.integers(5, 9))
    phase = rng.uniform(0, 2 * math.pi)
    radius = size * rng.uniform(0.40, 0.46)
    centre = np.array([size / 2, size / 2]) + rng.uniform(-2, 2, 2)
    inside = np.ones_like(img, dtype=bool)
    wall = np.zeros_like(inside)
    for i in range(k):
        a = phase + 2 * math.pi * i / k
        n = np.array([math.cos(a), math.sin(a)])
        d = radius - ((rows - centre[0]) * n[0] + (cols - centre[1]) * n[1])
        inside &= d > 0
        wall |= (d > 0) & (d < rng.uniform(1.0, 3.2) + 0.6 * rng.random(d.shape))
    img[inside] = FREE
    img[inside & wall] = OCCUPIED
    holes = inside & wall & (rng.random(img.shape) < 0.02)  # laser misses in the wall
    img[holes] = FREE
    # thin inner walls (1 or 2 cells, slanted) with a door of 9 to 14 cells
    for _ in range(2):
        p = centre + rng.uniform(-0.5, 0.5, 2) * radius
        a = rng.uniform(0, math.pi)
        u = np.array([math.cos(a), math.sin(a)])
        rel_r, rel_c = rows - p[0], cols - p[1]
        along = rel_r * u[0] + rel_c * u[1]
        across = np.abs(-rel_r * u[1] + rel_c * u[0])
        line = (across <= rng.uniform(0.5, 1.1)) & (np.abs(along) < 0.35 * size)
        door = np.abs(along - rng.uniform(-0.2, 0.2) * size) < rng.uniform(4.5, 7.0)
        img[inside & line & ~door] = OCCUPIED
    # unknown patches and speckle
    for _ in range(3):
        c = centre + rng.uniform(-0.6, 0.6, 2) * radius
        img[inside & (np.hypot(rows - c[0], cols - c[1]) < rng.uniform(1.5, 4.0))] = UNKNOWN
    speckle = inside & (rng.random(img.shape) < 0.002)
    img[speckle] = np.where(rng.random(img.shape) < 0.5, OCCUPIED, UNKNOWN)[speckle]
    return img


def write_map(directory: Path, img: np.ndarray, name: str = "slam") -> Path:
    """The image and a map_server YAML without start or target (as SLAM writes it)."""
    Image.fromarray(img, mode="L").save(directory / f"{name}.pgm")
    yaml = directory / f"{name}.yaml"
    yaml.write_text(f"image: {name}.pgm\nresolution: {RES}\norigin: [-2.0, -3.0, 0.0]\n"
                    f"negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    return yaml


def blocked_cells(img: np.ndarray, unknown_blocked: bool = True) -> np.ndarray:
    """The map_server classification, done here independently: occupied p > 0.65, unknown
    p >= 0.196 (p = (255 - v) / 255)."""
    p = (255.0 - img) / 255.0
    return (p > 0.65) | ((p >= 0.196) if unknown_blocked else False)


def cell_boxes(mask: np.ndarray, origin=(-2.0, -3.0)) -> np.ndarray:
    """The cells' squares, corners computed as the reader computes its vertices."""
    h = mask.shape[0]
    r, c = np.nonzero(mask)
    y = h - 1 - r
    return shapely.box(origin[0] + c * RES, origin[1] + y * RES, origin[0] + (c + 1) * RES,
                       origin[1] + (y + 1) * RES)


def cell_centres(mask: np.ndarray, origin=(-2.0, -3.0)) -> np.ndarray:
    h = mask.shape[0]
    r, c = np.nonzero(mask)
    return shapely.points(origin[0] + (c + 0.5) * RES, origin[1] + (h - 1 - r + 0.5) * RES)


def clear_points(img: np.ndarray, cells: int, rng: np.random.Generator
                 ) -> tuple[list[float], list[float]]:
    """A start in the room's left part and a target in its right part, each at least
    ``cells`` cells (in every direction) from any blocked cell."""
    b = blocked_cells(img)
    grown = b.copy()
    for dr in range(-cells, cells + 1):
        for dc in range(-cells, cells + 1):
            grown |= np.roll(np.roll(b, dr, axis=0), dc, axis=1)
    h, w = img.shape
    r, c = np.nonzero(~grown)
    pick = []
    for side in (c < w * 0.4, c > w * 0.6):
        k = int(rng.choice(np.flatnonzero(side)))
        pick.append([-2.0 + (c[k] + 0.5) * RES, -3.0 + (h - 1 - r[k] + 0.5) * RES])
    return pick[0], pick[1]


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), unknown=st.sampled_from(["occupied", "free"]))
def test_obstacles_cover_every_blocked_cell_and_stay_within_a_cell(tmp_path_factory, seed,
                                                                  unknown):
    img = slam_image(seed, size=80)
    path = write_map(tmp_path_factory.mktemp("map"), img)
    start, target = clear_points(img, 1, np.random.default_rng(seed))
    scene = load_scene(path, start=start, target=target, unknown=unknown)
    got = shapely.union_all(scene.obstacles)
    mask = blocked_cells(img, unknown == "occupied")
    cells = shapely.union_all(cell_boxes(mask))
    # every cell square entirely (the corner joins and filled pockets only add): its centre
    # inside, half a cell from the outline, and nothing of it outside but rounding
    centres = cell_centres(mask)
    assert shapely.contains(got, centres).all()
    assert shapely.distance(centres, got.boundary).min() >= 0.5 * RES - 1e-9
    assert cells.difference(got).area < 1e-12
    # and no more than a cell outside the blocked cells, once their corner touches are joined
    # (here: both free cells of such a 2 x 2 window, a superset) and enclosed pockets filled
    joined = mask.copy()
    for _ in range(mask.size):
        a, r, c, d = joined[:-1, :-1], joined[:-1, 1:], joined[1:, :-1], joined[1:, 1:]
        touch = (a & d & ~r & ~c) | (r & c & ~a & ~d)
        if not touch.any():
            break
        for view in (a, r, c, d):
            view |= touch
    cells = shapely.union_all(cell_boxes(joined))
    filled = shapely.union_all([shapely.Polygon(p.exterior) for p in shapely.get_parts(cells)])
    allowed = filled.buffer(TOLERANCE * RES * (1 + 1e-6))
    assert got.difference(allowed).area < 1e-9


@pytest.mark.parametrize("seed", [1, 7, 2026])
def test_paths_keep_the_radius_from_every_blocked_cell_centre(tmp_path, capsys, seed):
    """Dijkstra's, the exact global optimum's and the colony's path of ``solve --json`` keep the
    robot radius R (in fact R + half a cell) from the centre of every occupied or unknown
    cell, as a costmap from the same grid would check them."""
    img = slam_image(seed)
    path = write_map(tmp_path, img)
    radius = 0.105
    start, target = clear_points(img, 4, np.random.default_rng(seed))
    args = ["solve", str(path), "--json", "--radius", str(radius), "--start", *map(str, start),
            "--target", *map(str, target), "--iterations", "60", "--seed", "3"]
    assert main(args) == 0, capsys.readouterr().err
    r = json.loads(capsys.readouterr().out)
    centres = cell_centres(blocked_cells(img))
    for name, pts in (("dijkstra", r["dijkstra"]["path"]),
                      ("global", r["optimum"]["global_path"]), ("colony", r["aco"]["path"])):
        d = shapely.distance(centres, shapely.LineString(pts)).min()
        assert d >= radius + 0.5 * RES - 1e-9, (name, d)


def test_unknown_free_keeps_the_radius_from_occupied_cells(tmp_path, capsys):
    img = slam_image(11)
    path = write_map(tmp_path, img)
    start, target = clear_points(img, 4, np.random.default_rng(11))
    assert main(["solve", str(path), "--json", "--unknown", "free", "--radius", "0.1",
                 "--start", *map(str, start), "--target", *map(str, target),
                 "--no-colony"]) == 0
    r = json.loads(capsys.readouterr().out)
    occupied = cell_centres(blocked_cells(img, unknown_blocked=False))
    for pts in (r["dijkstra"]["path"], r["optimum"]["global_path"]):
        assert shapely.distance(occupied, shapely.LineString(pts)).min() >= 0.1 + 0.5 * RES - 1e-9


def _room(size: int = 40) -> np.ndarray:
    img = np.full((size, size), FREE, np.uint8)
    img[:2, :] = img[-2:, :] = img[:, :2] = img[:, -2:] = OCCUPIED
    return img


def test_a_one_cell_door_stays_open_and_a_cell_wide(tmp_path, capsys):
    img = _room()
    img[2:38, 19] = OCCUPIED  # a wall one cell thick across the room
    img[20, 19] = FREE  # with a door one cell wide
    rows, cols = np.mgrid[0:40, 0:40]
    img[(np.abs(rows - cols) <= 1) & (cols < 17) & (rows > 3)] = OCCUPIED  # a slanted wall
    path = write_map(tmp_path, img, "door")
    start, target = [-2 + 5.5 * RES, -3 + 30.5 * RES], [-2 + 34.5 * RES, -3 + 5.5 * RES]
    scene = load_scene(path, start=start, target=target)
    # the door's cell is still entirely free: the passage keeps its cell of width
    door = shapely.box(-2 + 19 * RES, -3 + 19 * RES, -2 + 20 * RES, -3 + 20 * RES)
    assert shapely.union_all(scene.obstacles).intersection(door).area < 1e-12
    assert main(["solve", str(path), "--json", "--no-colony", "--start", *map(str, start),
                 "--target", *map(str, target)]) == 0
    assert json.loads(capsys.readouterr().out)["reachable"]


def test_a_diagonal_corridor_one_cell_wide_stays_open(tmp_path, capsys):
    """Free cells in a staircase (4-connected, one cell wide) between two blocked halves: the
    only way from S to T, and simplifying either side outward would close it."""
    size = 40
    rows, cols = np.mgrid[0:size, 0:size]
    img = np.where((rows - cols == 0) | (rows - cols == 1), FREE, OCCUPIED).astype(np.uint8)
    img[:6, :6] = img[-6:, -6:] = FREE  # a pocket at each end for S and T
    path = write_map(tmp_path, img, "stairs")
    start, target = [-2 + 2.5 * RES, -3 + 37.5 * RES], [-2 + 37.5 * RES, -3 + 2.5 * RES]
    scene = load_scene(path, start=start, target=target)
    cells = shapely.union_all(cell_boxes(blocked_cells(img)))
    assert cells.difference(shapely.union_all(scene.obstacles)).area < 1e-12
    assert main(["solve", str(path), "--json", "--no-colony", "--start", *map(str, start),
                 "--target", *map(str, target)]) == 0
    assert json.loads(capsys.readouterr().out)["reachable"]


def test_simplifying_takes_no_clearance_from_start_and_target(tmp_path):
    """S 1.1 R from the cells, in front of a wide notch one cell deep: the edge that would
    close the notch's mouth would come 0.85 R from S; it is not taken, so S is as valid for
    the obstacles as it is for the cells (R the flag's or the YAML's)."""
    img = _room(40)
    img[30:38, :] = OCCUPIED  # a thick block along the bottom, its top at y = 10 cells
    img[30, 16:24] = FREE  # a notch 8 cells wide and 1 deep
    path = write_map(tmp_path, img, "notch")
    radius = 4 * RES
    start = [-2 + 20 * RES, -3 + 13.4 * RES]  # 4.4 cells above the notch's bottom
    cells = shapely.union_all(cell_boxes(blocked_cells(img)))
    assert cells.distance(shapely.Point(start)) == pytest.approx(1.1 * radius)
    target = [-2 + 30.5 * RES, -3 + 25.5 * RES]
    scene = load_scene(path, start=start, target=target, radius=radius)
    assert scene.radius == radius
    path.write_text(path.read_text() + f"start: {start}\ntarget: {target}\nradius: {radius}\n")
    assert load_scene(path).start == tuple(start)
    # elsewhere the notch is closed: a start far from it sees one straight edge
    far = load_scene(path, start=[-2 + 8.5 * RES, -3 + 30.5 * RES], target=target)
    notch = shapely.box(-2 + 16 * RES, -3 + 9 * RES, -2 + 24 * RES, -3 + 10 * RES)
    assert notch.difference(shapely.union_all(far.obstacles)).area < 1e-12
