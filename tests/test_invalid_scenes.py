"""Every invalid-scene case gives one clear line on stderr and exit code 2."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from planner.cli.main import main
from tests.support.helpers import paper_dict

SQUARE = [[4, 4], [6, 4], [6, 6], [4, 6]]


def base(**changes):
    data = {"name": "t", "description": "", "bounds": [0, 0, 10, 10],
            "obstacles": [SQUARE], "start": [1, 1], "target": [9, 9]}
    data.update(changes)
    return data


def paper_with(**changes):
    data = paper_dict()
    data.update(changes)
    return data


CASES = {
    "invalid_json": ('{"name": "t", "bounds": [0, 0, 10, 10],', "invalid JSON at line 1"),
    "not_an_object": ("[1, 2]", "must be a JSON object"),
    "missing_field": ({k: v for k, v in base().items() if k != "target"},
                      "missing field 'target'"),
    "unknown_field": (base(colour="red"), "unknown field(s) 'colour'"),
    "name_type": (base(name=3), "field 'name' must be a non-empty string"),
    "bounds_type": (base(bounds="big"), "bounds must be a list of 4 numbers"),
    "bounds_order": (base(bounds=[10, 0, 0, 10]), "xmin < xmax"),
    "obstacles_type": (base(obstacles={"a": 1}), "field 'obstacles' must be a list"),
    "vertex_type": (base(obstacles=[[[4, 4], [6, "x"], [6, 6]]]),
                    'obstacle 1, vertex 2 must hold numbers, got "x"'),
    "vertex_bool": (base(obstacles=[[[4, 4], [6, True], [6, 6]]]),
                    "obstacle 1, vertex 2 must hold numbers, got true"),
    "non_finite": ('{"name": "t", "bounds": [0, 0, 10, 10], "obstacles": [[[4, 4], [6, 4], '
                   '[6, NaN]]], "start": [1, 1], "target": [9, 9]}',
                   "obstacle 1, vertex 3 holds a non-finite number (nan)"),
    "infinite_start": ('{"name": "t", "bounds": [0, 0, 10, 10], "obstacles": [], '
                       '"start": [Infinity, 1], "target": [9, 9]}',
                       "start holds a non-finite number (inf)"),
    "two_vertices": (base(obstacles=[[[4, 4], [6, 4]]]),
                     "obstacle 1 has 2 vertices, a polygon needs at least 3"),
    "repeated_vertex": (base(obstacles=[[[4, 4], [6, 4], [6, 6], [4, 4]]]),
                        "obstacle 1, vertex 4 (4, 4) repeats vertex 1 (do not repeat the first"),
    "zero_area": (base(obstacles=[[[4, 4], [5, 5], [6, 6]]]),
                  "obstacle 1 has zero area"),
    "self_intersection": (base(obstacles=[[[4, 4], [6, 6], [6, 4], [4, 6]]]),
                          "obstacle 1 is not a simple polygon: edge 1-2 crosses edge 3-4"),
    "overlap": (base(obstacles=[SQUARE, [[5, 5], [7, 5], [7, 7], [5, 7]]]),
                "obstacles 1 and 2 overlap"),
    "point_touch": (base(obstacles=[SQUARE, [[6, 6], [8, 6], [8, 8], [6, 8]]]),
                    "obstacles 1 and 2 touch at the single point (6, 6)"),
    "out_of_bounds": (base(obstacles=[[[4, 4], [11, 4], [6, 6]]]),
                      "obstacle 1, vertex 2 (11, 4) lies outside the bounds"),
    "start_inside": (base(start=[5, 5]), "start (5, 5) lies inside obstacle 1"),
    "target_outside": (base(target=[12, 5]), "target (12, 5) lies outside the bounds"),
    "link_crosses_obstacle": (base(links=[[[0, 5], [10, 5]]]),
                              "link 1 (0, 5)-(10, 5) crosses obstacle 1"),
    "link_crosses_link": (paper_with(links=paper_dict()["links"] + [[[0, 100], [60, 120]]]),
                          "link 21 crosses link 2"),
    "link_end_floating": (base(links=[[[4, 4], [2, 2]]]),
                          "link 1, end B (2, 2) is neither on an obstacle nor on a wall"),
    "link_along_wall": (base(links=[[[0, 2], [0, 8]]]), "link 1 runs along a wall"),
    "links_non_convex": (paper_with(links=paper_dict()["links"][1:]),
                         "the link lines leave a non-convex free cell"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_invalid_scene_message_and_exit_code(case, tmp_path, capsys):
    data, expected = CASES[case]
    path = tmp_path / f"{case}.json"
    path.write_text(data if isinstance(data, str) else json.dumps(data))
    code = main(["solve", str(path), "--no-colony"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1, err
    assert err.startswith(f"antlink: error: {path}: ")
    assert expected in err


def test_missing_file(capsys):
    assert main(["solve", "no-such-scene", "--no-colony"]) == 2
    err = capsys.readouterr().err
    assert "no-such-scene: no such scene file or shipped scene (shipped: " in err


def test_bad_start_flag_is_exit_2(capsys):
    assert main(["solve", "paper", "--start", "70", "140", "--no-colony"]) == 2
    assert "start (70, 140) lies inside obstacle 1" in capsys.readouterr().err


def test_console_script_prints_no_traceback(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text("{")
    proc = subprocess.run([sys.executable, "-m", "planner.cli", "solve", str(path)],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip().startswith("antlink: error:")


def test_loader_does_not_import_the_free_space_model():
    """scene.py -> freespace.py -> scene.py was an import circle; the loader stands alone."""
    code = ("import sys, planner.formats.load; "
            "sys.exit('planner.freespace.build' in sys.modules)")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def test_serve_refuses_non_convex_links_before_starting(tmp_path, capsys):
    data, expected = CASES["links_non_convex"]
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    assert main(["serve", str(path), "--port", "0"]) == 2
    assert expected in capsys.readouterr().err
