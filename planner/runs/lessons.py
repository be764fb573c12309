"""Lesson presets: a walk through the paper's figures, one caption per step.

A :class:`Lesson` is plain data (scene, S/T, colony parameters and, per step, what to show and
whether to play), so any front end can present it; the viewer applies a step's settings
through its ordinary requests. The paper's Figures 1-4: the environment with its link lines
and V labels, the Dijkstra route, the Dijkstra route against the colony's refined path, and
the iteration graph.
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["LessonStep", "Lesson", "LESSONS", "load_lesson"]


@dataclass(frozen=True)
class LessonStep:
    """One figure: its title, a one-sentence caption, the layers to show, and the run.

    ``run`` is "still" (nothing moves), "dijkstra" (replay the search, animated) or
    "colony" (play the colony from a fresh start, Dijkstra skipped).
    """

    title: str
    caption: str
    layers: frozenset[str]
    run: str = "still"
    speed: int = 20


@dataclass(frozen=True)
class Lesson:
    name: str
    scene: str
    steps: tuple[LessonStep, ...]
    params: dict[str, object] = field(default_factory=dict)


_BASE = frozenset({"obstacles", "links", "labels"})

LESSONS: dict[str, Lesson] = {
    "paper": Lesson(
        name="paper",
        scene="paper",
        params={"variant": "improved", "ants": 40, "iterations": 200, "seed": 0},
        steps=(
            LessonStep("Fig. 1: the environment",
                       "Four obstacles in a 200 m field; the red dashed free link lines join "
                       "obstacle corners and walls, and their midpoints V1..V20 are where the "
                       "robot may cross.", _BASE),
            LessonStep("Fig. 2: the Dijkstra route",
                       "Dijkstra moves one node at a time from N (tentative) to M (settled) "
                       "until T is settled: the blue line S V8 V7 V6 V12 V13 V11 T is the "
                       "shortest route through the midpoints.", _BASE | {"dijkstra"},
                       run="dijkstra"),
            LessonStep("Fig. 3: Dijkstra against the refined path",
                       "The ants slide each path point along its link line, and the green "
                       "best path comes out much shorter than Dijkstra's blue one.",
                       _BASE | {"dijkstra", "ants", "pheromone", "best"}, run="colony"),
            LessonStep("Fig. 4: the iteration graph",
                       "The convergence plot (Run tab) shows the best length falling over the "
                       "iterations; press Reveal optimum to compare it with the exact optima.",
                       _BASE | {"dijkstra", "best", "corridor"}, run="colony", speed=60),
        ),
    ),
}
"""Shipped lessons by name."""


def load_lesson(name: str) -> Lesson:
    """A shipped lesson.

    Raises:
        ValueError: for an unknown name.
    """
    try:
        return LESSONS[name]
    except KeyError:
        raise ValueError(f"unknown lesson {name!r} (known: {', '.join(LESSONS)})") from None
