"""Own maps everywhere (issue 17): --start/--target before any check in every format, plain
GeoJSON/WKT polygons, standard WKT out, standard input, outputs written whole or reported in one
line, --max-cells, ROS maps written with Pillow at the resolution given."""

from __future__ import annotations

import io
import json
import os
import resource
import signal
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import shapely
import yaml
from PIL import Image

from planner.cli.main import main
from planner.formats.geojson import geojson_from_scene
from planner.formats.load import load_scene
from planner.formats.rosmap import write_map
from planner.formats.wkt import sidecar_text
from planner.formats.write import scene_text
from planner.scene.errors import SceneError

ROOT = Path(__file__).resolve().parent.parent
SQUARES = [[[2, 2], [4, 2], [4, 8], [2, 8]], [[6, 2], [8, 2], [8, 8], [6, 8]]]
FLAGS = ["--start", "0", "5", "--target", "10", "5"]


def _exit(capsys, argv, code, *words):
    assert main(argv) == code
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and "internal error" not in err, err
    for w in words:
        assert w in err, err
    return err


def _ring(r):
    return [*r, r[0]]


PLAIN_GEOJSON = {
    "collection": {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"height": 3},
         "geometry": {"type": "Polygon", "coordinates": [_ring(r)]}} for r in SQUARES]},
    "feature": {"type": "Feature", "properties": None, "geometry": {
        "type": "MultiPolygon", "coordinates": [[_ring(r)] for r in SQUARES]}},
    "multipolygon": {"type": "MultiPolygon", "coordinates": [[_ring(r)] for r in SQUARES]},
    "collection of geometries": {"type": "GeometryCollection", "geometries": [
        {"type": "Polygon", "coordinates": [_ring(r)]} for r in SQUARES]},
}
PLAIN_WKT = {
    "multipolygon": "MULTIPOLYGON (((2 2, 4 2, 4 8, 2 8, 2 2)), ((6 2, 8 2, 8 8, 6 8, 6 2)))",
    "collection": "GEOMETRYCOLLECTION (POLYGON ((2 2, 4 2, 4 8, 2 8, 2 2)),\n"
                  "POLYGON ((6 2, 8 2, 8 8, 6 8, 6 2)))",
    "lines": "POLYGON ((2 2, 4 2, 4 8, 2 8, 2 2))\nPOLYGON ((6 2, 8 2, 8 8, 6 8, 6 2))",
}


@pytest.mark.parametrize("kind", sorted(PLAIN_GEOJSON))
def test_plain_geojson_is_a_scene_with_start_and_target_flags(tmp_path, capsys, kind):
    path = tmp_path / "plain.geojson"
    path.write_text(json.dumps(PLAIN_GEOJSON[kind]))
    _exit(capsys, ["solve", str(path), "--no-colony"], 2, str(path), "--start X Y",
          "--target X Y")
    assert main(["solve", str(path), "--no-colony", "--json", *FLAGS]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["reachable"] and r["start"] == [0.0, 5.0] and r["optimum"]["global_length"] > 10
    scene = load_scene(path, start=(0, 5), target=(10, 5))
    assert len(scene.obstacles) == 2
    assert scene.bounds == (-0.5, 1.5, 10.5, 8.5)  # around the obstacles and the flags' S, T


@pytest.mark.parametrize("kind", sorted(PLAIN_WKT))
def test_plain_wkt_is_a_scene_with_start_and_target_flags(tmp_path, capsys, kind):
    path = tmp_path / "plain.wkt"
    path.write_text(PLAIN_WKT[kind] + "\n")
    _exit(capsys, ["solve", str(path), "--no-colony"], 2, str(path), "--start X Y",
          "--target X Y")
    assert main(["solve", str(path), "--no-colony", "--json", *FLAGS]) == 0
    assert json.loads(capsys.readouterr().out)["reachable"]
    assert len(load_scene(path, start=(0, 5), target=(10, 5)).obstacles) == 2


def test_one_missing_point_names_its_flag(tmp_path, capsys):
    path = tmp_path / "half.geojson"
    data = json.loads(json.dumps(PLAIN_GEOJSON["collection"]))
    data["features"].append({"type": "Feature", "properties": {"role": "start"},
                             "geometry": {"type": "Point", "coordinates": [0, 5]}})
    path.write_text(json.dumps(data))
    err = _exit(capsys, ["solve", str(path)], 2, "role", "target", "--target X Y")
    assert "--start" not in err
    assert load_scene(path, target=[10, 5]).start == (0.0, 5.0)


def test_flags_apply_before_any_check_in_every_format(tmp_path, capsys):
    """A file whose S lies inside an obstacle, or outside its own bounds, is fine once --start
    moves it (JSON, GeoJSON, WKT: flags replace the file's points before the checks)."""
    paper = load_scene("paper")
    bad = paper.to_dict() | {"start": [70, 140]}  # inside obstacle 1
    (tmp_path / "p.json").write_text(json.dumps(bad))
    gj = geojson_from_scene(paper)
    next(f for f in gj["features"] if f["properties"]["role"] == "start")["geometry"] = {
        "type": "Point", "coordinates": [70, 140]}
    (tmp_path / "p.geojson").write_text(json.dumps(gj))
    (tmp_path / "p.wkt").write_text(scene_text(paper, "wkt").replace("POINT (20 180)",
                                                                     "POINT (70 140)"))
    (tmp_path / "p.wkt.json").write_text(sidecar_text(paper))
    for fmt in ("json", "geojson", "wkt"):
        path = tmp_path / f"p.{fmt}"
        _exit(capsys, ["solve", str(path), "--no-colony"], 2, "start", "inside obstacle 1")
        assert main(["solve", str(path), "--no-colony", "--json", "--start", "20", "180"]) == 0
        assert json.loads(capsys.readouterr().out)["start"] == [20.0, 180.0]
        out = tmp_path / f"fixed-{fmt}.json"
        assert main(["convert", str(path), str(out), "--start", "20", "180"]) == 0
        assert load_scene(out).start == (20.0, 180.0)
        capsys.readouterr()


def test_ros_map_without_points_loads_with_them_given(tmp_path, capsys):
    img = np.full((20, 30), 254, np.uint8)
    img[5:15, 12:18] = 0
    Image.fromarray(img, mode="L").save(tmp_path / "m.pgm")
    path = tmp_path / "m.yaml"
    path.write_text("image: m.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n")
    _exit(capsys, ["solve", str(path)], 2, "no start and no target", "--start X Y --target X Y")
    scene = load_scene(path, start=[0.3, 1.0], target=[2.7, 1.0], radius=0.1)
    assert scene.radius == 0.1 and len(scene.obstacles) == 1
    out = tmp_path / "m.json"
    assert main(["convert", str(path), str(out), "--start", "0.3", "1", "--target", "2.7",
                 "1"]) == 0
    assert load_scene(out).target == (2.7, 1.0)
    capsys.readouterr()


# ------------------------------------------------------------------------------ stdin
def _stdin(monkeypatch, data: bytes) -> None:
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(data)))


@pytest.mark.parametrize("fmt", ["json", "geojson", "wkt"])
def test_dash_reads_the_scene_from_standard_input(tmp_path, monkeypatch, capsys, fmt):
    maze = load_scene("maze")
    _stdin(monkeypatch, scene_text(maze, fmt).encode())
    assert main(["solve", "-", "--no-colony", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["source"] == "<stdin>" and r["reachable"] and r["start"] == list(maze.start)
    _stdin(monkeypatch, scene_text(maze, fmt).encode())
    assert main(["convert", "-", str(tmp_path / "m.json")]) == 0
    back = load_scene(tmp_path / "m.json")
    assert back.obstacles == maze.obstacles and back.start == maze.start
    capsys.readouterr()


def test_standard_input_plain_wkt_with_flags_and_refusals(monkeypatch, capsys):
    _stdin(monkeypatch, PLAIN_WKT["multipolygon"].encode())
    assert main(["solve", "-", "--no-colony", "--json", *FLAGS]) == 0
    assert json.loads(capsys.readouterr().out)["reachable"]
    _stdin(monkeypatch, b"image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    _exit(capsys, ["solve", "-"], 2, "<stdin>", "ROS map cannot be read from standard input")
    _stdin(monkeypatch, b'{"name": "x", ')
    _exit(capsys, ["solve", "-"], 2, "<stdin>: invalid JSON")
    _stdin(monkeypatch, b"")
    _exit(capsys, ["convert", "-", "-"], 2, "<stdin>")


def test_dash_through_a_real_pipe():
    text = scene_text(load_scene("paper"), "geojson")
    proc = subprocess.run([sys.executable, "-m", "planner.cli", "solve", "-", "--no-colony"],
                          input=text, capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "229.0611" in proc.stdout  # the paper's Dijkstra, through standard input


# -------------------------------------------------------------------------------- WKT
def test_wkt_output_is_standard_wkt_and_its_sidecar_keeps_the_rest(tmp_path, capsys):
    out = tmp_path / "paper.wkt"
    assert main(["convert", "paper", str(out), "--radius", "2.5"]) == 0
    geom = shapely.from_wkt(out.read_text())  # any WKT reader takes it
    paper = load_scene("paper")
    points = [g for g in geom.geoms if g.geom_type == "Point"]
    polygons = [g for g in geom.geoms if g.geom_type == "Polygon"]
    assert [(p.x, p.y) for p in points] == [paper.start, paper.target]
    assert all(a.equals_exact(b, 0) for a, b in zip(polygons, paper.obstacles))
    side = json.loads((tmp_path / "paper.wkt.json").read_text())
    assert side == {"name": "paper", "description": paper.description,
                    "bounds": [0.0, 0.0, 200.0, 200.0], "radius": 2.5}
    back = load_scene(out)
    assert back.to_dict() == paper.with_radius(2.5).to_dict()
    assert "paper.wkt.json" in capsys.readouterr().err


def test_old_tagged_wkt_still_reads(tmp_path):
    paper = load_scene("paper")
    lines = ["# antlink 0.1", 'NAME "paper"', f"DESCRIPTION {json.dumps(paper.description)}",
             "BOUNDS POLYGON ((0 0, 200 0, 200 200, 0 200, 0 0))", "START POINT (20 180)",
             "TARGET POINT (160 90)"]
    lines += [o.wkt for o in paper.obstacles]
    lines += [f"LINK {shapely.LineString(link).wkt}" for link in paper.links]
    path = tmp_path / "old.wkt"
    path.write_text("\n".join(lines) + "\n")
    assert load_scene(path).to_dict() == paper.to_dict()


def test_a_bad_sidecar_is_one_line(tmp_path, capsys):
    path = tmp_path / "s.wkt"
    path.write_text(scene_text(load_scene("maze"), "wkt"))
    (tmp_path / "s.wkt.json").write_text('{"name": "s", "colour": "red"}')
    _exit(capsys, ["solve", str(path)], 2, "s.wkt.json", "'colour'")
    (tmp_path / "s.wkt.json").write_text('{"bounds": [0, 0, 1]}')
    _exit(capsys, ["solve", str(path)], 2, "bounds")


# -------------------------------------------------------------------- writing outputs
def test_an_output_that_cannot_be_written_is_one_line_exit_1(tmp_path, capsys):
    missing = tmp_path / "no" / "such" / "dir"
    for out in (missing / "p.json", missing / "p.wkt", missing / "p.yaml"):  # (and the PGM)
        _exit(capsys, ["convert", "paper", str(out)], 1, f"{missing}/p.", "cannot write",
              "No such file or directory")
    _exit(capsys, ["scenes", "new", "--random", "3", "--out", str(missing / "r.json")], 1,
          "r.json", "cannot write")
    assert not missing.parent.parent.exists()


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
def test_a_full_disk_is_one_line_exit_1_and_the_device_stays(capsys):
    _exit(capsys, ["convert", "paper", "/dev/full", "--format", "json"], 1, "/dev/full",
          "No space left on device")
    assert Path("/dev/full").is_char_device()  # written in place, never replaced by a file


@pytest.mark.skipif(os.name != "posix", reason="RLIMIT_FSIZE")
def test_a_failed_write_leaves_the_old_file_whole(tmp_path):
    """A write that fails half-way (the file-size limit stands in for a full disk) leaves the
    previous output as it was and no temporary file behind."""
    out = tmp_path / "forest.json"
    out.write_text('{"old": true}\n')

    def limit() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # EFBIG instead of being killed
        resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))

    proc = subprocess.run([sys.executable, "-m", "planner.cli", "convert", "forest", str(out)],
                          capture_output=True, text=True, cwd=ROOT, timeout=120,
                          preexec_fn=limit)
    assert proc.returncode == 1, proc.stderr
    assert proc.stderr.count("\n") == 1 and "forest.json: cannot write" in proc.stderr
    assert out.read_text() == '{"old": true}\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["forest.json"]


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0,
                    reason="root writes into a read-only directory anyway")
def test_a_read_only_directory_is_one_line_exit_1(tmp_path, capsys):
    tmp_path.chmod(0o500)
    try:
        _exit(capsys, ["convert", "paper", str(tmp_path / "p.json")], 1, "p.json",
              "Permission denied")
    finally:
        tmp_path.chmod(0o700)


# ------------------------------------------------------------------------- ROS maps out
def _map(tmp_path: Path, w: int, h: int, res: float, name: str = "m") -> Path:
    rng = np.random.default_rng(5)
    img = np.full((h, w), 254, np.uint8)
    img[:2, :] = img[-2:, :] = img[:, :2] = img[:, -2:] = 0
    img[h // 3:h // 2, w // 4:w // 2] = 0
    img[rng.random(img.shape) < 0.01] = 205
    img[h - 8:h - 3, 3:8] = 254  # S's and T's corners stay free
    img[3:8, w - 8:w - 3] = 254
    Image.fromarray(img, mode="L").save(tmp_path / f"{name}.pgm")
    path = tmp_path / f"{name}.yaml"
    path.write_text(f"image: {name}.pgm\nresolution: {res}\norigin: [-1.5, 2.25, 0]\n"
                    f"start: [{-1.5 + 5.5 * res}, {2.25 + 5.5 * res}]\n"
                    f"target: [{-1.5 + (w - 5.5) * res}, {2.25 + (h - 5.5) * res}]\n")
    return path


def test_a_map_written_back_keeps_its_resolution_origin_and_size(tmp_path, capsys):
    src = _map(tmp_path, 96, 70, 0.05)
    out = tmp_path / "out.yaml"
    assert main(["convert", str(src), str(out)]) == 0
    y = yaml.safe_load(out.read_text())
    assert y["resolution"] == 0.05 and y["origin"][:2] == [-1.5, 2.25]
    assert Image.open(tmp_path / "out.pgm").size == (96, 70)
    a, b = load_scene(src), load_scene(out)
    assert a.bounds == b.bounds
    # every cell occupied before is occupied after (the obstacles cover them)
    before = np.asarray(Image.open(tmp_path / "m.pgm")) < 250
    after = np.asarray(Image.open(tmp_path / "out.pgm")) == 0
    assert not (before & ~after).any()
    assert main(["convert", str(src), str(tmp_path / "c.yaml"), "--resolution", "0.1"]) == 0
    assert yaml.safe_load((tmp_path / "c.yaml").read_text())["resolution"] == 0.1
    capsys.readouterr()


def test_bounds_grow_to_whole_cells_at_the_resolution_given(tmp_path, capsys):
    out = tmp_path / "p.yaml"
    assert main(["convert", "paper", str(out), "--resolution", "0.3"]) == 0
    y = yaml.safe_load(out.read_text())
    assert y["resolution"] == 0.3
    img = np.asarray(Image.open(tmp_path / "p.pgm"))
    assert img.shape == (667, 667)  # ceil(200 / 0.3)
    assert (img[:, -1] == 0).all() and (img[0, :] == 0).all()  # past the field: occupied
    back = load_scene(out)
    assert back.bounds[:2] == (0.0, 0.0) and back.bounds[2] == pytest.approx(667 * 0.3)
    capsys.readouterr()


def _exact_cells(obstacles, bounds, res, w, h) -> np.ndarray:
    """The reference: a cell is occupied when an obstacle covers part of it."""
    xmin, ymin = bounds[:2]
    top = ymin + h * res
    rows, cols = np.mgrid[0:h, 0:w]
    x0 = xmin + cols.ravel() * res
    y0 = top - (rows.ravel() + 1) * res
    boxes = shapely.box(x0, y0, x0 + res, y0 + res)
    union = shapely.union_all(list(obstacles))
    return (shapely.area(shapely.intersection(boxes, union)) > 0).reshape(h, w)


@pytest.mark.parametrize("name, res", [("forest", 2.5), ("concave", 1.7), ("paper", 3.0)])
def test_pillow_writer_marks_exactly_the_cells_an_obstacle_covers_part_of(tmp_path, name, res):
    scene = load_scene(name)
    image = write_map(scene, tmp_path / "m.yaml", res)
    img = np.asarray(Image.open(image))
    h, w = img.shape
    want = _exact_cells(scene.obstacles, scene.bounds, res, w, h)
    xmax, ymax = scene.bounds[2:]
    want[:, (scene.bounds[0] + (np.arange(w) + 1) * res) > xmax + 1e-9] = True
    want[(scene.bounds[1] + (h - np.arange(h)) * res) > ymax + 1e-9, :] = True
    np.testing.assert_array_equal(img == 0, want)


def test_pillow_writer_leaves_holes_free(tmp_path):
    ring = shapely.Polygon([(1, 1), (9, 1), (9, 9), (1, 9)], [[(3, 3), (7, 3), (7, 7), (3, 7)]])
    island = shapely.box(4.5, 4.5, 5.5, 5.5)  # inside the hole: occupied again
    scene = SimpleNamespace(bounds=(0.0, 0.0, 10.0, 10.0), obstacles=(ring, island), name="r",
                            description="", start=(0.5, 0.5), target=(5.0, 3.5), radius=0.0)
    image = write_map(scene, tmp_path / "r.yaml", 0.25)
    img = np.asarray(Image.open(image))
    np.testing.assert_array_equal(img == 0, _exact_cells(scene.obstacles, scene.bounds, 0.25,
                                                         40, 40))


def test_max_cells_bounds_maps_read_and_written(tmp_path, capsys):
    src = _map(tmp_path, 100, 60, 0.05)  # 6000 cells
    _exit(capsys, ["convert", str(src), str(tmp_path / "a.json"), "--max-cells", "5999"], 2,
          "100 x 60 cells", "--max-cells 6000")
    with pytest.raises(SceneError, match="--max-cells"):
        load_scene(src, max_cells=5999)
    assert main(["convert", str(src), str(tmp_path / "a.json"), "--max-cells", "6000"]) == 0
    capsys.readouterr()
    assert len(load_scene(src, max_cells=6000).obstacles) >= 1
    _exit(capsys, ["convert", str(src), str(tmp_path / "b.yaml"), "--resolution", "0.025",
                   "--max-cells", "6000"], 2, "--resolution", "--max-cells")
    assert main(["convert", str(src), str(tmp_path / "b.yaml"), "--resolution", "0.025",
                 "--max-cells", "24000"]) == 0
    capsys.readouterr()
    for bad in ("0", "-5", "x", "1.5"):
        _exit(capsys, ["convert", str(src), str(tmp_path / "c.json"), "--max-cells", bad], 2,
              "--max-cells")
    capsys.readouterr()
