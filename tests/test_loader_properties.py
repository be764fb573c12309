"""Property tests of the loader: random polygons, random scales and shifts, random bytes."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon

from planner.jsonfile import JSONFileError, read_json_file
from planner.scene.errors import MAX_COORD, MIN_SIZE, SceneError
from planner.scene.validate import scene_from_dict
from tests.support.helpers import paper_dict

SETTINGS = settings(max_examples=60, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])


def transformed_paper(scale: float, shift: float) -> dict:
    data = paper_dict()

    def f(p):
        return [c * scale + shift for c in p]

    data["bounds"] = f(data["bounds"][:2]) + f(data["bounds"][2:])
    data["obstacles"] = [[f(p) for p in o] for o in data["obstacles"]]
    data["start"], data["target"] = f(data["start"]), f(data["target"])
    data["links"] = [[f(a), f(b)] for a, b in data["links"]]
    return data


@SETTINGS
@given(exponent=st.floats(-95, 95), shift_ratio=st.floats(-1e8, 1e8))
def test_paper_loads_at_any_accepted_scale_and_shift(exponent, shift_ratio):
    """Inside the accepted range the paper scene (explicit links, 17 convex cells) loads, its
    coordinates untouched; the loader's own checks never overflow or underflow."""
    scale = 10.0 ** exponent
    shift = shift_ratio * scale  # at most 1e8 field sizes away: inside the 1e9 rule
    assume(abs(shift) + 200 * scale <= MAX_COORD)
    data = transformed_paper(scale, shift)
    s = scene_from_dict(data, source="t.json")
    assert s.bounds == tuple(data["bounds"])
    assert len(s.links) == 20
    first = [tuple(p) for p in data["obstacles"][0]]
    assert set(s.obstacles[0].exterior.coords[:-1]) == set(first)


@SETTINGS
@given(exponent=st.floats(101, 300) | st.floats(-300, -103))
def test_out_of_range_scales_are_refused_by_the_range_rules(exponent):
    """Beyond the range the refusal names the range rule, never "zero area"."""
    with pytest.raises(SceneError) as exc:
        scene_from_dict(transformed_paper(10.0 ** exponent, 0.0), source="t.json")
    msg = str(exc.value)
    assert "outside the accepted coordinate range" in msg or "smallest accepted size" in msg
    assert "zero area" not in msg


@SETTINGS
@given(exponent=st.floats(-6, 6), ratio=st.floats(1.01e9, 1e12), sign=st.sampled_from([-1, 1]))
def test_fields_far_from_the_origin_are_refused(exponent, ratio, sign):
    scale = 10.0 ** exponent
    with pytest.raises(SceneError, match="from the origin, more than 1e\\+09 times its size"):
        scene_from_dict(transformed_paper(scale, sign * ratio * 200 * scale), source="t.json")


def _expected_ok(pts: list[tuple[int, int]]) -> bool:
    """An independent verdict with shapely alone: distinct vertices, valid, fat enough."""
    if len(set(pts)) != len(pts):
        return False
    poly = Polygon(pts)
    hull = poly.convex_hull
    if 2 * hull.area <= 1e-9 * 20 * hull.length:  # collinear within tolerance (field 20)
        return False
    return poly.is_valid and 2 * poly.area >= 1e-9 * 20 * poly.length


@SETTINGS
@given(st.lists(st.tuples(st.integers(1, 19), st.integers(1, 19)), min_size=3, max_size=12))
def test_random_polygons_are_accepted_exactly_when_simple(pts):
    """Random integer polygons on a small grid (repeats, collinear runs, bow-ties, vertices on
    edges, all common): the loader accepts exactly the simple ones and otherwise raises a
    one-line SceneError, never anything else."""
    data = {"name": "r", "bounds": [0, 0, 20, 20], "obstacles": [[list(p) for p in pts]],
            "start": [0, 0], "target": [20, 20]}
    try:
        s = scene_from_dict(data, source="r.json")
    except SceneError as exc:
        assert "\n" not in str(exc)
        assert not _expected_ok(pts), str(exc)
        return
    assert _expected_ok(pts)
    poly = s.obstacles[0]
    assert poly.exterior.is_ccw and shapely.is_valid(poly)
    assert poly.area == pytest.approx(Polygon(pts).area)


@SETTINGS
@given(st.binary(max_size=300))
def test_random_bytes_never_escape_as_other_errors(tmp_path, raw):
    path = tmp_path / "fuzz.json"
    path.write_bytes(raw)
    try:
        data = read_json_file(path)
    except JSONFileError as exc:
        assert "\n" not in str(exc)
        return
    try:
        scene_from_dict(data, source=str(path))
    except SceneError as exc:
        assert "\n" not in str(exc)


@SETTINGS
@given(st.recursive(st.none() | st.booleans() | st.floats(allow_nan=True) | st.integers()
                    | st.text(max_size=5),
                    lambda kids: st.lists(kids, max_size=4)
                    | st.dictionaries(st.sampled_from(["name", "bounds", "obstacles", "start",
                                                       "target", "links", "results", "x"]),
                                      kids, max_size=6),
                    max_leaves=30))
def test_random_json_values_give_scene_errors_only(value):
    try:
        scene_from_dict(value, source="v.json")
    except SceneError as exc:
        assert "\n" not in str(exc)


def test_nul_in_a_file_name_is_one_line(tmp_path):
    with pytest.raises(JSONFileError, match="not a usable file name"):
        read_json_file(str(tmp_path / "a\x00b.json"))


def test_limits_are_consistent():
    assert MIN_SIZE * 1e9 < MAX_COORD and math.isfinite(MAX_COORD ** 2 * 4)
    assert np.finfo(float).tiny < MIN_SIZE ** 2  # areas of the smallest field stay normal


def test_json_round_trip_of_a_loaded_scene(tmp_path):
    """to_dict writes a file the loader accepts again, unchanged."""
    from planner.formats.load import load_scene

    s = load_scene("paper")
    path = tmp_path / "again.json"
    path.write_text(json.dumps(s.to_dict()))
    again = load_scene(path)
    assert again.to_dict() == s.to_dict()
