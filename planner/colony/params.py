"""The colony's parameters, declared once.

Every parameter of the ant colony (``planner/colony/colony.py``) is declared here as a
:class:`Param`: name, CLI flag, default, range, slider step, one-line help, kind and whether
changing it restarts the colony. The CLI flags (:func:`add_colony_arguments`) and the viewer's
sliders are generated from :data:`COLONY_PARAMS`; :class:`ColonyParams` holds one value per
parameter and validates every change against the declared range.

Defaults follow Table I of the paper where it speaks (Nc 500, m 40, alpha 1.2, beta 3.5,
rho 0.6, tau0 1.5, lambda 0.8); the others were chosen by measurement, see
``docs/parameters.md``.

This module is pure (no numpy, no viser) so that any front end can import it cheaply.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any

__all__ = [
    "Param",
    "COLONY_PARAMS",
    "PARAMS_BY_NAME",
    "STRUCTURAL",
    "ColonyParams",
    "validate_value",
    "validate_viewer_value",
    "add_colony_arguments",
    "arg_type",
    "colony_params_from_args",
]

GridValue = int | str
"""A lambda grid: an int N (N evenly spaced lambdas in [0, 1]) or ``"paper"`` ({0.1..1.0})."""


@dataclass(frozen=True)
class Param:
    """Declaration of one colony parameter.

    Attributes:
        name: Python identifier, the :class:`ColonyParams` field (``local_rate``).
        flag: CLI flag (``--local-rate``).
        default: default value.
        lo, hi: inclusive range for numeric kinds (for ``grid``: the range of the int form).
        step: slider step for numeric kinds.
        help: one-line help text.
        kind: ``"int" | "float" | "choice" | "bool" | "grid"``.
        choices: allowed values for ``choice`` (for ``grid``: the allowed strings).
        structural: True if changing it restarts the colony (see ``Colony.set_params``).
        label: short UI label (``"α"``).
        viewer_hi: upper bound in the browser viewer when tighter than ``hi`` (what one
            browser tab may make the server spend; see :func:`validate_viewer_value`).
    """

    name: str
    flag: str
    default: Any
    lo: float | None
    hi: float | None
    step: float | None
    help: str
    kind: str
    choices: tuple = ()
    structural: bool = False
    label: str = ""
    viewer_hi: float | None = None

    @property
    def bounds(self) -> tuple[float, float]:
        """(lo, hi) of a numeric parameter (kinds int, float, grid: each declares both)."""
        assert self.lo is not None and self.hi is not None, f"{self.name} has no range"
        return self.lo, self.hi


COLONY_PARAMS: tuple[Param, ...] = (
    Param("variant", "--variant", "improved", None, None, None,
          "colony variant: classic (formulas 4-7) or improved (section IV.B)",
          "choice", ("classic", "improved"), True, "variant"),
    Param("ants", "--ants", 40, 1, 2000, 1,
          "number of ants m (Table I: 40)", "int", (), True, "m", 500),
    Param("iterations", "--iterations", 500, 1, 100000, 1,
          "iteration budget Nc (Table I: 500); also sets the q0 schedule", "int", (), True, "Nc",
          20000),
    Param("alpha", "--alpha", 1.2, 0.0, 10.0, 0.1,
          "pheromone exponent alpha (Table I: 1.2)", "float", (), False, "α"),
    Param("beta", "--beta", 3.5, 0.0, 20.0, 0.1,
          "heuristic exponent beta (Table I: 3.5)", "float", (), False, "β"),
    Param("rho", "--rho", 0.6, 0.0, 1.0, 0.05,
          "global evaporation rate rho (Table I: 0.6)", "float", (), False, "ρ"),
    Param("q", "--q", 100.0, 0.0, 100000.0, 1.0,
          "pheromone intensity Q of the global deposit", "float", (), False, "Q"),
    Param("tau0", "--tau0", 1.5, 1e-6, 1000.0, 0.1,
          "initial pheromone tau0, also the local update's target (Table I: 1.5)",
          "float", (), False, "τ0"),
    Param("local_rate", "--local-rate", 0.8, 0.0, 1.0, 0.05,
          "local evaporation rate lambda of formula 14 (Table I: 0.8)",
          "float", (), False, "λ"),
    Param("delta", "--delta", 0.5, 0.0, 1.0, 0.05,
          "q0 schedule coefficient: q0 = delta (Nc - Nm) / Nc (paper: 0.5..1)",
          "float", (), False, "δ"),
    Param("mu0", "--mu0", 1.0, 1.0, 10.0, 0.05,
          "A* weight at the start: mu = 1 + (mu0 - 1) d_jT / d_ST (1 = plain A*)",
          "float", (), False, "μ0"),
    Param("epsilon", "--epsilon", 0.25, 0.0, 10.0, 0.1,
          "obstacle factor exponent epsilon on gamma = 1 / (d(j, b) + r)",
          "float", (), False, "ε"),
    Param("global_update", "--global-update", "floor", None, None, None,
          "improved global update when L_g == L_G: paper (deposit 0), floor, classic (Q/L_g)",
          "choice", ("paper", "floor", "classic"), False, "global"),
    Param("global_floor", "--global-floor", 0.01, 0.0, 1.0, 0.005,
          "floor on (L_g - L_G) / L_G for --global-update floor", "float", (), False, "floor"),
    Param("restart", "--restart", "on", None, None, None,
          "improved: re-initialise the pheromone when the colony stagnates (ours; off = the "
          "paper's dynamics)", "choice", ("on", "off"), False, "restart"),
    Param("mmas", "--mmas", "on", None, None, None,
          "improved: MAX-MIN pheromone limits and best-since-restart deposits (ours, ACOTSP)",
          "choice", ("on", "off"), False, "MMAS"),
    Param("local_search", "--local-search", "on", None, None, None,
          "improved: local search (point moves, segment shifts) on the iteration best (ours)",
          "choice", ("on", "off"), False, "local search"),
    Param("grid", "--grid", 11, 2, 1001, 1,
          "lambda grid: N evenly spaced values in [0, 1], or 'paper' for {0.1, ..., 1.0}",
          "grid", ("paper",), True, "grid", 101),
    Param("refine", "--refine", False, None, None, None,
          "shrink each link's grid around the best lambdas as the colony converges",
          "bool", (), True, "refine"),
    Param("corridors", "--corridors", 1, 1, 16, 1,
          "corridors explored: K distinct link sequences, one colony each under one budget "
          "(1 = the paper's Dijkstra corridor; docs/algorithm.md)", "int", (), True, "K"),
    Param("seed", "--seed", 0, 0, 2**32 - 1, 1,
          "random seed (one numpy Generator per colony)", "int", (), True, "seed"),
)
"""Every colony parameter, in UI order."""

PARAMS_BY_NAME: dict[str, Param] = {p.name: p for p in COLONY_PARAMS}
STRUCTURAL: frozenset[str] = frozenset(p.name for p in COLONY_PARAMS if p.structural)
"""Names of the parameters whose change restarts the colony."""



def _span(param: Param) -> str:
    lo, hi = param.bounds
    return f"[{format_number(lo)}, {format_number(hi)}]"


def format_number(x: float) -> str:
    """A range end as the user types it: whole numbers exactly (not 4.29497e+09)."""
    return str(int(x)) if float(x).is_integer() and abs(x) < 1e16 else f"{x:g}"

def validate_value(param: Param, value: Any) -> Any:
    """Check ``value`` against ``param``'s kind and range and return it normalised.

    Raises:
        ValueError: naming the parameter and the value.
    """
    bad = f"{param.name}={value!r}"
    kind = param.kind
    if kind == "bool":
        if not isinstance(value, bool):
            raise ValueError(f"{bad}: expected true or false")
        return value
    if kind == "choice":
        if value not in param.choices:
            raise ValueError(f"{bad}: expected one of {', '.join(param.choices)}")
        return value
    if kind == "grid":
        if isinstance(value, str):
            if value in param.choices:
                return value
            raise ValueError(f"{bad}: expected an integer in {_span(param)} "
                             f"or {' or '.join(param.choices)}")
        kind = "int"
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                value = int(value)
            else:
                raise ValueError(f"{bad}: expected an integer")
        if not (param.lo <= value <= param.hi):
            raise ValueError(f"{bad}: out of range {_span(param)}")
        return int(value)
    if kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{bad}: expected a number")
        value = float(value)
        if not math.isfinite(value) or not (param.lo <= value <= param.hi):
            raise ValueError(f"{bad}: out of range {_span(param)}")
        return value
    raise ValueError(f"{param.name}: unknown kind {kind!r}")  # pragma: no cover


def validate_viewer_value(param: Param, value: Any) -> Any:
    """:func:`validate_value`, then the viewer's own (tighter) range ``param.viewer_hi``.

    A browser tab must not be able to make the server spend gigabytes (the colony's
    pheromone and lookup tables grow as links x grid^2, its tours as ants x links), so the
    viewer accepts less than the command line does.

    Raises:
        ValueError: naming the parameter, the value and the viewer's range.
    """
    value = validate_value(param, value)
    hi = param.viewer_hi
    if hi is not None and not isinstance(value, str) and value > hi:
        lo, cli_hi = param.bounds
        raise ValueError(f"{param.name}={value!r}: out of the viewer's range "
                         f"[{format_number(lo)}, {format_number(hi)}] "
                         f"(the command line allows up to {format_number(cli_hi)})")
    return value


@dataclass(frozen=True)
class ColonyParams:
    """One value per :data:`COLONY_PARAMS` entry (defaults from the declaration).

    Construct with keywords (validated) or use :meth:`replace` / :meth:`from_dict`.
    """

    variant: str = "improved"
    ants: int = 40
    iterations: int = 500
    alpha: float = 1.2
    beta: float = 3.5
    rho: float = 0.6
    q: float = 100.0
    tau0: float = 1.5
    local_rate: float = 0.8
    delta: float = 0.5
    mu0: float = 1.0
    epsilon: float = 0.25
    global_update: str = "floor"
    global_floor: float = 0.01
    restart: str = "on"
    mmas: str = "on"
    local_search: str = "on"
    grid: GridValue = 11
    refine: bool = False
    corridors: int = 1
    seed: int = 0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = validate_value(PARAMS_BY_NAME[f.name], getattr(self, f.name))
            object.__setattr__(self, f.name, value)

    def replace(self, **changes: Any) -> ColonyParams:
        """Return a copy with ``changes`` applied; each value is range-checked.

        Raises:
            ValueError: for an unknown name or a value out of its declared range.
        """
        unknown = sorted(set(changes) - set(PARAMS_BY_NAME))
        if unknown:
            raise ValueError(f"unknown colony parameter(s): {', '.join(unknown)} (known: "
                             f"{', '.join(PARAMS_BY_NAME)})")
        data = self.to_dict()
        data.update(changes)
        return ColonyParams(**data)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict, one key per parameter (JSON-serialisable)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_dict(cls, data: object) -> ColonyParams:
        """Build from a (possibly partial) dict; missing keys take their defaults.

        Raises:
            ValueError: for a non-dict, naming unknown keys, a nested value, or a value out of
                range (one line each).
        """
        if not isinstance(data, dict):
            kind = {list: "a list", str: "a string", bool: "a boolean", type(None): "null"}.get(
                type(data), f"a {type(data).__name__}")
            raise ValueError(f"colony parameters must be an object of name: value, got {kind}")
        unknown = sorted(ascii(k)[:40] if not isinstance(k, str) or not k.isidentifier()
                         else k for k in set(data) - set(PARAMS_BY_NAME))
        if unknown:
            raise ValueError(f"unknown colony parameter(s): {', '.join(unknown[:5])}")
        for name, value in data.items():
            if isinstance(value, (list, dict, tuple, set)):  # never echo a nested value
                raise ValueError(f"{name}: expected a single value, got a "
                                 f"{'list' if isinstance(value, (list, tuple)) else 'mapping'}")
        return cls(**data)

    def changed_structural(self, other: ColonyParams) -> bool:
        """True if ``other`` differs from ``self`` in any structural parameter."""
        return any(getattr(self, n) != getattr(other, n) for n in STRUCTURAL)


# Keep the dataclass defaults and the declaration in lock step.
assert tuple(f.name for f in fields(ColonyParams)) == tuple(p.name for p in COLONY_PARAMS)
assert all(f.default == PARAMS_BY_NAME[f.name].default for f in fields(ColonyParams))


def arg_type(param: Param) -> Callable[[str], Any]:
    """An argparse ``type=`` callable parsing and range-checking one parameter."""

    def parse(text: str) -> Any:
        kind = param.kind
        try:
            if kind == "grid":
                value: Any = text if text in param.choices else int(text)
            elif kind == "int":
                value = int(text)
            elif kind == "float":
                value = float(text)
            else:
                value = text
        except ValueError:
            what = "an integer" if kind in ("int", "grid") else "a number"
            extra = f" or {' or '.join(param.choices)}" if kind == "grid" else ""
            raise argparse.ArgumentTypeError(f"{text!r}: expected {what}{extra}") from None
        try:
            return validate_value(param, value)
        except ValueError as exc:
            msg = str(exc).split(": ", 1)[-1]
            raise argparse.ArgumentTypeError(f"{text!r}: {msg}") from None

    parse.__name__ = param.name  # argparse names the type in some messages
    return parse


def add_colony_arguments(parser: argparse.ArgumentParser) -> None:
    """Add one flag per :data:`COLONY_PARAMS` entry to ``parser``, in a "colony" group.

    Out-of-range values give argparse's usual one-line error and exit status 2.
    """
    group = parser.add_argument_group("colony", "ant colony parameters (docs/parameters.md)")
    for p in COLONY_PARAMS:
        rng = ""
        if p.kind in ("int", "float"):
            lo, hi = p.bounds
            rng = f" [{format_number(lo)}..{format_number(hi)}]"
        help_text = f"{p.help}{rng} (default: {p.default})"
        if p.kind == "bool":
            group.add_argument(p.flag, dest=p.name, default=p.default,
                               action=argparse.BooleanOptionalAction, help=help_text)
        elif p.kind == "choice":
            group.add_argument(p.flag, dest=p.name, default=p.default, choices=p.choices,
                               help=help_text)
        else:
            metavar = "N|paper" if p.kind == "grid" else p.name.upper()
            group.add_argument(p.flag, dest=p.name, default=p.default, type=arg_type(p),
                               metavar=metavar, help=help_text)


def colony_params_from_args(ns: argparse.Namespace) -> ColonyParams:
    """Collect the colony flags parsed by :func:`add_colony_arguments` into ColonyParams."""
    return ColonyParams(**{p.name: getattr(ns, p.name) for p in COLONY_PARAMS})
