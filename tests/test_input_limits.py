"""Malformed and extreme input, end to end: every case is a real ``antlink`` process.

Each bad input must exit 2 with one line on stderr and no traceback; each legal one must solve.
The subprocess timeout is the time limit (a FIFO that blocked or a 50 MB file read into memory
would run past it); nothing here measures time otherwise.
"""

from __future__ import annotations

import codecs
import json
import os
import subprocess
import sys

import pytest

from tests.support.big_scenes import grid_forest_scene, star_polygon_scene
from tests.support.helpers import ROOT, paper_dict

LIMIT_S = 60  # generous for a loaded 2-core machine; a hang or a 50 MB parse would exceed it

SQUARE = [[4, 4], [6, 4], [6, 6], [4, 6]]


def scene(**changes) -> dict:
    data = {"name": "t", "description": "", "bounds": [0, 0, 10, 10], "obstacles": [SQUARE],
            "start": [1, 1], "target": [9, 9]}
    data.update(changes)
    return data


def text(**changes) -> str:
    return json.dumps(scene(**changes))


def scaled_paper(scale: float, shift: float = 0.0) -> dict:
    """The paper scene (automatic links) with every coordinate c -> c * scale + shift."""
    data = paper_dict()
    del data["links"]

    def f(p):
        return [c * scale + shift for c in p]

    data["bounds"] = f(data["bounds"][:2]) + f(data["bounds"][2:])
    data["obstacles"] = [[f(p) for p in o] for o in data["obstacles"]]
    data["start"], data["target"] = f(data["start"]), f(data["target"])
    return data


def antlink(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "planner.cli", *args], capture_output=True,
                          text=True, timeout=LIMIT_S, cwd=ROOT, env=env)


def assert_refused(proc: subprocess.CompletedProcess, expected: str) -> None:
    err = proc.stderr
    assert proc.returncode == 2, (proc.returncode, err[-2000:])
    assert "Traceback" not in err
    assert len(err.splitlines()) == 1, err
    assert err.startswith("antlink"), err
    assert expected in err, err


# ---------------------------------------------------------------------------------- files
# name -> (file content: str (UTF-8) or bytes, expected fragment of the one-line error)
BAD_FILES: dict[str, tuple[str | bytes, str]] = {
    "truncated": ('{"name": "t", "bounds": [0, 0,', "invalid JSON at line 1 column"),
    "truncated_string": ('{"name": "t', "invalid JSON at line 1"),
    "trailing_garbage": (text() + " }", "invalid JSON at line 1"),
    "empty": ("", "the file is empty"),
    "whitespace_only": ("  \n\t\n", "the file is empty"),
    "utf16_bom": (codecs.BOM_UTF16_LE + text().encode("utf-16-le"), "UTF-16 text"),
    "utf16_no_bom": (text().encode("utf-16-le"), "NUL byte"),
    "utf32_bom": (codecs.BOM_UTF32_LE + text().encode("utf-32-le"), "UTF-32 text"),
    "latin1_name": (text(name="Ã©").encode("utf-8").replace(b"\\u00c3\\u00a9", b"\xe9"),
                    "not UTF-8 text: byte 0xe9"),
    "latin1_raw": (b'{"name": "caf\xe9"}', "not UTF-8 text: byte 0xe9 at offset 13"),
    "nan_literal": (text().replace('"bounds": [0, 0, 10, 10]', '"bounds": [0, 0, NaN, 10]'),
                    "bounds holds a non-finite number (nan)"),
    "infinity_literal": (text().replace('"start": [1, 1]', '"start": [Infinity, 1]'),
                         "start holds a non-finite number (inf)"),
    "minus_infinity_vertex": (text().replace("[6, 4]", "[-Infinity, 4]"),
                              "obstacle 1, vertex 2 holds a non-finite number (-inf)"),
    "1e400": (text().replace("[6, 4]", "[1e400, 4]"),
              "obstacle 1, vertex 2 holds 1e400, outside the accepted coordinate range"),
    "-1e400_bounds": (text().replace('"bounds": [0,', '"bounds": [-1e400,'),
                      "bounds holds -1e400, outside the accepted coordinate range"),
    "huge_int_4000": (text().replace('"bounds": [0, 0, 10, 10]',
                                     '"bounds": [0, 0, 1' + "0" * 4000 + ", 10]"),
                      "bounds holds 100000000000... (4001 digits), outside the accepted"),
    "huge_int_10000_start": (text().replace('"start": [1, 1]', '"start": [' + "9" * 10000 +
                                            ", 1]"), "start holds 999999999999... (10000 digits)"),
    "coordinate_1e101": (text(target=[1e101, 1]), "target holds 1e+101, outside the accepted "
                         "coordinate range |c| <= 1e+100"),
    "deep_lists_1000": ("[" * 1000 + "]" * 1000, "nested more than 32 levels deep"),
    "deep_objects_1000": ('{"a":' * 1000 + "1" + "}" * 1000, "nested more than 32 levels"),
    "deep_lists_100000": ("[" * 100000 + "]" * 100000, "nested more than 32 levels deep"),
    "deep_results_40": (text()[:-1] + ', "results": ' + "[" * 40 + "]" * 40 + "}",
                        "nested more than 32 levels deep"),
    "too_many_values": (text()[:-1] + ', "results": [' + "0," * 1_000_000 + "0]}",
                        "JSON values (commas and brackets), more than the limit of 1000000"),
    "deep_unclosed": ("[" * 50000, "nested more than 32 levels deep"),
    "top_level_list": ("[1, 2]", "the scene must be a JSON object, got a list"),
    "top_level_string": ('"paper"', "the scene must be a JSON object, got a string"),
    "top_level_number": ("42", "the scene must be a JSON object, got a number"),
    "top_level_null": ("null", "the scene must be a JSON object, got null"),
    "duplicate_key": (text()[:-1] + ', "start": [2, 2]}', "key 'start' appears twice"),
    "duplicate_key_nested": (text()[:-1] + ', "results": {"a": 1, "a": 2}}',
                             "key 'a' appears twice"),
    "lone_surrogate_name": (text(name="\ud800"), "unpaired surrogate \\ud800"),
    "lone_surrogate_description": (text(description="ok \udfff"), "unpaired surrogate"),
    "lone_surrogate_key": (text()[:-1] + ', "\\udc80x": 1}', "unpaired surrogate \\udc80"),
    "control_char_name": (text(name="a\u001b[2Jb"), "field 'name' holds a control character "
                          "\\x1b at character 2"),
    "newline_name": (text(name="two\nlines"), "field 'name' holds a control character \\n"),
    "long_name": (text(name="n" * 5000), "field 'name' has 5000 characters, more than the limit"),
    "empty_name": (text(name="  "), "field 'name' must be a non-empty string"),
    "unknown_key": (text()[:-1] + ', "obstacle": []}', "unknown field(s) 'obstacle'"),
    "many_unknown_keys": (json.dumps({**scene(), **{f"k{i}": i for i in range(5000)}}),
                          "unknown field(s) 'k0', 'k1', 'k10', 'k100', 'k1000', ..."),
    "name_type": (text(name=["x"]), "field 'name' must be a non-empty string, got a list"),
    "bounds_bool": (text(bounds=[0, 0, True, 10]), "bounds must hold numbers, got true"),
    "bounds_nested": (text(bounds=[[[[0]]], 0, 10, 10]), "bounds must hold numbers, got [[[0]]]"),
    "start_one_number": (text(start=[1]), "start must be a list of 2 numbers, got [1]"),
    "start_string": (text(start="1, 1"), 'start must be a list of 2 numbers, got "1, 1"'),
    # geometry
    "repeated_vertex": (text(obstacles=[[[4, 4], [6, 4], [4, 4], [6, 6], [4, 6]]]),
                        "obstacle 1, vertex 3 (4, 4) repeats vertex 1"),
    "consecutive_repeat": (text(obstacles=[[[4, 4], [6, 4], [6, 4], [6, 6]]]),
                           "obstacle 1, vertex 3 (6, 4) repeats vertex 2"),
    "closed_ring": (text(obstacles=[SQUARE + [[4, 4]]]), "(do not repeat the first vertex"),
    "collinear": (text(obstacles=[[[4, 4], [5, 5], [6, 6], [7, 7]]]),
                  "obstacle 1 has zero area (its vertices are collinear"),
    "sliver": (text(obstacles=[[[2, 5], [8, 5], [5, 5 + 1e-12]]]),
               "obstacle 1 has zero area (its vertices are collinear"),
    "thin_rectangle": (text(obstacles=[[[2, 5], [8, 5], [8, 5 + 4e-9], [2, 5 + 4e-9]]]),
                       "obstacle 1 has zero area (its vertices are collinear, within the "
                       "scene's tolerance 1e-08)"),
    "thin_chevron": (text(obstacles=[[[1, 1], [5, 5], [9, 1], [5, 5 + 4e-9]]]),
                     "obstacle 1 has zero area (a sliver thinner than the scene's tolerance"),
    "bow_tie": (text(obstacles=[[[4, 4], [6, 6], [6, 4], [4, 6]]]),
                "obstacle 1 is not a simple polygon: edge 1-2 crosses edge 3-4 at (5, 5)"),
    "vertex_on_edge": (text(obstacles=[[[2, 2], [8, 2], [8, 8], [5, 2], [2, 8]]]),
                       "obstacle 1 is not a simple polygon: vertex 4 (5, 2) touches edge 1-2"),
    "fold_back": (text(obstacles=[[[2, 2], [6, 2], [4, 2], [4, 6]]]),
                  "obstacle 1 is not a simple polygon: edges 1-2 and 2-3 overlap"),
    "two_vertices": (text(obstacles=[[[4, 4], [6, 4]]]), "obstacle 1 has 2 vertices"),
    "vertex_three_numbers": (text(obstacles=[[[4, 4, 0], [6, 4], [6, 6]]]),
                             "obstacle 1, vertex 1 must be a list of 2 numbers, got [4, 4, 0]"),
    "vertex_string": (text(obstacles=[[[4, 4], "6, 4", [6, 6]]]),
                      'obstacle 1, vertex 2 must be a list of 2 numbers, got "6, 4"'),
    "obstacles_object": (text(obstacles={"1": SQUARE}), "field 'obstacles' must be a list"),
    "obstacle_outside": (text(obstacles=[[[8, 8], [11, 8], [9, 9]]]),
                         "obstacle 1, vertex 2 (11, 8) lies outside the bounds [0, 0, 10, 10]"),
    "obstacles_overlap": (text(obstacles=[SQUARE, [[5, 5], [7, 5], [7, 7], [5, 7]]]),
                          "obstacles 1 and 2 overlap"),
    "obstacles_point_touch": (text(obstacles=[SQUARE, [[6, 6], [8, 6], [8, 8], [6, 8]]]),
                              "obstacles 1 and 2 touch at the single point (6, 6)"),
    "start_outside": (text(start=[-1, 5]), "start (-1, 5) lies outside the bounds"),
    "target_inside": (text(target=[5, 5]), "target (5, 5) lies inside obstacle 1"),
    "bounds_inverted": (text(bounds=[10, 0, 0, 10]), "xmin < xmax and ymin < ymax"),
    "bounds_zero_width": (text(bounds=[0, 0, 0, 10]), "xmin < xmax and ymin < ymax"),
    "bounds_below_min_size": (json.dumps(scaled_paper(1e-103)),
                              "width 2e-101 is below the smallest accepted size 1e-100"),
    "scale_1e-160": (json.dumps(scaled_paper(1e-160)), "below the smallest accepted size"),
    "scale_1e160": (json.dumps(scaled_paper(1e160)),
                    "bounds holds 2e+162, outside the accepted coordinate range"),
    "scale_1e300": (json.dumps(scaled_paper(1e300)), "outside the accepted coordinate range"),
    "shift_1e15": (json.dumps(scaled_paper(1.0, 1e15)),
                   "the field is 200 across but reaches 1e+15 from the origin"),
    "link_crosses_obstacle": (text(links=[[[0, 5], [10, 5]]]),
                              "link 1 (0, 5)-(10, 5) crosses obstacle 1"),
    "link_zero_length": (text(links=[[[4, 4], [4, 4]]]), "link 1 has zero length"),
    "links_not_list": (text(links="none"), "field 'links' must be a list"),
    # size limits, and files that would make pairwise checks quadratic
    "identical_obstacles_10000": (text(obstacles=[SQUARE] * 10_000), "obstacles 1 and 2 overlap"),
    "identical_links_1000": (text(obstacles=[], links=[[[0, 5], [10, 5]]] * 1000),
                             "link 2 crosses link 1"),
    "too_many_links": (text(obstacles=[], links=[[[0, 5], [10, 5]]] * 1001),
                       "1001 links, more than the limit of 1000"),
    "too_many_obstacles": (text(obstacles=[SQUARE] * 10_001),
                           "10001 obstacles, more than the limit of 10000"),
    "too_many_vertices": (json.dumps(star_polygon_scene(10_001)),
                          "obstacle 1 has 10001 vertices, more than the limit of 10000"),
    "too_many_vertices_in_all": (text(obstacles=[[[1, 1]] * 9_000] * 12),
                                 "108000 obstacle vertices in all, more than the limit of 100000"),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_file_is_one_line_exit_2(case, tmp_path):
    content, expected = BAD_FILES[case]
    path = tmp_path / f"{case}.json"
    if isinstance(content, str):
        path.write_text(content, encoding="utf-8", errors="surrogatepass")
    else:
        path.write_bytes(content)
    proc = antlink("solve", str(path), "--no-colony")
    assert_refused(proc, expected)
    assert str(path) in proc.stderr


def _fifo(tmp_path):
    path = tmp_path / "fifo.json"
    os.mkfifo(path)
    return path


def _sparse_50mb(tmp_path):
    path = tmp_path / "big.json"
    with open(path, "wb") as fh:
        fh.truncate(50 * 1024 * 1024)
    return path


def _dense_17mb(tmp_path):
    path = tmp_path / "dense.json"
    path.write_text(text()[:-1] + ', "results": "' + "x" * (17 * 1024 * 1024) + '"}')
    return path


def _symlink_loop(tmp_path):
    path = tmp_path / "loop.json"
    path.symlink_to(path)
    return path


SPECIAL = {
    "fifo": (_fifo, "is a FIFO; only regular files are read"),
    "directory": (lambda tmp: tmp, "is a directory, not a JSON file"),
    "missing": (lambda tmp: tmp / "nothing.json", "no such scene file or shipped scene"),
    "dev_zero": (lambda tmp: "/dev/zero", "/dev/zero: is a device; only regular files"),
    "dev_urandom": (lambda tmp: "/dev/urandom", "is a device; only regular files are read"),
    "dev_null": (lambda tmp: "/dev/null", "is a device"),
    "sparse_50mb": (_sparse_50mb, "file is 50.0 MiB, more than the 16.0 MiB limit"),
    "dense_17mb": (_dense_17mb, "more than the 16.0 MiB limit"),
    "symlink_loop": (_symlink_loop, "cannot open file: Too many levels of symbolic links"),
    "name_too_long": (lambda tmp: "x" * 5000, "not a usable file name"),
}


@pytest.mark.parametrize("case", sorted(SPECIAL))
def test_bad_path_is_one_line_exit_2(case, tmp_path):
    make, expected = SPECIAL[case]
    proc = antlink("solve", str(make(tmp_path)), "--no-colony")
    assert_refused(proc, expected)


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0,
                    reason="root reads a chmod 000 file anyway")
def test_unreadable_file(tmp_path):
    path = tmp_path / "secret.json"
    path.write_text(text())
    path.chmod(0)
    try:
        assert_refused(antlink("solve", str(path)), "cannot read file: permission denied")
    finally:
        path.chmod(0o600)


# ---------------------------------------------------------------------------------- legal
def solve_json(path, *extra, env=None) -> dict:
    proc = antlink("solve", str(path), "--json", "--no-colony", *extra, env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stderr == ""
    return json.loads(proc.stdout)


def test_utf8_bom_is_accepted(tmp_path):
    plain, bom = tmp_path / "plain.json", tmp_path / "bom.json"
    plain.write_text(text())
    bom.write_bytes(codecs.BOM_UTF8 + text().encode())
    a, b = solve_json(plain), solve_json(bom)
    assert a["optimum"] == b["optimum"] and a["reachable"]


def test_results_key_is_ignored(tmp_path):
    """Contract 2: the viewer's export holds its run under "results"; the loader ignores it,
    whatever it holds (within the size and depth limits), even numbers beyond any float."""
    plain, export = tmp_path / "plain.json", tmp_path / "export.json"
    plain.write_text(text())
    results = {"colony": {"history": [1.5] * 1000, "best_path": [[1, 1], [9, 9]]},
               "note": "anything", "big": 0, "nested": [[[[[[[[1]]]]]]]]}
    export.write_text(json.dumps({**scene(), "results": results}).replace(
        '"big": 0', '"big": ' + "9" * 5000))
    assert solve_json(export)["optimum"] == solve_json(plain)["optimum"]


def test_unicode_name_prints_even_on_an_ascii_terminal(tmp_path):
    path = tmp_path / "uni.json"
    path.write_text(json.dumps(scene(name="Σκηνή 🐜", description="naïve café")),
                    encoding="utf-8")
    env = {**os.environ, "PYTHONIOENCODING": "ascii"}
    proc = antlink("solve", str(path), "--no-colony", env=env)
    assert proc.returncode == 0, proc.stderr
    assert "\\u03a3" in proc.stdout  # escaped, not a UnicodeEncodeError
    assert solve_json(path, env=env)["scene"] == "Σκηνή 🐜"


def test_long_integers_within_range_are_coordinates(tmp_path):
    """A 30-digit integer literal is just a number: 1e29 is inside the accepted range."""
    path = tmp_path / "long.json"
    big = 10 ** 29
    path.write_text(json.dumps(scene(bounds=[0, 0, big, big],
                                     obstacles=[[[4 * big // 10, 4 * big // 10],
                                                 [6 * big // 10, 4 * big // 10],
                                                 [6 * big // 10, 6 * big // 10]]],
                                     start=[big // 10, big // 10], target=[9 * big // 10,
                                                                           9 * big // 10])))
    r = solve_json(path)
    assert r["reachable"] and r["optimum"]["global_length"] > 0


@pytest.mark.parametrize("scale, shift", [(1e-6, 0.0), (1e6, 0.0), (1.0, 1e6), (1e-3, -5e3)])
def test_scaled_and_shifted_paper_solves(tmp_path, scale, shift):
    path = tmp_path / "scaled.json"
    path.write_text(json.dumps(scaled_paper(scale, shift)))
    r = solve_json(path)
    assert r["optimum"]["global_length"] == pytest.approx(168.3719 * scale, rel=1e-6)


def test_3000_vertex_polygon_solves(tmp_path):
    path = tmp_path / "star.json"
    path.write_text(json.dumps(star_polygon_scene(3000)))
    r = solve_json(path)
    assert r["reachable"]
    straight = 190 * 2 ** 0.5
    assert straight <= r["optimum"]["global_length"] <= r["dijkstra"]["length"]


def test_10000_obstacles_load_without_refusal():
    """The loader accepts the documented maximum (building it is the free space's job)."""
    from planner.scene.validate import scene_from_dict

    s = scene_from_dict(grid_forest_scene(10_000), source="forest.json")
    assert len(s.obstacles) == 10_000
    assert all(o.exterior.is_ccw for o in s.obstacles[:50])


# ---------------------------------------------------------------------------------- flags
BAD_FLAGS = {
    "no_command": ([], "antlink: error: the following arguments are required: COMMAND"),
    "bad_command": (["slove", "paper"], "invalid choice: 'slove'"),
    "unknown_flag": (["solve", "paper", "--wings", "3"], "unrecognized argument(s): --wings 3"),
    "ants_0": (["solve", "paper", "--ants", "0"], "argument --ants: '0': out of range [1, 2000]"),
    "ants_1e9": (["solve", "paper", "--ants", "1e9"], "expected an integer (allowed: 1..2000)"),
    "alpha_nan": (["solve", "paper", "--alpha", "nan"], "--alpha: 'nan': out of range [0, 10]"),
    "rho_2": (["solve", "paper", "--rho", "2"], "--rho: '2': out of range [0, 1]"),
    "grid_1": (["solve", "paper", "--grid", "1"], "--grid: '1': out of range [2, 1001]"),
    "grid_abc": (["solve", "paper", "--grid", "abc"], "(allowed: 2..1001 or paper)"),
    "start_one_number": (["solve", "paper", "--start", "5"],
                         "argument --start: expected 2 arguments (usage: --start X Y)"),
    "start_word": (["solve", "paper", "--start", "5", "y"], "invalid float value: 'y'"),
    "start_nan": (["solve", "paper", "--start", "nan", "5"], "start holds a non-finite number"),
    "start_1e400": (["solve", "paper", "--start", "1e400", "5"], "non-finite number (inf)"),
    "start_outside": (["solve", "paper", "--start", "300", "5"], "lies outside the bounds"),
    "target_in_obstacle": (["solve", "paper", "--target", "70", "140"],
                           "target (70, 140) lies inside obstacle 1"),
    "start_1e200": (["solve", "paper", "--start", "1e200", "5"],
                    "outside the accepted coordinate range"),
    "bench_seeds_0": (["bench", "--seeds", "0"], "argument --seeds: '0': must be at least 1"),
    "bench_grids_0": (["bench", "--grids", "0"], "argument --grids: '0': out of range"),
    "serve_port_word": (["serve", "--port", "http"], "argument --port: invalid int value"),
    "serve_port_range": (["serve", "--port", "70000"], "--port 70000: must be 0..65535"),
    "serve_bad_scene": (["serve", "/dev/zero"], "is a device"),
    "serve_start_one_number": (["serve", "--start", "1"],
                               "antlink serve: error: argument --start: expected 2 arguments"),
    "serve_start_in_obstacle": (["serve", "--start", "70", "140", "--port", "0"],
                                "start (70, 140) lies inside obstacle 1"),
    "serve_unknown_flag": (["serve", "--colour", "red"], "unrecognized argument(s): --colour"),
    "debug_flag_still_one_line": (["--debug", "solve", "paper", "--ants", "0"],
                                  "out of range [1, 2000]"),
}


@pytest.mark.parametrize("case", sorted(BAD_FLAGS))
def test_bad_flags_are_one_line_exit_2(case):
    argv, expected = BAD_FLAGS[case]
    proc = antlink(*argv)
    assert_refused(proc, expected)


# ---------------------------------------------------------------------------------- config
def _config(tmp_path, content: str | bytes):
    path = tmp_path / "colony.json"
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8", errors="surrogatepass")
    return path


BAD_CONFIGS = {
    "list": ("[1, 2]", "colony parameters must be an object of name: value, got a list"),
    "string": ('"ants=3"', "got a string"),
    "null": ("null", "got null"),
    "deep": ("[" * 5000 + "]" * 5000, "JSON nested more than 4 levels deep"),
    "nested_value": ('{"ants": {"n": [3]}}', "ants: expected a single value, got a mapping"),
    "list_value": ('{"alpha": [1.0]}', "alpha: expected a single value, got a list"),
    "huge": ('{"ants": 5, "pad": "' + "x" * (2 * 1024 * 1024) + '"}',
             "more than the 1.0 MiB limit"),
    "non_utf8": (b'{"variant": "cl\xe4ssic"}', "not UTF-8 text: byte 0xe4"),
    "utf16": (codecs.BOM_UTF16_LE + '{"ants": 3}'.encode("utf-16-le"), "UTF-16 text"),
    "truncated": ('{"ants": 3', "invalid JSON at line 1"),
    "empty": ("", "the file is empty"),
    "many_values": ("[" + "0," * 20_000 + "0]", "more than the limit of 10000"),
    "duplicate": ('{"ants": 3, "ants": 4}', "key 'ants' appears twice"),
    "unknown": ('{"wings": 2}', "unknown colony parameter(s): wings"),
    "out_of_range": ('{"rho": 2}', "rho=2: out of range [0, 1]"),
    "1e400": ('{"ants": 1e400}', "ants=1e400: expected an integer"),
    "huge_int": ('{"ants": ' + "9" * 5000 + "}", "ants=999999999999... (5000 digits)"),
    "nan": ('{"alpha": NaN}', "alpha=nan: out of range"),
    "surrogate_key": ('{"\\ud800": 1}', "unpaired surrogate"),
}


@pytest.mark.parametrize("case", sorted(BAD_CONFIGS))
def test_bad_config_is_one_line_exit_2(case, tmp_path):
    content, expected = BAD_CONFIGS[case]
    path = _config(tmp_path, content)
    proc = antlink("solve", "paper", "--config", str(path))
    assert_refused(proc, expected)
    assert f"--config {path}" in proc.stderr


@pytest.mark.parametrize("where", ["/dev/zero", "DIR", "missing"])
def test_config_path_not_a_file(where, tmp_path):
    path = {"DIR": str(tmp_path), "missing": str(tmp_path / "none.json")}.get(where, where)
    proc = antlink("solve", "paper", "--config", path)
    assert_refused(proc, "--config")


def test_config_fifo_does_not_block(tmp_path):
    assert_refused(antlink("solve", "paper", "--config", str(_fifo(tmp_path))), "is a FIFO")


# ---------------------------------------------------------------------------------- output
def test_closed_stdout_pipe_is_not_an_error():
    """``antlink solve paper | head -0``: the reader left; no traceback, no second error."""
    proc = subprocess.Popen([sys.executable, "-m", "planner.cli", "solve", "paper",
                             "--no-colony"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            cwd=ROOT)
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=LIMIT_S) == 0 and err == ""


def test_unwritable_bench_output_is_exit_2(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    proc = antlink("bench", "paper", "--seeds", "1", "--iterations", "2", "--no-plot",
                   "--out", str(blocker / "out"))
    assert_refused(proc, f"{blocker / 'out'}: Not a directory")


def test_help_is_exit_0_without_error():
    proc = antlink("solve", "--help")
    assert proc.returncode == 0 and proc.stderr == "" and "--config" in proc.stdout


def test_undecodable_file_name_is_printed_escaped(tmp_path):
    """A file name that is not valid UTF-8 reaches messages and the table as an escape."""
    raw = os.fsencode(tmp_path) + b"/\xffscene.json"
    with open(raw, "wb") as fh:
        fh.write(text(name=5).encode())
    proc = subprocess.run([sys.executable, "-m", "planner.cli", "solve", raw], cwd=ROOT,
                          capture_output=True, text=True, timeout=LIMIT_S)
    assert_refused(proc, "\\udcffscene.json: field 'name' must be a non-empty string")
    with open(raw, "wb") as fh:
        fh.write(text().encode())
    proc = subprocess.run([sys.executable, "-m", "planner.cli", "solve", raw, "--no-colony"],
                          cwd=ROOT, capture_output=True, text=True, timeout=LIMIT_S)
    assert proc.returncode == 0 and "\\udcffscene.json" in proc.stdout


def test_integer_coordinates_load_like_floats_up_to_the_limit(tmp_path):
    """A scene written with long integer literals is accepted exactly where the same scene
    written as floats is (|c| <= 1e100; 10**100 itself included, 2 * 10**100 refused)."""
    from planner.scene.errors import SceneError
    from planner.scene.validate import scene_from_dict

    k = 10**38
    data = scaled_paper(1.0, 0.0)
    ints = json.loads(json.dumps(data), parse_float=lambda t: int(round(float(t))))
    ints["bounds"] = [b * k for b in ints["bounds"]]
    ints["obstacles"] = [[[x * k, y * k] for x, y in o] for o in ints["obstacles"]]
    ints["start"], ints["target"] = ([c * k for c in p] for p in (ints["start"], ints["target"]))
    path = tmp_path / "int40.json"
    path.write_text(json.dumps(ints))
    r = solve_json(path)
    assert r["optimum"]["global_length"] == pytest.approx(168.3719 * k, rel=1e-6)

    edge = {"name": "e", "bounds": [0, 0, 10**100, 10**100], "obstacles": [],
            "start": [1, 1], "target": [2, 2]}
    path.write_text(json.dumps(edge))
    scene_from_dict(edge)  # the limit itself is accepted
    edge["bounds"][2] = 2 * 10**100
    path.write_text(json.dumps(edge))
    with pytest.raises(SceneError, match="outside the accepted coordinate range"):
        from planner.formats.load import load_scene
        load_scene(path)
