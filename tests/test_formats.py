"""Scene formats: GeoJSON, WKT and ROS maps read like JSON, round trips, one-line refusals."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from planner.atomic import write_files
from planner.cli.main import main
from planner.formats.load import list_scenes, load_scene
from planner.formats.outlines import grid_polygons
from planner.formats.write import scene_files, scene_text
from planner.runs.problem import problem_for
from planner.scene.errors import SceneError
from planner.scene.random import random_scene
from planner.search.route import plan_route

SHIPPED = [p.name for p in list_scenes()]


def _one_line_exit_2(capsys, argv, *words):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    for w in words:
        assert w in err, err
    return err


@pytest.mark.parametrize("name", SHIPPED)
@pytest.mark.parametrize("fmt", ["geojson", "wkt"])
def test_round_trip_is_equal_on_every_shipped_scene(tmp_path, name, fmt):
    scene = load_scene(name)
    for s in (scene, scene.with_radius(0.5 if scene.bounds[2] > 50 else 0.02)):
        mid = tmp_path / f"mid.{fmt}"
        write_files(scene_files(s, mid, fmt))  # WKT: and its sidecar mid.wkt.json
        back = tmp_path / "back.json"
        back.write_text(scene_text(load_scene(mid), "json"))
        again = load_scene(back)
        assert again.to_dict() == s.to_dict()
        assert again.obstacles == s.obstacles and again.links == s.links


def test_convert_chain_through_the_cli(tmp_path, capsys):
    g, w, j = tmp_path / "p.geojson", tmp_path / "p.wkt", tmp_path / "p.json"
    assert main(["convert", "paper", str(g)]) == 0
    assert main(["convert", str(g), str(w)]) == 0
    assert main(["convert", str(w), str(j)]) == 0
    assert load_scene(j).to_dict() == load_scene("paper").to_dict()
    capsys.readouterr()
    assert main(["convert", "paper", "-", "--format", "wkt"]) == 0
    out = capsys.readouterr().out
    # standard WKT (issue 17): S and T are the first two POINTs, the obstacles its POLYGONs;
    # the name and bounds live in the sidecar, which standard output has no room for
    geom = shapely.from_wkt(out)
    assert geom.geom_type == "GeometryCollection" and geom.geoms[0].equals(shapely.Point(20, 180))
    assert [g.geom_type for g in geom.geoms] == ["Point"] * 2 + ["Polygon"] * 4 + \
        ["LineString"] * 20
    # the format is the content's when the extension says nothing (maze: no explicit links,
    # which would need the sidecar's bounds to reach the walls)
    assert main(["convert", "maze", "-", "--format", "wkt"]) == 0
    odd = tmp_path / "scene.txt"
    odd.write_text(capsys.readouterr().out)
    maze = load_scene("maze")
    back = load_scene(odd)
    assert (back.obstacles, back.start, back.target) == (maze.obstacles, maze.start, maze.target)
    odd.write_text(g.read_text())
    assert load_scene(odd).to_dict() == load_scene("paper").to_dict()
    _one_line_exit_2(capsys, ["convert", "paper", str(tmp_path / "x.txt")], "--format")
    _one_line_exit_2(capsys, ["convert", str(j), str(j)], "is the input file")


def test_solve_reads_geojson_with_multipolygons_and_default_bounds(tmp_path, capsys):
    data = {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": None, "geometry": {
            "type": "MultiPolygon", "coordinates": [
                [[[2, 2], [4, 2], [4, 8], [2, 8], [2, 2]]],
                [[[6, 2], [8, 2], [8, 8], [6, 8], [6, 2]]]]}},
        {"type": "Feature", "properties": {"role": "start"},
         "geometry": {"type": "Point", "coordinates": [0, 5, 12.5]}},
        {"type": "Feature", "properties": {"role": "target"},
         "geometry": {"type": "Point", "coordinates": [10, 5]}}]}
    path = tmp_path / "two.geojson"
    path.write_text(json.dumps(data))
    scene = load_scene(path)
    assert len(scene.obstacles) == 2 and scene.name == "two"
    assert scene.bounds == (-0.5, 1.5, 10.5, 8.5)  # the box around all, grown by 5 %
    assert main(["solve", str(path), "--no-colony", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["reachable"] and r["optimum"]["global_length"] >= 10.0


@pytest.mark.parametrize("features, words", [
    ([{"type": "Feature", "geometry": None}], ["feature 1", "geometry"]),
    ([{"type": "Feature", "properties": {}, "geometry": {
        "type": "Polygon", "coordinates": [[[0, 0], [1, 0], [1, 1], [0, 1]]]}}],
     ["feature 1 (Polygon)", "not closed"]),
    ([{"type": "Feature", "properties": {}, "geometry": {
        "type": "Polygon", "coordinates": [[[0, 0], [9, 0], [9, 9], [0, 0]],
                                           [[1, 1], [2, 1], [2, 2], [1, 1]]]}}],
     ["feature 1 (Polygon)", "hole"]),
    ([{"type": "Feature", "properties": {"role": "begin"},
       "geometry": {"type": "Point", "coordinates": [1, 1]}}], ["feature 1", "'begin'"]),
    ([{"type": "Feature", "properties": {}, "geometry": {
        "type": "Polygon", "coordinates": [[[2, 2], [4, 2], ["x", 4], [2, 2]]]}}],
     ["obstacle 1 (feature 1 (Polygon)), vertex 3", "numbers"]),
    ([{"type": "Feature", "properties": {}, "geometry": {
        "type": "Polygon", "coordinates": [[[2, 2], [4, 4], [4, 2], [2, 4], [2, 2]]]}}],
     ["obstacle 1 (feature 1 (Polygon))", "not a simple polygon"]),
    ([], ["no Point feature", "start"]),
])
def test_malformed_geojson_is_one_line_exit_2(tmp_path, capsys, features, words):
    points = [{"type": "Feature", "properties": {"role": r},
               "geometry": {"type": "Point", "coordinates": xy}}
              for r, xy in (("start", [0.5, 0.5]), ("target", [9.5, 9.5]))]
    if words[0] == "no Point feature":
        points = []
    path = tmp_path / "bad.geojson"
    path.write_text(json.dumps({"type": "FeatureCollection", "features": features + points}))
    _one_line_exit_2(capsys, ["solve", str(path), "--no-colony"], str(path), *words)


def test_geojson_that_is_not_a_collection_is_refused(tmp_path, capsys):
    path = tmp_path / "pt.geojson"
    path.write_text(json.dumps({"type": "Point", "coordinates": [1, 2]}))
    _one_line_exit_2(capsys, ["solve", str(path)], "FeatureCollection")
    path.write_text(json.dumps({"name": "x"}))
    _one_line_exit_2(capsys, ["solve", str(path)], "not GeoJSON")


@pytest.mark.parametrize("body, words", [
    ("START POINT (1 1)\nTARGET POINT (9 9)\nPOLYGON ((2 2, 4 2, 4 4 2 2))",
     ["line 3", "invalid WKT"]),
    ("START POINT (1 1)\nTARGET POINT (9 9)\nOBSTACLE POINT (3 3)", ["line 3", "POLYGON"]),
    ("START LINESTRING (1 1, 2 2)\nTARGET POINT (9 9)", ["line 1", "START needs a POINT"]),
    ("START POINT (1 1)\nTARGET POINT (9 9)\nSHAPE POLYGON ((2 2, 4 2, 4 4, 2 2))",
     ["line 3", "'SHAPE'"]),
    ("TARGET POINT (9 9)\nPOLYGON ((2 2, 4 2, 4 4, 2 2))", ["no START"]),
    ("START POINT (1 1)\nTARGET POINT (9 9)\nPOLYGON ((0 0, 9 0, 9 9, 0 0), (5 1, 8 1, 8 4, 5 1))",
     ["line 3", "hole"]),
    ("START POINT (1 1)\nTARGET POINT (9 9)\nBOUNDS POLYGON ((0 0, 10 0, 10 10, 0 0))",
     ["line 3", "axis-aligned rectangle"]),
    ("START POINT (3 3)\nTARGET POINT (9 9)\n\n# a square\nPOLYGON ((2 2, 4 2, 4 4, 2 4, 2 2))",
     ["start", "inside obstacle 1 (line 5)"]),
    ("NAME paper\nSTART POINT (1 1)", ["line 1", "JSON string"]),
])
def test_malformed_wkt_is_one_line_exit_2(tmp_path, capsys, body, words):
    path = tmp_path / "bad.wkt"
    path.write_text(body + "\n")
    _one_line_exit_2(capsys, ["solve", str(path), "--no-colony"], str(path), *words)


# ---------------------------------------------------------------- ROS map_server maps
def _write_map(tmp_path, img: np.ndarray, name="m", image="m.pgm", **keys) -> str:
    Image.fromarray(img.astype(np.uint8), mode="L").save(tmp_path / image)
    y = {"image": image, "resolution": 0.1, "origin": [0.0, 0.0, 0.0], "negate": 0,
         "occupied_thresh": 0.65, "free_thresh": 0.196, **keys}
    (tmp_path / f"{name}.yaml").write_text("\n".join(f"{k}: {json.dumps(v)}"
                                                     for k, v in y.items()) + "\n")
    return str(tmp_path / f"{name}.yaml")


def _cells(img: np.ndarray, res: float, origin=(0.0, 0.0)) -> shapely.Geometry:
    """Every blocked cell as a box, in world coordinates (the reference)."""
    h = img.shape[0]
    rows, cols = np.nonzero(img)
    y0 = h - 1 - rows
    cells = shapely.union_all(shapely.box(cols, y0, cols + 1, y0 + 1))  # exact in cell units
    return shapely.transform(cells, lambda c: np.asarray(origin) + c * res)


def test_ros_map_rectangles_are_exact_and_a_slanted_wall_within_a_cell(tmp_path):
    img = np.full((40, 60), 254)
    img[5:15, 5:25] = 0          # a rectangle
    img[25:35, 40:55] = 0        # another
    rows, cols = np.mgrid[0:40, 0:60]
    band = np.abs((rows - 2) - 0.6 * (cols - 30)) <= 1.2  # a slanted wall
    band &= (cols > 30) & (cols < 55) & (rows < 20)
    img[band] = 0
    path = _write_map(tmp_path, img, origin=[-3.0, 2.0, 0.0], start=[-2.5, 2.5],
                      target=[2.5, 5.5])
    scene = load_scene(path)
    assert scene.bounds == (-3.0, 2.0, 3.0, 6.0)
    truth = _cells(img == 0, 0.1, origin=(-3.0, 2.0))
    got = shapely.union_all(scene.obstacles)
    # within one cell: the outlines differ by at most a cell, so the areas by at most a cell
    # along the outline
    assert got.symmetric_difference(truth).area <= 0.1 * truth.length + 1e-9
    assert shapely.hausdorff_distance(got.boundary, truth.boundary) <= 0.1 * 2 ** 0.5 + 1e-9
    for part in shapely.get_parts(truth):
        if part.area in (pytest.approx(2.0), pytest.approx(1.5)):  # the two rectangles
            assert any(o.equals(part) for o in scene.obstacles)
    # simplified (outward only since the obstacles cover the cells: 31, was 30 or fewer)
    assert sum(len(o.exterior.coords) - 1 for o in scene.obstacles) < 36
    route = plan_route(problem_for(scene).free_space, scene.start, scene.target)
    assert route.reachable


def test_ros_map_unknown_negate_and_walls_around_the_room(tmp_path, capsys):
    img = np.full((30, 30), 254)
    img[:2, :] = img[-2:, :] = img[:, :2] = img[:, -2:] = 0   # walls at the border
    img[10:20, 10:20] = 205                                   # unknown block
    path = _write_map(tmp_path, img, start=[0.5, 0.5], target=[2.5, 2.5])
    scene = load_scene(path)
    blocked = shapely.union_all(scene.obstacles)
    assert blocked.area == pytest.approx(_cells((img == 0) | (img == 205), 0.1).area)
    walls = max(shapely.get_parts(blocked), key=lambda g: g.area)
    assert walls.interiors  # the room inside the walls stays free (pieces share edges)
    free = load_scene(path, unknown="free")
    assert shapely.union_all(free.obstacles).area == pytest.approx(_cells(img == 0, 0.1).area)
    assert main(["solve", path, "--unknown", "free", "--no-colony", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["reachable"]
    # negate: white is occupied (and p = v / 255 is unknown between the thresholds)
    inverted = np.where(img == 0, 255, np.where(img == 205, 100, 0))
    neg = _write_map(tmp_path, inverted, name="neg", image="neg.pgm", negate=1,
                     start=[0.5, 0.5], target=[2.5, 2.5])
    assert shapely.union_all(load_scene(neg).obstacles).equals(blocked)


def test_ros_map_start_target_from_the_flags(tmp_path, capsys):
    img = np.full((20, 20), 254)
    img[5:15, 8:12] = 0
    path = _write_map(tmp_path, img)
    _one_line_exit_2(capsys, ["solve", path], "no start", "--start")
    assert main(["solve", path, "--start", "0.2", "1", "--target", "1.8", "1", "--no-colony",
                 "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["reachable"] and r["start"] == [0.2, 1.0]


@pytest.mark.parametrize("yaml_text, words", [
    ("image: m.pgm\nresolution: [0.1\n", ["invalid YAML", "line"]),
    ("just a string", ["mapping"]),
    ("resolution: 0.1\norigin: [0, 0, 0]\n", ["missing 'image'"]),
    ("image: m.pgm\norigin: [0, 0, 0]\n", ["missing 'resolution'"]),
    ("image: m.pgm\nresolution: -1\norigin: [0, 0, 0]\n", ["'resolution'"]),
    ("image: m.pgm\nresolution: 0.1\norigin: [0, 0, 0.5]\n", ["yaw"]),
    ("image: m.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nmode: raw\n", ["'mode'"]),
    ("image: m.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nfree_thresh: 0.9\n", ["free_thresh"]),
    ("image: none.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n", ["image", "no such file"]),
    ("image: junk.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n", ["junk.pgm", "image"]),
    ("image: cut.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n", ["cut.pgm"]),
    ("image: huge.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n", ["huge.pgm", "limit"]),
])
def test_malformed_ros_maps_are_one_line_exit_2(tmp_path, capsys, yaml_text, words):
    Image.fromarray(np.full((10, 10), 254, np.uint8), mode="L").save(tmp_path / "m.pgm")
    (tmp_path / "junk.pgm").write_bytes(b"not an image at all")
    (tmp_path / "cut.pgm").write_bytes(b"P5\n10 10\n255\n" + b"\x00" * 20)  # truncated
    (tmp_path / "huge.pgm").write_bytes(b"P5\n5000 5000\n255\n" + b"\x00" * 100)
    path = tmp_path / "bad.yaml"
    extra = "start: [0.5, 0.5]\ntarget: [0.6, 0.6]\n" if "image:" in yaml_text else ""
    path.write_text(yaml_text + extra)
    _one_line_exit_2(capsys, ["solve", str(path), "--no-colony"], str(path), *words)


def test_grid_polygons_join_diagonal_touches_and_keep_holes_with_points():
    b = np.zeros((6, 6), dtype=bool)
    b[1, 1] = b[2, 2] = True  # touching only at a corner: joined into one obstacle
    polys = grid_polygons(b)
    assert len(polys) == 1 and polys[0].area >= 1.5  # an L of 3 cells, simplified
    ring = np.zeros((7, 7), dtype=bool)
    ring[1:6, 1:6] = True
    ring[2:5, 2:5] = False
    assert shapely.union_all(grid_polygons(ring)).area == pytest.approx(25.0)  # filled
    kept = grid_polygons(ring, [shapely.Point(3.5, 3.5)])
    assert shapely.union_all(kept).area == pytest.approx(16.0)
    assert all(not p.interiors for p in kept)


def test_shipped_ros_map_is_listed_and_solves(capsys):
    assert any(p.name == "warehouse.yaml" for p in list_scenes())
    assert main(["solve", "warehouse", "--no-colony", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["reachable"] and r["radius"] == 0.1
    with pytest.raises(SceneError, match="robot radius"):
        load_scene("warehouse", start=[0.05 + 0.1, 0.5])  # inside the wall's clearance


def test_ros_map_yaml_alias_bomb_is_refused_without_expanding(tmp_path, capsys):
    Image.fromarray(np.full((10, 10), 254, np.uint8), mode="L").save(tmp_path / "m.pgm")
    levels = ["a0: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    levels += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, 9)]
    path = tmp_path / "bomb.yaml"
    path.write_text("\n".join(levels) + "\nimage: m.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n"
                    "start: [*a8, *a8]\ntarget: [0.5, 0.5]\n")
    _one_line_exit_2(capsys, ["solve", str(path)], "'start' must be [x, y]", "a list")


@settings(max_examples=15, deadline=None)
@given(n=st.integers(0, 20), seed=st.integers(0, 2**32 - 1),
       radius=st.sampled_from([0.0, 0.25, 1.5]), fmt=st.sampled_from(["geojson", "wkt"]))
def test_random_scenes_round_trip_exactly(n, seed, radius, fmt):
    scene = random_scene(n, seed).with_radius(radius)
    with tempfile.TemporaryDirectory() as d:
        mid = Path(d) / f"s.{fmt}"
        write_files(scene_files(scene, mid, fmt))
        assert load_scene(mid).to_dict() == scene.to_dict()


def test_convert_to_a_ros_map_and_back(tmp_path, capsys):
    out = tmp_path / "paper.yaml"
    assert main(["convert", "paper", str(out), "--resolution", "0.5"]) == 0
    assert (tmp_path / "paper.pgm").exists()
    back = load_scene(out)
    paper = load_scene("paper")
    assert back.bounds == paper.bounds and back.start == paper.start
    # a cell is occupied when an obstacle covers part of it, and reading simplifies by one
    # cell: the outlines agree within two cells, the areas within a cell along the outline
    real = shapely.union_all(paper.obstacles)
    mapped = shapely.union_all(back.obstacles)
    assert shapely.hausdorff_distance(mapped, real, densify=0.1) <= 2 * 0.5 * 2 ** 0.5
    assert real.difference(mapped).area <= 0.5 * real.length
    assert mapped.difference(real).area <= 0.5 * 2 ** 0.5 * real.length
    route = plan_route(problem_for(back).free_space, back.start, back.target)
    assert route.global_opt.length >= 168.3719  # the map can only be longer
    capsys.readouterr()
    _one_line_exit_2(capsys, ["convert", "paper", str(tmp_path / "f.yaml"), "--resolution",
                              "0.01"], "more than the limit", "--resolution")
    _one_line_exit_2(capsys, ["convert", "paper", str(tmp_path / "p.json"), "--resolution",
                              "1"], "--resolution is for a ROS map")
    # S just above obstacle 1's edge lies in a cell the obstacle partly covers at 4 m a cell
    _one_line_exit_2(capsys, ["convert", "paper", str(tmp_path / "c.yaml"), "--resolution",
                              "4", "--start", "40.5", "143.9"], "does not read back",
                     "finer --resolution")
