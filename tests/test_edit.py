"""planner/scene/edit.py: every edit and every refusal, validated like a scene file; undo/redo."""

from __future__ import annotations

import json

import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon

from planner.formats.load import load_scene
from planner.scene.edit import (
    MAX_DRAWN_VERTICES,
    EditStack,
    add_obstacle,
    delete_obstacle,
    move_obstacle,
    move_vertex,
)
from planner.scene.errors import SceneError
from planner.scene.validate import scene_from_dict

SQUARE = [(90.0, 90.0), (110.0, 90.0), (110.0, 110.0), (90.0, 110.0)]


@pytest.fixture(scope="module")
def paper():
    return load_scene("paper")


def reloads(scene):
    """The edited scene survives a trip through the scene file format unchanged."""
    again = scene_from_dict(json.loads(json.dumps(scene.to_dict())))
    assert again.to_dict() == scene.to_dict()
    return again


def test_add_obstacle(paper):
    out = add_obstacle(paper, SQUARE)
    assert len(out.obstacles) == 5 and len(paper.obstacles) == 4  # the input is untouched
    assert out.obstacles[4].equals(Polygon(SQUARE))
    assert out.obstacles[4].exterior.is_ccw
    assert out.start == paper.start and out.name == paper.name
    reloads(out)


def test_add_clockwise_and_closed_ring(paper):
    ring = SQUARE[::-1] + [SQUARE[-1]]
    out = add_obstacle(paper, ring)
    assert len(out.obstacles[4].exterior.coords) == 5  # four vertices, the closing one dropped
    assert out.obstacles[4].exterior.is_ccw


def test_add_overlapping_merges(paper):
    # overlaps obstacle 1 (40,140)-(60,120)-(100,140)-(60,160)
    out = add_obstacle(paper, [(80.0, 125.0), (95.0, 125.0), (95.0, 150.0), (80.0, 150.0)])
    assert len(out.obstacles) == 4
    merged = out.obstacles[0]
    assert merged.contains(Point(90.0, 130.0)) and merged.contains(Point(50.0, 140.0))
    assert merged.area == pytest.approx(
        shapely.union(paper.obstacles[0],
                      Polygon([(80, 125), (95, 125), (95, 150), (80, 150)])).area)
    reloads(out)


def test_add_over_two_obstacles_merges_all(paper):
    # a bar across obstacles 3 and 4 (right side of the field)
    bar = [(130.0, 60.0), (150.0, 60.0), (150.0, 130.0), (130.0, 130.0)]
    out = add_obstacle(paper, bar)
    assert len(out.obstacles) == 3
    assert any(o.contains(Point(140.0, 50.0)) and o.contains(Point(150.0, 150.0))
               for o in out.obstacles)


def test_add_merge_enclosing_a_hole_refused(paper):
    # a U under obstacle 4 whose arms reach into it: the union would enclose free space
    u = [(115.0, 30.0), (175.0, 30.0), (175.0, 45.0), (165.0, 45.0), (165.0, 36.0),
         (125.0, 36.0), (125.0, 45.0), (115.0, 45.0)]
    # (its arms reach over obstacle 4's base at y = 40, the bar below it stays under it)
    with pytest.raises(SceneError, match="enclose free space"):
        add_obstacle(paper, u)


@pytest.mark.parametrize("vertices, words", [
    ([(1.0, 1.0), (2.0, 2.0)], "at least 3 vertices"),
    ([(90.0, 90.0), (110.0, 110.0), (110.0, 90.0), (90.0, 110.0)], "not a simple polygon"),
    ([(190.0, 10.0), (210.0, 10.0), (200.0, 20.0)], "outside the bounds"),
    ([(10.0, 170.0), (30.0, 170.0), (30.0, 190.0), (10.0, 190.0)], "start (20, 180) lies inside"),
    ([(150.0, 85.0), (170.0, 85.0), (170.0, 95.0), (150.0, 95.0)], "target"),
    ([(90.0, 90.0), (100.0, 90.0), (110.0, 90.0)], "zero area"),
    ([(90.0, 90.0), (110.0, 90.0), (110.0, 90.0), (90.0, 110.0)], "repeats vertex"),
    ([(90.0, 90.0), (float("nan"), 90.0), (90.0, 110.0)], "non-finite"),
    ("garbage", "list of [x, y]"),
    ([(1.0, 2.0, 3.0)] * 3, "list of [x, y]"),
    ([(float(i), float(i % 2)) for i in range(MAX_DRAWN_VERTICES + 1)], "limit"),
])
def test_add_refusals(paper, vertices, words):
    with pytest.raises(SceneError) as err:
        add_obstacle(paper, vertices)
    msg = str(err.value)
    assert words in msg and "\n" not in msg
    assert not msg.startswith("edit:")  # the loader's source prefix is reworded
    if "simple" in words or "outside" in words or "inside" in words:
        assert "the new obstacle" in msg


def test_add_touching_at_one_point_refused(paper):
    # a triangle whose tip touches obstacle 4's vertex (140, 80)
    with pytest.raises(SceneError, match="single point"):
        add_obstacle(paper, [(130.0, 95.0), (150.0, 95.0), (140.0, 80.0)])


def test_add_sharing_an_edge_is_kept_separate(paper):
    # obstacle 4's bottom edge (120,40)-(170,40): a box below it shares that edge exactly
    out = add_obstacle(paper, [(120.0, 20.0), (170.0, 20.0), (170.0, 40.0), (120.0, 40.0)])
    assert len(out.obstacles) == 5


def test_move_obstacle(paper):
    out = move_obstacle(paper, 1, 5.0, -10.0)
    a, b = paper.obstacles[1], out.obstacles[1]
    assert b.bounds == pytest.approx((a.bounds[0] + 5, a.bounds[1] - 10, a.bounds[2] + 5,
                                      a.bounds[3] - 10))
    assert [o.wkt for k, o in enumerate(out.obstacles) if k != 1] == \
        [o.wkt for k, o in enumerate(paper.obstacles) if k != 1]
    reloads(out)


def test_move_obstacle_onto_another_merges(paper):
    out = move_obstacle(paper, 3, 0.0, 30.0)  # obstacle 4 up into obstacle 3
    assert len(out.obstacles) == 3


@pytest.mark.parametrize("args, words", [
    ((1, 0.0, 200.0), "outside the bounds"),
    ((0, -40.0, 40.0), "start"),
    ((3, 20.0, 20.0), "target"),
    ((9, 1.0, 1.0), "no obstacle 10 (the scene has 4)"),
    ((-1, 1.0, 1.0), "no obstacle"),
    ((True, 1.0, 1.0), "no obstacle"),
    (("1", 1.0, 1.0), "no obstacle"),
    ((0, float("inf"), 0.0), "non-finite"),
    ((0, "x", 0.0), "two numbers"),
])
def test_move_refusals(paper, args, words):
    with pytest.raises(SceneError) as err:
        move_obstacle(paper, *args)
    assert words in str(err.value) and "\n" not in str(err.value)


def test_move_names_the_moved_obstacle(paper):
    with pytest.raises(SceneError, match="the moved obstacle"):
        move_obstacle(paper, 1, 0.0, 200.0)


def test_delete_obstacle(paper):
    out = delete_obstacle(paper, 0)
    assert len(out.obstacles) == 3
    assert [o.wkt for o in out.obstacles] == [o.wkt for o in paper.obstacles[1:]]
    assert len(delete_obstacle(delete_obstacle(delete_obstacle(out, 0), 0), 0).obstacles) == 0
    with pytest.raises(SceneError, match="no obstacle 5"):
        delete_obstacle(paper, 4)


def test_move_vertex(paper):
    out = move_vertex(paper, 3, 2, (140.0, 90.0))  # obstacle 4's apex up by 10
    assert tuple(out.obstacles[3].exterior.coords[2]) == (140.0, 90.0)
    assert out.obstacles[3].area > paper.obstacles[3].area
    reloads(out)


@pytest.mark.parametrize("args, words", [
    ((0, 0, (110.0, 150.0)), "not a simple polygon"),  # a bow tie
    ((3, 2, (140.0, 250.0)), "outside the bounds"),
    ((3, 2, (160.0, 95.0)), "target"),
    ((3, 3, (1.0, 1.0)), "no vertex 4 (it has 3)"),
    ((3, -1, (1.0, 1.0)), "no vertex"),
    ((7, 0, (1.0, 1.0)), "no obstacle 8"),
    ((3, 2, (float("nan"), 1.0)), "non-finite"),
    ((3, 2, (1.0,)), "two numbers"),
])
def test_move_vertex_refusals(paper, args, words):
    with pytest.raises(SceneError) as err:
        move_vertex(paper, *args)
    assert words in str(err.value) and "\n" not in str(err.value)


def test_move_vertex_into_another_obstacle_merges(paper):
    out = move_vertex(paper, 3, 2, (140.0, 115.0))  # apex of 4 into obstacle 3
    assert len(out.obstacles) == 3


def test_explicit_links_dropped_on_edit():
    base = load_scene("paper")
    data = base.to_dict()
    data["links"] = []
    scene = scene_from_dict(data)
    assert scene.links == ()
    assert add_obstacle(scene, SQUARE).links is None


def test_edit_stack_undo_redo(paper):
    stack = EditStack(paper)
    assert stack.current is paper and not stack.can_undo and not stack.can_redo
    a = stack.apply(add_obstacle(paper, SQUARE))
    b = stack.apply(delete_obstacle(a, 0))
    assert stack.undo() is a and stack.undo() is paper
    with pytest.raises(IndexError, match="nothing to undo"):
        stack.undo()
    assert stack.redo() is a and stack.redo() is b
    with pytest.raises(IndexError, match="nothing to redo"):
        stack.redo()
    stack.undo()
    c = stack.apply(move_obstacle(a, 0, 1.0, 1.0))  # a new edit drops the redo branch
    assert not stack.can_redo and stack.current is c and stack.depth == 2


def test_edit_stack_keeps_its_limit(paper):
    stack = EditStack(paper, limit=60)
    scenes = [paper]
    for k in range(80):
        scenes.append(stack.apply(move_obstacle(scenes[-1], 0, 0.1 if k % 2 else -0.1, 0.0)))
    undone = 0
    while stack.can_undo:
        stack.undo()
        undone += 1
    assert undone == 60 and stack.current is scenes[20]
    with pytest.raises(ValueError):
        EditStack(paper, limit=0)


@settings(max_examples=25, deadline=None)
@given(x=st.floats(5, 185), y=st.floats(5, 185), w=st.floats(1, 40), h=st.floats(1, 40))
def test_any_box_is_added_or_refused_in_one_line(paper, x, y, w, h):
    """A box anywhere: either a valid scene with the box's area covered, or one line."""
    box = [(x, y), (x + w, y), (x + w, y + h), (x, y + h)]
    try:
        out = add_obstacle(paper, box)
    except SceneError as exc:
        assert "\n" not in str(exc) and str(exc)
        return
    covered = shapely.union_all(out.obstacles)
    assert covered.buffer(1e-6).contains(Polygon(box))
    reloads(out)
