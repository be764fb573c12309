"""The library face (issue 17 item 3): ``import planner`` is light, ``planner.plan`` runs the
pipeline of ``antlink solve`` and gives a :class:`planner.Result`."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import planner
from planner.formats.load import load_scene
from planner.geometry import tolerance
from planner.runs.paths import clean_path
from planner.runs.pipeline import free_space_for, grid_yardstick, prepare, solve
from planner.runs.problem import problem_for
from planner.scene.errors import SceneError
from planner.scene.validate import scene_from_dict
from tests.support.helpers import ROOT

PAPER_DIJKSTRA = 229.0611
PAPER_OPTIMUM = 168.3719


def _python(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, cwd=ROOT)


# --------------------------------------------------------------------------- the package
def test_import_planner_imports_no_numpy_and_the_api_loads_on_first_use():
    out = _python("import sys, planner\n"
                  "assert 'numpy' not in sys.modules and 'shapely' not in sys.modules\n"
                  "assert planner.__version__ == '0.2.0'\n"
                  "plan = planner.plan\n"
                  "assert 'numpy' in sys.modules and plan.__module__ == 'planner.api'\n"
                  "from planner import Result, load_scene, Scene, SceneError, Optima\n"
                  "print(sorted(planner.__all__))")
    assert out.returncode == 0, out.stderr
    assert {"plan", "Result", "load_scene", "Optima", "Scene", "SceneError",
            "__version__"} <= set(json.loads(out.stdout.replace("'", '"')))


def test_every_name_of_all_resolves_and_others_raise_attribute_error():
    for name in planner.__all__:
        assert getattr(planner, name) is not None
        assert name in dir(planner)
    assert planner.load_scene is load_scene
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        planner.nope  # noqa: B018


# ------------------------------------------------------------------------------- plan()
def test_plan_paper_gives_the_papers_numbers():
    r = planner.plan("paper")
    assert r.reachable
    assert r.length == pytest.approx(PAPER_OPTIMUM, abs=1e-4)
    assert r.dijkstra_length == pytest.approx(PAPER_DIJKSTRA, abs=1e-4)
    assert r.optimum is not None
    assert r.optimum.global_length == pytest.approx(PAPER_OPTIMUM, abs=1e-4)
    assert r.optimum.grid_length == pytest.approx(PAPER_OPTIMUM, abs=1e-4)
    assert r.optimum.corridor_length == pytest.approx(PAPER_OPTIMUM, abs=1e-4)
    assert r.optimum.grid == 11
    assert r.start == (20.0, 180.0) and r.target == (160.0, 90.0) and r.seed == 0
    assert r.path.shape == (5, 2) and r.path.dtype == float
    assert r.dijkstra_path.shape == (8, 2) and r.global_path.shape == (4, 2)
    assert r.scene.name == "paper"


def test_plan_equals_antlink_solve_json(tmp_path):
    """One pipeline: the library's numbers are the command's, bit for bit."""
    # the command imports the planner this process imported (from an unpacked sdist, the
    # installed one with its compiled loop, not the folder's copy)
    env = {**os.environ, "PYTHONPATH": str(Path(planner.__file__).resolve().parent.parent)}
    out = subprocess.run([sys.executable, "-m", "planner.cli", "solve", "maze", "--json",
                          "--iterations", "60", "--ants", "12", "--seed", "7", "--alpha", "1.5"],
                         capture_output=True, text=True, timeout=300, cwd=tmp_path, env=env)
    assert out.returncode == 0, out.stderr
    cli = json.loads(out.stdout)
    r = planner.plan("maze", iterations=60, ants=12, seed=7, alpha=1.5)
    assert r.length == cli["aco"]["length"]
    assert r.dijkstra_length == cli["dijkstra"]["length"]
    assert r.optimum is not None
    assert r.optimum.grid_length == cli["optimum"]["grid_length"]
    assert r.optimum.global_length == cli["optimum"]["global_length"]
    tol = tolerance(r.scene.bounds)
    assert r.path.tolist() == clean_path(cli["aco"]["path"], tol).tolist()
    assert r.global_path.tolist() == clean_path(cli["optimum"]["global_path"], tol).tolist()
    drop = {"elapsed_s"}
    assert {k: v for k, v in r.data["aco"].items() if k not in drop} == \
        {k: v for k, v in cli["aco"].items() if k not in drop}


def test_plan_takes_a_name_a_path_or_a_scene():
    by_name = planner.plan("paper", iterations=20)
    by_path = planner.plan(ROOT / "scenes" / "paper.json", iterations=20)
    by_str_path = planner.plan(str(ROOT / "scenes" / "paper.json"), iterations=20)
    by_scene = planner.plan(load_scene("paper"), iterations=20)
    for r in (by_path, by_str_path, by_scene):
        assert r.length == by_name.length and r.path.tolist() == by_name.path.tolist()
    with pytest.raises(TypeError, match="name, a path or a Scene"):
        planner.plan(42)  # type: ignore[arg-type]


def test_plan_start_and_target_override_the_scenes():
    r = planner.plan("paper", (20, 100), (180, 20), iterations=20)
    assert r.start == (20.0, 100.0) and r.target == (180.0, 20.0)
    assert tuple(r.path[0]) == (20.0, 100.0) and tuple(r.path[-1]) == (180.0, 20.0)
    s = planner.plan(load_scene("paper"), target=(180, 20), iterations=20)
    assert s.start == (20.0, 180.0) and s.target == (180.0, 20.0)
    with pytest.raises(SceneError, match="inside obstacle"):
        planner.plan("paper", start=(60, 140))


def test_radius_none_is_the_scenes_and_zero_is_a_point_robot():
    own = planner.plan("warehouse", iterations=20)
    assert own.scene.radius == 0.1
    point = planner.plan("warehouse", radius=0.0, iterations=20)
    assert own.optimum is not None and point.optimum is not None
    assert point.scene.radius == 0.0
    assert point.optimum.global_length < own.optimum.global_length
    grown = planner.plan("paper", radius=2.0, iterations=20)
    assert grown.optimum is not None and grown.scene.radius == 2.0
    assert grown.optimum.global_length > PAPER_OPTIMUM
    # a Scene object: the new S/T are checked against the new radius, not the old one
    scene = load_scene("paper")
    r = planner.plan(scene, start=(20, 100), radius=3.0, iterations=20)
    assert r.scene.radius == 3.0 and r.start == (20.0, 100.0)
    assert planner.plan(r.scene, radius=None, iterations=20).scene.radius == 3.0
    with pytest.raises(SceneError, match="radius"):
        planner.plan("paper", radius=-1.0)


def test_colony_parameters_by_their_declared_names():
    r = planner.plan("paper", ants=7, iterations=15, variant="classic", grid="paper",
                     corridors=2, beta=2.0, seed=3)
    p = r.params
    assert (p.ants, p.iterations, p.variant, p.grid, p.corridors, p.beta, p.seed) == (
        7, 15, "classic", "paper", 2, 2.0, 3)
    assert r.seed == 3 and r.optimum is not None and r.optimum.grid == "paper"
    assert len(r.data["corridors"]) == 2


@pytest.mark.parametrize("kwargs, words", [
    ({"ants": 0}, ["ants=0", "[1, 2000]"]),
    ({"alpha": 11.0}, ["alpha=11.0", "[0, 10]"]),
    ({"variant": "best"}, ["variant='best'", "classic", "improved"]),
    ({"grid": "fine"}, ["grid='fine'", "paper"]),
    ({"seed": -1}, ["seed=-1"]),
    ({"antz": 5}, ["unknown colony parameter", "antz", "ants"]),
])
def test_bad_colony_parameters_raise_value_error_naming_them(kwargs, words):
    with pytest.raises(ValueError) as info:
        planner.plan("paper", **kwargs)
    assert all(w in str(info.value) for w in words), str(info.value)


def test_result_is_frozen_with_read_only_paths():
    r = planner.plan("paper", iterations=10)
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.length = 1.0  # type: ignore[misc]
    for which in ("colony", "dijkstra", "global"):
        with pytest.raises(ValueError):
            r.path_of(which)[0, 0] = 1.0
    with pytest.raises(ValueError, match="which='best'"):
        r.path_of("best")


def test_without_the_colony():
    r = planner.plan("paper", colony=False)
    assert math.isnan(r.length) and r.path.shape == (0, 2)
    assert r.dijkstra_length == pytest.approx(PAPER_DIJKSTRA, abs=1e-4)
    with pytest.raises(ValueError, match="colony=False"):
        r.to_csv()
    assert r.to_csv("dijkstra").startswith("x,y\n20.0,180.0\n")


# ------------------------------------------------------------ unreachable and S == T
BOXED = [[[3, 3], [7, 3], [7, 4], [3, 4]], [[3, 6], [7, 6], [7, 7], [3, 7]],
         [[3, 4], [4, 4], [4, 6], [3, 6]], [[6, 4], [7, 4], [7, 6], [6, 6]]]
"""Four bars walling in the middle of a 10 x 10 field (T inside)."""


def _boxed():
    return scene_from_dict({"name": "boxed", "bounds": [0, 0, 10, 10], "start": [1, 1],
                            "target": [5, 5], "obstacles": BOXED})


def test_an_unreachable_target_is_a_result_not_an_exception():
    r = planner.plan(_boxed())
    assert not r.reachable and r.length == math.inf and r.dijkstra_length == math.inf
    assert r.optimum is None
    for which in ("colony", "dijkstra", "global"):
        assert r.path_of(which).shape == (0, 2) and r.length_of(which) == math.inf
    for write in (r.to_csv, r.to_geojson, r.to_nav_path):
        with pytest.raises(ValueError, match="no path"):
            write()


def test_s_equal_t_is_one_point():
    r = planner.plan("paper", start=(20, 180), target=(20, 180), iterations=5)
    assert r.reachable and r.length == 0.0
    for which in ("colony", "dijkstra", "global"):
        assert r.path_of(which).tolist() == [[20.0, 180.0]]
    assert r.to_geojson()["geometry"] == {"type": "Point", "coordinates": [20.0, 180.0]}
    assert r.to_csv() == "x,y\n20.0,180.0\n"
    assert len(r.to_nav_path()["poses"]) == 1


# -------------------------------------------------------------------- the three outputs
def test_to_geojson_is_a_valid_linestring_feature():
    import shapely.geometry

    r = planner.plan("paper")
    f = json.loads(json.dumps(r.to_geojson()))
    assert f["type"] == "Feature" and f["geometry"]["type"] == "LineString"
    line = shapely.geometry.shape(f["geometry"])
    assert line.is_valid and line.length == pytest.approx(r.length)
    assert f["properties"] == {"scene": "paper", "which": "colony", "length": r.length,
                               "radius": 0.0, "planner": "antlink"}
    g = r.to_geojson("global")
    assert g["properties"]["which"] == "global"
    assert g["geometry"]["coordinates"] == r.global_path.tolist()


def test_to_csv_has_a_header_and_one_row_per_point():
    r = planner.plan("paper")
    lines = r.to_csv().splitlines()
    assert lines[0] == "x,y" and len(lines) == 1 + len(r.path)
    assert np.array_equal(np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]]),
                          r.path)


def test_to_nav_path_has_the_shape_of_nav_msgs_path():
    r = planner.plan("paper")
    msg = r.to_nav_path(frame_id="odom")
    assert msg["header"] == {"frame_id": "odom", "stamp": {"sec": 0, "nanosec": 0}}
    assert len(msg["poses"]) == len(r.path)
    pts = r.path
    for i, pose in enumerate(msg["poses"]):
        assert set(pose) == {"header", "pose"} and pose["header"]["frame_id"] == "odom"
        pos, q = pose["pose"]["position"], pose["pose"]["orientation"]
        assert (pos["x"], pos["y"], pos["z"]) == (pts[i, 0], pts[i, 1], 0.0)
        j = min(i, len(pts) - 2)  # the last pose keeps the heading of the last segment
        yaw = math.atan2(pts[j + 1, 1] - pts[j, 1], pts[j + 1, 0] - pts[j, 0])
        assert (q["x"], q["y"]) == (0.0, 0.0)
        assert q["z"] == pytest.approx(math.sin(yaw / 2)) and q["w"] == pytest.approx(
            math.cos(yaw / 2))


def test_save_picks_the_format_by_extension(tmp_path):
    import yaml

    r = planner.plan("paper")
    assert r.save(tmp_path / "a.csv").read_text() == r.to_csv()
    assert json.loads(r.save(tmp_path / "a.geojson").read_text()) == r.to_geojson()
    assert json.loads(r.save(tmp_path / "a.json", "dijkstra").read_text()) == \
        r.to_geojson("dijkstra")
    assert yaml.safe_load(r.save(tmp_path / "a.yaml", frame_id="odom").read_text()) == \
        r.to_nav_path("odom")
    with pytest.raises(ValueError, match="'.txt'"):
        r.save(tmp_path / "a.txt")


def test_plot_draws_obstacles_paths_and_endpoints():
    matplotlib = pytest.importorskip("matplotlib", reason="the plot extra is not installed")
    matplotlib.use("Agg")
    r = planner.plan("paper", radius=2.0, iterations=20)
    ax = r.plot()
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any(t.startswith("colony") for t in labels)
    assert any(t.startswith("Dijkstra") for t in labels)
    assert any(t.startswith("global optimum") for t in labels)
    assert "grown by the robot radius" in labels and "obstacles" in labels
    assert {t.get_text() for t in ax.texts} == {"S", "T"}
    assert len(ax.patches) == len(r.scene.obstacles)
    import matplotlib.pyplot as plt

    fig, given = plt.subplots()
    assert r.plot(ax=given) is given
    plt.close("all")


def test_plot_without_matplotlib_says_what_to_install():
    out = _python("import sys; sys.modules['matplotlib'] = None\n"
                  "sys.modules['matplotlib.pyplot'] = None\n"
                  "import planner\n"
                  "r = planner.plan('paper', iterations=5)\n"
                  "try:\n"
                  "    r.plot()\n"
                  "except ImportError as exc:\n"
                  "    print(exc)\n")
    assert out.returncode == 0, out.stderr
    assert "pip install 'antlink[plot]'" in out.stdout


# ------------------------------------------------------------------------ one pipeline
def test_problem_for_builds_the_pipelines_free_space():
    scene = load_scene("warehouse")
    a = problem_for(scene).free_space
    b = free_space_for(scene)
    assert np.array_equal(a.links, b.links) and a.scene.obstacles == b.scene.obstacles


def test_sweep_references_and_runs_are_the_pipelines(tmp_path):
    """``antlink sweep``'s stored rows (scene references, grid yardstick, the workers'
    colony runs) equal ``planner.plan``'s, with K = 1 and K = 2 corridors."""
    from planner.study.design import Study
    from planner.study.engine import run_study
    from planner.study.store import StudyStore

    study = Study(scenes=("paper",), params={"iterations": [30], "ants": [10],
                                             "corridors": [1, 2], "grid": [11, "paper"]},
                  seeds=2, seed=5, seeding="consecutive")
    run_study(study, tmp_path, workers=1, progress=False)
    with StudyStore(tmp_path) as store:
        rows = store.rows()
    assert len(rows) == 8
    for row in rows:
        r = planner.plan("paper", iterations=30, ants=10, corridors=row["corridors"],
                         grid=row["grid"], seed=row["seed"])
        assert r.optimum is not None
        assert row["length"] == r.length
        assert row["dijkstra"] == r.dijkstra_length
        assert row["grid_optimum"] == r.optimum.grid_length
        assert row["global_optimum"] == r.optimum.global_length


def test_solve_and_prepare_share_the_route():
    scene = load_scene("paper")
    prepared = prepare(scene)
    sol = solve(scene)
    assert sol.data["dijkstra"]["path"] == prepared.route.dijkstra.path.tolist()
    assert sol.data["optimum"]["grid_length"] == grid_yardstick(prepared.route, 11).length
    with pytest.raises(ValueError, match="no path"):
        grid_yardstick(prepare(_boxed()).route, 11)
