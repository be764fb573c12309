"""A parameter study: scenes x the cartesian product of colony parameter lists x seeds.

A :class:`Study` is plain data (JSON in, JSON out): which scenes, a list of values for every
colony parameter declared in ``planner/colony/params.py`` (a parameter not given keeps its default),
how many seeds and how the per-run seeds are made. Every value is checked with the
declaration's own :func:`~planner.colony.params.validate_value`, so a study accepts exactly what
``antlink solve`` accepts, one value at a time.

Seeds: with ``seeding="spawn"`` (``antlink sweep``) run ``k`` of every (scene, parameters)
pair gets the colony seed drawn from child ``k`` of ``numpy.random.SeedSequence(seed)``;
with ``"consecutive"`` (``antlink bench``, as documented there) it is ``seed + k``. Either
way a run's seed depends only on the study and ``k``, never on how runs are grouped into
tasks or which worker runs them, so a study gives the same numbers on any number of workers.
The same ``k`` gives the same seed in every variant (common random numbers: paired
comparisons).

Pure: no numpy at import (the seeds import it when asked for).
"""

from __future__ import annotations

import hashlib
import itertools
import json
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

from planner.colony.params import COLONY_PARAMS, PARAMS_BY_NAME, ColonyParams, validate_value

__all__ = ["Study", "StudyError", "SWEPT_PARAMS", "MAX_RUNS", "params_key", "scene_hash"]

SWEPT_PARAMS: tuple[str, ...] = tuple(p.name for p in COLONY_PARAMS if p.name != "seed")
"""The colony parameters a study may list (the seed is the study's own: ``seeds``/``seed``)."""

MAX_RUNS = 10_000_000
"""Refuse studies larger than this (a typo like ``--seeds 1e9`` must not fill the disk)."""

MAX_SEEDS = 1_000_000
SEEDINGS = ("spawn", "consecutive")
STUDY_KEYS = ("scenes", "params", "seeds", "seed", "seeding")


class StudyError(ValueError):
    """An invalid study (file or flags); the message is one line naming the problem."""


def params_key(params: dict[str, Any]) -> str:
    """Canonical JSON of one parameter set (sorted keys): the store's key for a variant."""
    return json.dumps(params, sort_keys=True, separators=(",", ":"))


def _check_list(name: str, values: Any) -> list[Any]:
    decl = PARAMS_BY_NAME[name]
    if not isinstance(values, (list, tuple)):
        values = [values]
    if len(values) == 0:
        raise StudyError(f"{name}: empty list (give at least one value)")
    out: list[Any] = []
    for v in values:
        if isinstance(v, (list, dict, tuple)):
            raise StudyError(f"{name}: expected a list of values, found a nested "
                             f"{'list' if isinstance(v, (list, tuple)) else 'object'}")
        if decl.kind == "bool" and isinstance(v, str) and v in ("on", "off"):
            v = v == "on"
        try:
            v = validate_value(decl, v)
        except ValueError as exc:
            raise StudyError(str(exc)) from None
        if v not in out:  # a repeated value would only run the same variant twice
            out.append(v)
    return out


@dataclass(frozen=True)
class Study:
    """What to run: ``scenes`` x product of ``params`` lists x ``seeds`` runs.

    Attributes:
        scenes: scene names or paths (empty: every shipped scene).
        params: one list of values per swept parameter name (validated; see
            :data:`SWEPT_PARAMS`); missing names take their declared default.
        seeds: runs per (scene, parameters) pair.
        seed: root of the seeds (``SeedSequence`` entropy, or the first seed).
        seeding: ``"spawn"`` or ``"consecutive"`` (module docstring).
    """

    scenes: tuple[str, ...] = ()
    params: dict[str, tuple[Any, ...]] = field(default_factory=dict)
    seeds: int = 10
    seed: int = 0
    seeding: str = "spawn"

    def __post_init__(self) -> None:
        unknown = sorted(set(self.params) - set(SWEPT_PARAMS))
        if unknown:
            hint = " (the study's seed is 'seed' at the top level)" if "seed" in unknown else ""
            raise StudyError(f"unknown colony parameter(s): {', '.join(unknown[:5])}{hint}")
        checked = {name: tuple(_check_list(name, self.params[name]))
                   for name in SWEPT_PARAMS if name in self.params}
        object.__setattr__(self, "params", checked)
        if isinstance(self.seeds, bool) or not isinstance(self.seeds, int) \
                or not 1 <= self.seeds <= MAX_SEEDS:
            raise StudyError(f"seeds={self.seeds!r}: expected an integer in [1, {MAX_SEEDS}]")
        try:
            object.__setattr__(self, "seed", validate_value(PARAMS_BY_NAME["seed"], self.seed))
        except ValueError as exc:
            raise StudyError(str(exc)) from None
        if self.seeding not in SEEDINGS:
            raise StudyError(f"seeding={self.seeding!r}: expected one of {', '.join(SEEDINGS)}")
        if not isinstance(self.scenes, (list, tuple)) or \
                not all(isinstance(s, str) and s for s in self.scenes):
            raise StudyError("scenes: expected a list of scene names or paths")
        object.__setattr__(self, "scenes", tuple(self.scenes))
        runs = max(1, len(self.scenes)) * self.n_variants * self.seeds
        if runs > MAX_RUNS:
            raise StudyError(f"the study has {runs} runs per scene set, more than the "
                             f"{MAX_RUNS} allowed; split it")

    @classmethod
    def from_dict(cls, data: Any) -> Study:
        """A study from its JSON form ``{"scenes": [...], "params": {"alpha": [..]}, ...}``.

        Raises:
            StudyError: for anything but that form, naming the key or value.
        """
        if not isinstance(data, dict):
            raise StudyError("a study must be a JSON object with keys "
                             f"{', '.join(STUDY_KEYS)}")
        unknown = sorted(str(k)[:40] for k in set(data) - set(STUDY_KEYS))
        if unknown:
            raise StudyError(f"unknown study key(s): {', '.join(unknown[:5])} "
                             f"(allowed: {', '.join(STUDY_KEYS)})")
        params = data.get("params", {})
        if not isinstance(params, dict):
            raise StudyError("params: expected an object of name: [values]")
        scenes = data.get("scenes", [])
        if isinstance(scenes, str):
            scenes = [scenes]
        return cls(scenes=tuple(scenes) if isinstance(scenes, list) else scenes,
                   params=dict(params), seeds=data.get("seeds", 10),
                   seed=data.get("seed", 0), seeding=data.get("seeding", "spawn"))

    def to_dict(self) -> dict[str, Any]:
        """The JSON form (:meth:`from_dict` reads it back)."""
        return {"scenes": list(self.scenes),
                "params": {k: list(v) for k, v in self.params.items()},
                "seeds": self.seeds, "seed": self.seed, "seeding": self.seeding}

    @property
    def swept(self) -> tuple[str, ...]:
        """Names of the parameters with more than one value, in declaration order."""
        return tuple(n for n, v in self.params.items() if len(v) > 1)

    @property
    def n_variants(self) -> int:
        """Number of parameter sets (the size of the cartesian product)."""
        n = 1
        for values in self.params.values():
            n *= len(values)
        return n

    def variants(self) -> Iterator[dict[str, Any]]:
        """Every parameter set of the product (all parameters but the seed), in order."""
        base = ColonyParams().to_dict()
        del base["seed"]
        names = list(self.params)
        for combo in itertools.product(*(self.params[n] for n in names)):
            d = dict(base)
            d.update(zip(names, combo))
            yield d

    def run_seeds(self) -> list[int]:
        """The colony seed of run ``k`` = 0 .. seeds - 1 (the same in every variant)."""
        if self.seeding == "consecutive":
            hi = int(PARAMS_BY_NAME["seed"].bounds[1])
            if self.seed + self.seeds - 1 > hi:
                raise StudyError(f"seed {self.seed} + {self.seeds} seeds exceeds the "
                                 f"largest seed {hi}")
            return [self.seed + k for k in range(self.seeds)]
        import numpy as np

        children = np.random.SeedSequence(self.seed).spawn(self.seeds)
        return [int(c.generate_state(1, dtype=np.uint32)[0]) for c in children]


def scene_hash(scene_dict: dict[str, Any]) -> str:
    """Content hash of a scene (sha256 of its canonical JSON), first 16 hex digits."""
    text = json.dumps(scene_dict, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]

