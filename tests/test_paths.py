"""Paths a robot can use (issue 17 item 4): cleaning, the CSV / GeoJSON / nav_msgs/Path
writers, atomic files, ``antlink solve --path-out`` and the viewer's path downloads.

The central property: on every shipped scene and on random scenes, the written paths
(colony, Dijkstra, global) have no zero-length segments, start at S, end at T and keep the
robot radius from every obstacle and wall (radius 0 and a positive radius)."""

from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
import shapely
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import planner
from planner.atomic import write_files
from planner.cli.main import main
from planner.formats.load import list_scenes, load_scene
from planner.geometry import tolerance
from planner.runs.paths import (
    PathFormatError,
    clean_path,
    csv_text,
    geojson_feature,
    nav_path,
    path_format,
    zero_segments,
)
from planner.scene.cspace import clearance
from planner.scene.model import Scene
from planner.scene.random import random_scene
from tests.support.helpers import path_is_free
from tests.support.viewer_fixtures import wait_for

KINDS = ("colony", "dijkstra", "global")
SUFFIXES = (".csv", ".geojson", ".yaml")
FAST = {"ants": 10, "iterations": 30}


# ---------------------------------------------------------------------------- clean_path
def test_clean_path_drops_repeated_points_and_keeps_the_ends():
    pts = [(0, 0), (0, 0), (1, 0), (1, 0), (1, 0), (2, 1), (2, 1)]
    out = clean_path(pts)
    assert out.tolist() == [[0, 0], [1, 0], [2, 1]]
    assert not out.flags.writeable


def test_clean_path_within_tolerance_ends_exactly_at_the_last_point():
    pts = [(0, 0), (1, 0), (2, 0), (2 + 1e-12, 0)]
    out = clean_path(pts, tol=1e-9)
    assert out.tolist() == [[0, 0], [1, 0], [2 + 1e-12, 0]]


def test_clean_path_of_s_equal_t_is_one_point_and_empty_stays_empty():
    assert clean_path([(3, 4), (3, 4)]).tolist() == [[3, 4]]
    assert clean_path([(3, 4), (3, 4 + 1e-12)], tol=1e-9).tolist() == [[3, 4]]
    assert clean_path(np.zeros((0, 2))).shape == (0, 2)
    assert clean_path([]).shape == (0, 2)


@pytest.mark.parametrize("bad", [[[1, 2, 3]], [[0, 0], [math.nan, 1]], [[0, 0], [math.inf, 1]]])
def test_clean_path_refuses_malformed_points(bad):
    with pytest.raises(ValueError):
        clean_path(bad)


def test_clean_path_refuses_a_negative_tolerance():
    with pytest.raises(ValueError, match="tol"):
        clean_path([(0, 0), (1, 1)], tol=-1.0)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.integers(-3, 3), st.integers(-3, 3)), min_size=1, max_size=12),
       st.lists(st.integers(1, 3), min_size=12, max_size=12))
def test_clean_path_property(points, repeats):
    """Any path with repeated points: the result has no short segment, starts at the first
    point, ends at the last (unless it is one point), and visits the same points in order."""
    raw = [p for p, k in zip(points, repeats) for _ in range(k)]
    out = clean_path(raw, tol=0.5)
    assert zero_segments(out, 0.5) == 0
    assert tuple(out[0]) == raw[0]
    if len(out) > 1:
        assert tuple(out[-1]) == raw[-1]
    else:
        assert all(math.dist(p, raw[0]) <= 0.5 for p in raw)
    distinct = [p for i, p in enumerate(raw) if i == 0 or p != raw[i - 1]]
    assert [tuple(p) for p in out.tolist()] == distinct[:len(out) - 1] + [raw[-1]] \
        or len(out) == 1
    assert clean_path(out, 0.5).tolist() == out.tolist()  # idempotent


def test_clean_path_re_checks_the_point_before_t():
    """The kept point before T within tol of T goes, not just replaced by T."""
    assert clean_path([(0, 0), (1.5, 0), (2.4, 0)], 1.0).tolist() == [[0, 0], [2.4, 0]]
    assert clean_path([(0, 0), (5, 0), (5.9, 0), (4.1, 0)], 1.0).tolist() == \
        [[0, 0], [5.9, 0], [4.1, 0]]


_coord = st.floats(-4.0, 4.0, allow_nan=False, allow_infinity=False)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(_coord, _coord), min_size=2, max_size=12),
       st.floats(0.0, 2.0, allow_nan=False))
def test_clean_path_property_on_float_points(raw, tol):
    """Any float path: no segment of tol or shorter, S and T exactly, and every dropped
    point within tol of a kept one; S and T within tol (S == T) give the one point [S]."""
    out = clean_path(raw, tol)
    s, t = raw[0], raw[-1]
    assert tuple(out[0]) == s
    if math.dist(s, t) <= tol and len(out) == 1:
        assert out.tolist() == [list(s)]
        return
    assert len(out) >= 2 and tuple(out[-1]) == t
    assert zero_segments(out, tol) == 0
    kept = [tuple(p) for p in out.tolist()]
    assert all(min(math.dist(p, k) for k in kept) <= tol for p in raw)
    assert clean_path(out, tol).tolist() == out.tolist()  # idempotent


def test_the_papers_colony_path_had_3_zero_length_segments_of_7_and_now_none():
    r = planner.plan("paper")
    raw = r.data["aco"]["path"]
    tol = tolerance(r.scene.bounds)
    assert (zero_segments(raw, tol), len(raw) - 1) == (3, 7)
    assert zero_segments(r.path, tol) == 0 and len(r.path) - 1 == 4
    assert r.path.tolist() == [[20, 180], [60, 160], [100, 140], [140, 100], [160, 90]]


# ------------------------------------------------------------------------------- writers
def test_csv_text():
    text = csv_text([(0.1, 2), (3, 4.25)])
    assert text == "x,y\n0.1,2.0\n3.0,4.25\n"
    assert [r for r in csv.DictReader(io.StringIO(text))] == [
        {"x": "0.1", "y": "2.0"}, {"x": "3.0", "y": "4.25"}]


def test_geojson_feature_is_a_linestring_feature_or_a_point_for_one_point():
    f = geojson_feature([(0, 0), (1, 1)], {"length": 1.4})
    assert f == {"type": "Feature", "properties": {"length": 1.4},
                 "geometry": {"type": "LineString", "coordinates": [[0, 0], [1, 1]]}}
    assert shapely.geometry.shape(f["geometry"]).length == pytest.approx(math.sqrt(2))
    assert geojson_feature([(2, 3)])["geometry"] == {"type": "Point", "coordinates": [2, 3]}
    with pytest.raises(ValueError, match="no path"):
        geojson_feature(np.zeros((0, 2)))


def test_nav_path_poses_face_the_next_point_and_the_last_keeps_its_heading():
    pts = [(0, 0), (1, 0), (1, 2), (-1, 2)]
    msg = nav_path(pts, frame_id="odom", stamp=12.5)
    assert msg["header"] == {"frame_id": "odom", "stamp": {"sec": 12, "nanosec": 500_000_000}}
    yaws = [math.atan2(b[1] - a[1], b[0] - a[0]) for a, b in zip(pts, pts[1:])]
    yaws.append(yaws[-1])
    assert len(msg["poses"]) == 4
    for pose, (x, y), yaw in zip(msg["poses"], pts, yaws):
        assert pose["header"] == msg["header"]
        assert pose["pose"]["position"] == {"x": x, "y": y, "z": 0.0}
        q = pose["pose"]["orientation"]
        assert math.hypot(q["x"], q["y"], q["z"], q["w"]) == pytest.approx(1.0)
        assert q["x"] == q["y"] == 0.0
        assert 2 * math.atan2(q["z"], q["w"]) == pytest.approx(yaw)
    one = nav_path([(5, 5)])
    assert one["poses"][0]["pose"]["orientation"] == {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}


@pytest.mark.parametrize("name, fmt", [("a.csv", "csv"), ("a.GeoJSON", "geojson"),
                                       ("a.json", "geojson"), ("a.yaml", "nav_path"),
                                       ("dir.x/a.yml", "nav_path")])
def test_path_format_by_extension(name, fmt):
    assert path_format(name) == fmt


@pytest.mark.parametrize("name, shown", [("a.txt", "'.txt'"), ("a", "no extension"),
                                         ("/dev/full", "no extension")])
def test_path_format_refuses_other_extensions_naming_them_and_the_allowed(name, shown):
    with pytest.raises(PathFormatError) as info:
        path_format(name)
    msg = str(info.value)
    assert shown in msg and ".csv" in msg and ".geojson" in msg and ".yaml" in msg
    assert "\n" not in msg


# ------------------------------------------------------------------------- atomic files
# planner.atomic.write_files is the one writer of scene, map and path files.
def test_write_files_replaces_the_whole_file_and_leaves_no_temporary(tmp_path):
    f = tmp_path / "p.csv"
    f.write_text("old")
    write_files({f: b"new\n"})
    assert f.read_text() == "new\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.csv"]


def test_write_files_keeps_the_old_file_when_the_write_fails(tmp_path, monkeypatch):
    """A full disk during the write (injected at the flush to disk): the old file stays whole
    and the temporary one is removed."""
    import errno

    f = tmp_path / "p.csv"
    f.write_text("old content")

    def full(_fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(OSError) as info:
        write_files({f: b"new content that does not fit"})
    assert info.value.filename == str(f) and info.value.errno == errno.ENOSPC
    assert f.read_text() == "old content"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.csv"]


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
def test_write_files_to_a_full_device_names_the_file(tmp_path):
    link = tmp_path / "full.csv"
    link.symlink_to("/dev/full")
    with pytest.raises(OSError) as info:
        write_files({link: b"x,y\n"})
    assert "No space" in str(info.value) and info.value.filename == str(link)
    assert link.is_symlink()  # the device written in place, the link not replaced by a file


def test_write_files_into_a_missing_directory_names_the_file(tmp_path):
    with pytest.raises(FileNotFoundError) as info:
        write_files({tmp_path / "nope" / "p.csv": b"x"})
    assert info.value.filename == str(tmp_path / "nope" / "p.csv")


def test_write_files_through_a_symlink_replaces_its_target_and_keeps_the_link(tmp_path):
    real = tmp_path / "real.csv"
    real.write_text("old")
    link = tmp_path / "link.csv"
    link.symlink_to(real)
    write_files({link: b"new"})
    assert link.is_symlink() and real.read_text() == "new"


def test_write_files_keeps_an_existing_files_mode(tmp_path):
    f = tmp_path / "p.csv"
    f.write_text("old")
    f.chmod(0o640)
    write_files({f: b"new"})
    assert f.stat().st_mode & 0o777 == 0o640


# --------------------------------------------------------- the property, on written files
def read_back(path: Path) -> np.ndarray:
    """The points of a written path file, read as a robot's software would."""
    if path.suffix == ".csv":
        rows = list(csv.DictReader(path.open()))
        return np.array([[float(r["x"]), float(r["y"])] for r in rows])
    if path.suffix == ".geojson":
        geom = json.loads(path.read_text())["geometry"]
        coords = geom["coordinates"]
        return np.array(coords if geom["type"] == "LineString" else [coords], dtype=float)
    poses = yaml.safe_load(path.read_text())["poses"]
    return np.array([[p["pose"]["position"]["x"], p["pose"]["position"]["y"]] for p in poses])


def check_written(r: planner.Result, tmp_path: Path) -> None:
    """Every kind of path, written in every format and read back: no zero-length segment,
    S first, T last, at least the radius from every real obstacle and wall."""
    scene = r.scene
    tol = tolerance(scene.bounds)
    slack = 1e-9 * max(scene.bounds[2] - scene.bounds[0], scene.bounds[3] - scene.bounds[1])
    obstacles = np.array(scene.obstacles, dtype=object)
    for which in KINDS:
        for suffix in SUFFIXES:
            f = r.save(tmp_path / f"{scene.name}-{which}{suffix}", which)
            pts = read_back(f)
            assert np.array_equal(pts, r.path_of(which)), (which, suffix)
            assert len(pts) >= 2
            seg = np.hypot(*np.diff(pts, axis=0).T)
            assert (seg > tol).all(), (scene.name, which, suffix, seg.min())
            assert tuple(pts[0]) == r.start and tuple(pts[-1]) == r.target
            if len(obstacles):
                lines = [shapely.LineString(p) for p in zip(pts[:-1], pts[1:])]
                d = shapely.distance(obstacles[:, None], np.array(lines, dtype=object)[None])
                assert d.min() >= scene.radius - slack, (scene.name, which, d.min())
            assert clearance(scene, pts) >= scene.radius - slack
            if scene.radius == 0:
                assert path_is_free(scene, pts), (scene.name, which)


def positive_radius(scene: Scene) -> float:
    """A radius S and T allow: half their clearance, at most 0.5 % of the field."""
    xmin, ymin, xmax, ymax = scene.bounds
    room = min(clearance(scene, [scene.start]), clearance(scene, [scene.target]))
    return float(f"{min(0.5 * room, 0.005 * max(xmax - xmin, ymax - ymin)):.3g}")


SHIPPED = [p.stem for p in list_scenes()]


@pytest.mark.parametrize("name", SHIPPED)
def test_written_paths_on_every_shipped_scene(name, tmp_path):
    scene = load_scene(name)
    for radius in sorted({0.0, scene.radius, positive_radius(scene)}):
        r = planner.plan(scene, radius=radius, **FAST)
        assert r.reachable and r.scene.radius == radius
        check_written(r, tmp_path)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(n=st.integers(0, 12), seed=st.integers(0, 2**31 - 1), radius_share=st.sampled_from(
    [0.0, 0.5]))
def test_written_paths_on_random_scenes(n, seed, radius_share, tmp_path):
    scene = random_scene(n, seed)
    radius = positive_radius(scene) if radius_share else 0.0
    r = planner.plan(scene, radius=radius, **FAST)
    if r.reachable:  # a random scene with a radius may close every way
        check_written(r, tmp_path)


# ----------------------------------------------------------------------- --path-out (CLI)
@pytest.mark.parametrize("suffix", SUFFIXES)
def test_path_out_writes_what_result_save_writes(suffix, tmp_path, capsys):
    f = tmp_path / f"cli{suffix}"
    assert main(["solve", "paper", "--path-out", str(f)]) == 0
    out = capsys.readouterr().out
    assert "168.3719" in out  # the table is printed as without --path-out
    ref = planner.plan("paper").save(tmp_path / f"api{suffix}")
    assert f.read_bytes() == ref.read_bytes()


def test_path_out_on_a_ros_map_without_start_and_target(tmp_path, capsys):
    """A ROS map whose YAML has no start, target or radius (a SLAM map): S, T and the radius
    by flag; all three formats keep the radius from the map's obstacles."""
    shipped = Path(load_scene("warehouse").source)
    lines = [ln for ln in shipped.read_text().splitlines()
             if not ln.startswith(("start:", "target:", "radius:"))]
    (tmp_path / "map.yaml").write_text("\n".join(lines) + "\n")
    (tmp_path / "warehouse.pgm").write_bytes(shipped.with_name("warehouse.pgm").read_bytes())
    for suffix in SUFFIXES:
        f = tmp_path / f"w{suffix}"
        assert main(["solve", str(tmp_path / "map.yaml"), "--start", "0.4", "0.4", "--target",
                     "5.6", "3.0", "--radius", "0.1", "--path-out", str(f),
                     "--iterations", "20"]) == 0, capsys.readouterr().err
        pts = read_back(f)
        assert tuple(pts[0]) == (0.4, 0.4) and tuple(pts[-1]) == (5.6, 3.0)
        assert zero_segments(pts, 0.0) == 0
        scene = load_scene(tmp_path / "map.yaml", start=(0.4, 0.4), target=(5.6, 3.0))
        assert clearance(scene, pts) >= 0.1 - 1e-9
    capsys.readouterr()


@pytest.mark.parametrize("which", KINDS)
def test_path_of_picks_the_path(which, tmp_path, capsys):
    f = tmp_path / "p.geojson"
    assert main(["solve", "paper", "--path-out", str(f), "--path-of", which, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    feature = json.loads(f.read_text())
    raw = {"colony": data["aco"]["path"], "dijkstra": data["dijkstra"]["path"],
           "global": data["optimum"]["global_path"]}[which]
    assert feature["geometry"]["coordinates"] == clean_path(raw).tolist()
    assert feature["properties"]["which"] == which and feature["properties"]["scene"] == "paper"


def test_path_of_dijkstra_works_without_the_colony(tmp_path, capsys):
    f = tmp_path / "d.csv"
    assert main(["solve", "paper", "--no-colony", "--path-of", "dijkstra",
                 "--path-out", str(f)]) == 0
    assert f.read_text().splitlines()[0] == "x,y" and len(f.read_text().splitlines()) == 9
    capsys.readouterr()


def test_frame_id_goes_into_the_nav_path(tmp_path, capsys):
    f = tmp_path / "p.yaml"
    assert main(["solve", "paper", "--path-out", str(f), "--frame-id", "odom"]) == 0
    msg = yaml.safe_load(f.read_text())
    assert msg["header"]["frame_id"] == "odom"
    assert {p["header"]["frame_id"] for p in msg["poses"]} == {"odom"}
    capsys.readouterr()


@pytest.mark.parametrize("argv, words", [
    (["--path-out", "p.txt"], ["'.txt'", ".csv", ".geojson", ".yaml"]),
    (["--path-out", "p"], ["no extension"]),
    (["--path-out", "p.csv", "--no-colony"], ["--path-of colony", "--no-colony"]),
    (["--path-of", "global"], ["--path-of global needs --path-out"]),
    (["--path-of", "best", "--path-out", "p.csv"], ["--path-of", "best"]),
])
def test_bad_path_requests_are_one_line_and_exit_2(argv, words, tmp_path, capsys,
                                                    monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["solve", "paper", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and all(w in err for w in words), err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("target", ["missing/p.csv", "afile/p.csv", "full.csv"])
def test_an_unwritable_path_file_is_one_line_naming_it_and_exit_1(target, tmp_path, capsys):
    (tmp_path / "afile").write_text("")
    (tmp_path / "full.csv").symlink_to("/dev/full")
    f = tmp_path / target
    assert main(["solve", "paper", "--path-out", str(f)]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{f}: cannot write: " in err, err
    assert "bug" not in err and "Traceback" not in err


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only directories")
def test_a_read_only_directory_is_exit_1(tmp_path, capsys):
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(0o500)
    try:
        assert main(["solve", "paper", "--path-out", str(d / "p.csv")]) == 1
        assert str(d / "p.csv") in capsys.readouterr().err
    finally:
        d.chmod(0o700)


def test_no_path_writes_no_file_and_exits_3(tmp_path, capsys):
    boxed = {"name": "boxed", "bounds": [0, 0, 10, 10], "start": [1, 1], "target": [5, 5],
             "obstacles": [[[3, 3], [7, 3], [7, 4], [3, 4]], [[3, 6], [7, 6], [7, 7], [3, 7]],
                           [[3, 4], [4, 4], [4, 6], [3, 6]], [[6, 4], [7, 4], [7, 6], [6, 6]]]}
    scene = tmp_path / "boxed.json"
    scene.write_text(json.dumps(boxed))
    f = tmp_path / "p.csv"
    assert main(["solve", str(scene), "--path-out", str(f)]) == 3
    assert "no path file written" in capsys.readouterr().err
    assert not f.exists()


# ----------------------------------------------------------------- the viewer's downloads
def _download(browser, s, which: str, button: str) -> tuple[str, bytes]:
    """Pick a path, press a download button; the file the browser receives."""
    before = len(browser.of_type("FileTransferStartDownload"))
    browser.set_value(s.panels.path_which, which)
    wait_for(lambda: s.panels.path_which.value == which)
    browser.set_value(s.panels.path_download, button)  # a button group's value: the button
    start = wait_for(lambda: browser.of_type("FileTransferStartDownload")[before:])[0]
    uuid = start["transfer_uuid"]

    def content():
        parts = [p for p in browser.of_type("FileTransferPart") if p["transfer_uuid"] == uuid]
        data = b"".join(p["content"] for p in sorted(parts, key=lambda p: p["part_index"]))
        return data if len(data) == start["size_bytes"] else None

    return start["filename"], wait_for(content)


def _run_to_end(browser, s) -> None:
    browser.set_value(s.panels.params["iterations"], 20)
    wait_for(lambda: s.params.iterations == 20)
    browser.set_value(s.panels.unlimited, True)
    browser.set_value(s.panels.animate, False)
    browser.click(s.panels.play)
    wait_for(lambda: s.phase == "done")
    assert s.wait_idle(30)


def test_viewer_downloads_the_current_path_in_three_formats(tab, tmp_path):
    browser, s, _ = tab
    _run_to_end(browser, s)
    snap = s.snapshot
    expected = clean_path(snap.best_path, tolerance(s.scene.bounds))
    for button, suffix in (("CSV", ".csv"), ("GeoJSON", ".geojson"), ("nav_msgs YAML", ".yaml")):
        name, data = _download(browser, s, "colony (best so far)", button)
        assert name == f"paper-colony-path{suffix}"
        f = tmp_path / name
        f.write_bytes(data)
        assert np.array_equal(read_back(f), expected)
    assert s.errors == 0


def test_viewer_download_equals_result_save(tab, tmp_path):
    """The Dijkstra and global paths of the paper, from the browser and from the library:
    the same writers, the same bytes."""
    browser, s, _ = tab
    assert s.wait_idle(30)
    r = planner.plan("paper", colony=False)
    for label, which in (("Dijkstra", "dijkstra"), ("global optimum", "global")):
        name, data = _download(browser, s, label, "GeoJSON")
        assert name == f"paper-{which}-path.geojson"
        assert data == r.save(tmp_path / name, which).read_bytes()


def test_viewer_download_before_the_colony_says_what_to_do(tab):
    browser, s, _ = tab
    assert s.wait_idle(30)
    assert s.phase == "dijkstra" and s.snapshot is None  # a new tab waits for Play
    browser.set_value(s.panels.path_which, "colony (best so far)")
    wait_for(lambda: s.panels.path_which.value == "colony (best so far)")
    browser.set_value(s.panels.path_download, "CSV")
    wait_for(lambda: "No path to download" in browser.notifications())
    assert not browser.of_type("FileTransferStartDownload") and s.errors == 0
