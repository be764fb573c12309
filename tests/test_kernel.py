"""The compiled iteration loop (planner/colony/_kernel.c) against the numpy reference
(the phases of planner/colony/colony.py).

Both kernels must give the same run, bit for bit: the same tours, lengths, pheromone, best,
histories and restarts, whatever the variant, parameters, grid, colony size or route length,
and however the run is driven (``run()``, ``step()``, parameters changed between steps).
"""

from __future__ import annotations

import os
from functools import cache

import numpy as np
import pytest

from planner.colony import kernel as bridge
from planner.colony.colony import Colony
from planner.colony.params import ColonyParams
from planner.formats.load import list_scenes
from planner.runs.problem import problem_for
from planner.search.route import plan_route

needs_c = pytest.mark.skipif(bridge.compiled is None and not os.environ.get("CI"),
                             reason="planner.colony._kernel is not built")


def test_the_compiled_kernel_is_built_in_ci() -> None:
    """CI installs with a C compiler: a silent fall-back to numpy must not pass there."""
    if os.environ.get("CI"):
        assert bridge.compiled is not None
        assert bridge.default_kernel() == "c"


def test_environment_forces_the_reference(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ANTLINK_KERNEL", "numpy")
    assert bridge.default_kernel() == "numpy"


@needs_c
def test_the_compiled_layout_is_the_bridges() -> None:
    """The C side's named fields (its LAYOUT, made from _kernel.c's tables) are the bridge's:
    a field added on one side only fails here (and at import of planner.colony.kernel)."""
    assert bridge.compiled is not None
    assert bridge.compiled.LAYOUT == bridge.LAYOUT
    assert set(bridge.LAYOUT) == {"f64", "i64", "buffers"}
    for names in (bridge.F64.names, bridge.I64.names, [b for b, _ in bridge.BUFFERS]):
        assert len(set(names)) == len(names)


def test_a_state_field_missing_or_extra_is_refused() -> None:
    values = dict.fromkeys(bridge.F64.names, 1.0)
    assert bridge.F64.unpack(bridge.F64.pack(values)) == values
    with pytest.raises(ValueError, match="alpha"):
        bridge.F64.pack({k: v for k, v in values.items() if k != "alpha"})
    with pytest.raises(ValueError, match="extra"):
        bridge.F64.pack({**values, "extra": 0.0})


@needs_c
def test_the_compiled_loop_refuses_arguments_off_its_layout() -> None:
    """Wrong lengths of the state arrays, a missing buffer or a wrong item size: an error,
    never a read past an array."""
    assert bridge.compiled is not None
    capsule = np.random.default_rng(0).bit_generator.capsule
    f64 = np.zeros(len(bridge.F64.names))
    i64 = np.zeros(len(bridge.I64.names), dtype=np.int64)
    buffers = {name: np.zeros(4, dtype=np.float64 if size == 8 else np.int8)
               for name, size in bridge.BUFFERS}
    with pytest.raises(ValueError, match="disagree"):
        bridge.compiled.run_iterations(capsule, buffers, f64[:-1], i64)
    with pytest.raises(ValueError, match="disagree"):
        bridge.compiled.run_iterations(capsule, buffers, f64, np.zeros(len(i64) + 1, np.int64))
    with pytest.raises(ValueError, match="disagree"):
        bridge.compiled.run_iterations(capsule, {k: v for k, v in buffers.items()
                                                 if k != "tau"}, f64, i64)
    with pytest.raises(KeyError, match="tau"):
        bridge.compiled.run_iterations(capsule, {("x" if k == "tau" else k): v
                                                 for k, v in buffers.items()}, f64, i64)
    with pytest.raises(ValueError, match="new_best"):
        bridge.compiled.run_iterations(capsule, {**buffers, "new_best": np.zeros(4)}, f64, i64)


def test_unknown_kernel_is_refused() -> None:
    with pytest.raises(ValueError, match="kernel 'fortran'"):
        Colony([0, 0], [1, 1], np.zeros((0, 2, 2)), (), ColonyParams(), kernel="fortran")


@cache
def scene_route(name: str):
    prob = problem_for(name)
    scene = prob.scene
    route = plan_route(prob.free_space, scene.start, scene.target)
    return (np.asarray(scene.start, float), np.asarray(scene.target, float),
            np.asarray(route.portals, float), tuple(scene.obstacles))


def zigzag(n: int):
    portals = np.array([[(10.0 * (k + 1), 0.0 if k % 2 else 10.0),
                         (10.0 * (k + 1), 20.0 if k % 2 else 30.0)] for k in range(n)])
    return np.array([0.0, 10.0]), np.array([10.0 * (n + 1), 15.0]), portals, ()


def assert_same(a, b) -> None:
    assert a.iteration == b.iteration
    assert a.best_length == b.best_length
    assert a.best_iteration == b.best_iteration
    assert a.restarts == b.restarts
    assert a.restarted == b.restarted
    for field in ("history", "iter_best_history", "stagnation_history", "pheromone", "tours",
                  "lengths", "best_path", "best_lambdas", "grid_values", "lambdas"):
        x, y = getattr(a, field), getattr(b, field)
        assert np.array_equal(x, y, equal_nan=True), field
    assert (a.iter_best, a.iter_worst, a.q0) == (b.iter_best, b.iter_worst, b.q0)


def both(route, **changes):
    s, t, portals, obstacles = route
    p = ColonyParams().replace(**changes)
    return (Colony(s, t, portals, obstacles, p, kernel="numpy"),
            Colony(s, t, portals, obstacles, p, kernel="c"))


CASES = [
    {},
    {"grid": "paper"},
    {"variant": "classic"},
    {"ants": 1},
    {"ants": 7, "iterations": 300},
    {"alpha": 1.0},
    {"alpha": 0.0},
    {"alpha": 5.0, "beta": 0.0},
    {"refine": True},
    {"restart": "off", "mmas": "off", "local_search": "off"},
    {"mmas": "off"},
    {"global_update": "paper"},
    {"global_update": "classic"},
    {"delta": 0.0},
    {"delta": 1.0, "rho": 0.05},
    {"grid": 41},
    {"variant": "classic", "grid": 41, "refine": True},
]


@needs_c
@pytest.mark.parametrize("changes", CASES, ids=lambda c: ",".join(f"{k}={v}" for k, v in
                                                                 c.items()) or "defaults")
def test_paper_route_same_run(changes: dict) -> None:
    changes = dict(changes)
    ref, fast = both(scene_route("paper"), iterations=changes.pop("iterations", 200), **changes)
    assert_same(ref.run(), fast.run())


@needs_c
@pytest.mark.parametrize("name", sorted(p.stem for p in list_scenes()))
@pytest.mark.parametrize("seed", [0, 1])
def test_every_shipped_scene_same_run(name: str, seed: int) -> None:
    ref, fast = both(scene_route(name), iterations=150, seed=seed, refine=seed == 1)
    assert_same(ref.run(), fast.run())


@needs_c
@pytest.mark.parametrize("n", [1, 2, 30, 60])
def test_long_and_short_routes_same_run(n: int) -> None:
    """Beyond 24 links the reference descends with numpy (local_search.descend), below with
    lists."""
    ref, fast = both(zigzag(n), iterations=60, ants=20)
    assert_same(ref.run(), fast.run())


@needs_c
def test_step_by_step_with_live_changes_same_run() -> None:
    """The viewer's way: one step at a time, parameters changed between steps."""
    ref, fast = both(scene_route("paper"), iterations=120)
    plan = {10: {"alpha": 3.0}, 20: {"beta": 0.0}, 35: {"rho": 0.05, "delta": 0.9},
            50: {"local_search": "off"}, 70: {"mmas": "off", "restart": "off"},
            90: {"local_rate": 0.1, "epsilon": 2.0}}
    for it in range(1, 121):
        if it in plan:
            assert ref.set_params(**plan[it]) == fast.set_params(**plan[it])
        assert_same(ref.step(), fast.step())


@needs_c
def test_structural_change_restarts_both_the_same() -> None:
    ref, fast = both(scene_route("forest"), iterations=80)
    for _ in range(30):
        ref.step()
        fast.step()
    assert ref.set_params(ants=12, seed=5) and fast.set_params(ants=12, seed=5)
    assert_same(ref.run(), fast.run())


def test_degenerate_routes_run_on_either_kernel() -> None:
    """No links (S and T in one cell) and S == T are handled before any kernel."""
    for kernel in bridge.KERNELS if bridge.compiled is not None else ("numpy",):
        c = Colony([0, 0], [3, 4], np.zeros((0, 2, 2)), (), ColonyParams(iterations=5),
                   kernel=kernel)
        assert c.run().best_length == 5.0


@pytest.mark.parametrize("make,seed", [("star", 0), ("star", 1), ("forest", 0), ("forest", 2),
                                       ("shipped", 0)])
def test_obstacle_distance_equals_shapely(make: str, seed: int) -> None:
    """d(j, b) from the segment tree is exactly the least of shapely.distance over the
    obstacles, for points outside, on vertices, on edges and inside obstacles; and, but for
    rounding, the distance to their union (the shipped scenes' obstacles all at once overlap)."""
    import shapely

    from planner.geometry import ObstacleDistance
    from planner.scene.validate import scene_from_dict
    from tests.support.big_scenes import grid_forest_scene, star_polygon_scene

    if make == "shipped":
        polys = [o for p in list_scenes() for o in problem_for(p.stem).scene.obstacles]
    else:
        data = star_polygon_scene(400, seed) if make == "star" else grid_forest_scene(60, seed)
        polys = list(scene_from_dict(data).obstacles)
    union = shapely.union_all(polys)
    rng = np.random.default_rng(seed)
    xmin, ymin, xmax, ymax = union.bounds
    coords = shapely.get_coordinates(union)
    edge_pts = coords[:-1] + (coords[1:] - coords[:-1]) * rng.random((len(coords) - 1, 1))
    pts = np.vstack([rng.uniform((xmin - 5, ymin - 5), (xmax + 5, ymax + 5), (3000, 2)),
                     coords, edge_pts])
    got = ObstacleDistance(polys)(pts)
    each = shapely.distance(shapely.points(pts)[:, None], np.array(polys, dtype=object)[None])
    assert np.array_equal(got, each.min(axis=1))
    np.testing.assert_allclose(got, shapely.distance(shapely.points(pts), union), rtol=0,
                               atol=1e-12 * max(xmax - xmin, ymax - ymin))
    assert (got == 0).sum() >= len(coords)  # the vertices at least
