"""The colony's parameter declaration: ranges, ColonyParams, generated CLI flags."""

from __future__ import annotations

import argparse

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.colony.params import (
    COLONY_PARAMS,
    PARAMS_BY_NAME,
    STRUCTURAL,
    ColonyParams,
    add_colony_arguments,
    colony_params_from_args,
)

REQUIRED_FLAGS = (
    "--variant --ants --iterations --alpha --beta --rho --q --tau0 --local-rate --delta --mu0 "
    "--epsilon --grid --refine --seed"
).split()


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="antlink solve")
    add_colony_arguments(parser)
    return parser


def test_declaration_is_well_formed() -> None:
    names = [p.name for p in COLONY_PARAMS]
    assert len(set(names)) == len(names)
    for p in COLONY_PARAMS:
        assert p.name.isidentifier()
        assert p.flag == "--" + p.name.replace("_", "-")
        assert p.kind in ("int", "float", "choice", "bool", "grid")
        assert p.help and "\n" not in p.help
        assert p.label
        if p.kind in ("int", "float", "grid"):
            assert p.lo is not None and p.hi is not None and p.lo <= p.hi and p.step
        if p.kind == "choice":
            assert p.default in p.choices
    flags = {p.flag for p in COLONY_PARAMS}
    assert set(REQUIRED_FLAGS) <= flags


def test_defaults_follow_table_one() -> None:
    d = ColonyParams()
    assert (d.iterations, d.ants, d.alpha, d.beta, d.rho, d.tau0, d.local_rate) == (
        500, 40, 1.2, 3.5, 0.6, 1.5, 0.8)
    assert d.grid == 11 and d.variant == "improved" and d.refine is False
    assert 0.5 <= d.delta <= 1.0  # the paper's range for delta
    assert d.mu0 >= 1.0 and d.epsilon > 0.0
    for p in COLONY_PARAMS:
        assert getattr(d, p.name) == p.default


def test_structural_set() -> None:
    assert STRUCTURAL == {"variant", "ants", "iterations", "grid", "refine", "corridors",
                          "seed"}


def test_replace_validates_and_names_the_parameter() -> None:
    d = ColonyParams()
    assert d.replace(alpha=2.0).alpha == 2.0
    assert d.replace(grid="paper").grid == "paper"
    assert d.replace(grid=21).grid == 21
    with pytest.raises(ValueError, match=r"rho=1\.5"):
        d.replace(rho=1.5)
    with pytest.raises(ValueError, match="ants"):
        d.replace(ants=0)
    with pytest.raises(ValueError, match="variant"):
        d.replace(variant="fancy")
    with pytest.raises(ValueError, match="grid"):
        d.replace(grid="coarse")
    with pytest.raises(ValueError, match="refine"):
        d.replace(refine=1)
    with pytest.raises(ValueError, match="ants"):
        d.replace(ants=True)
    with pytest.raises(ValueError, match="alpha"):
        d.replace(alpha=float("nan"))
    with pytest.raises(ValueError, match="bogus"):
        d.replace(bogus=1)
    assert d.alpha == 1.2  # frozen, unchanged


def test_dict_round_trip_and_unknown_keys() -> None:
    p = ColonyParams(grid="paper", seed=7, refine=True)
    assert ColonyParams.from_dict(p.to_dict()) == p
    assert ColonyParams.from_dict({"ants": 10}).ants == 10
    with pytest.raises(ValueError, match="foo, zap"):
        ColonyParams.from_dict({"zap": 1, "foo": 2, "ants": 3})


def test_cli_defaults_and_values() -> None:
    ns = _parser().parse_args([])
    assert colony_params_from_args(ns) == ColonyParams()
    ns = _parser().parse_args(
        "--variant classic --ants 10 --iterations 50 --alpha 1 --beta 2 --rho 0.5 --q 10 "
        "--tau0 1 --local-rate 0.3 --delta 0.7 --mu0 1.5 --epsilon 0.5 --grid paper --refine "
        "--seed 3 --global-update floor --global-floor 0.02".split()
    )
    p = colony_params_from_args(ns)
    assert p == ColonyParams(variant="classic", ants=10, iterations=50, alpha=1.0, beta=2.0,
                             rho=0.5, q=10.0, tau0=1.0, local_rate=0.3, delta=0.7, mu0=1.5,
                             epsilon=0.5, grid="paper", refine=True, seed=3,
                             global_update="floor", global_floor=0.02)
    assert colony_params_from_args(_parser().parse_args(["--grid", "21"])).grid == 21


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["--alpha", "11"], "argument --alpha: '11': out of range [0, 10]"),
        (["--ants", "0"], "argument --ants: '0': out of range"),
        (["--ants", "2.5"], "argument --ants: '2.5': expected an integer"),
        (["--rho", "x"], "argument --rho: 'x': expected a number"),
        (["--grid", "1"], "argument --grid: '1': out of range"),
        (["--grid", "fine"], "argument --grid: 'fine': expected an integer or paper"),
        (["--variant", "x"], "argument --variant: invalid choice"),
    ],
)
def test_cli_errors_are_one_line(argv: list[str], fragment: str, capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        _parser().parse_args(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert fragment in err[-1]


def _value_strategy(p):
    if p.kind == "bool":
        return st.booleans()
    if p.kind == "choice":
        return st.sampled_from(p.choices)
    if p.kind == "int":
        return st.integers(int(p.lo), int(p.hi))
    if p.kind == "grid":
        return st.one_of(st.integers(int(p.lo), int(p.hi)), st.sampled_from(p.choices))
    return st.floats(p.lo, p.hi, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(st.fixed_dictionaries({p.name: _value_strategy(p) for p in COLONY_PARAMS}))
def test_any_valid_value_round_trips(values: dict) -> None:
    p = ColonyParams(**values)
    assert ColonyParams.from_dict(p.to_dict()) == p
    argv: list[str] = []
    for name, value in values.items():
        decl = PARAMS_BY_NAME[name]
        if decl.kind == "bool":
            argv.append(decl.flag if value else "--no-" + decl.flag[2:])
        else:
            argv += [decl.flag, repr(value) if isinstance(value, float) else str(value)]
    assert colony_params_from_args(_parser().parse_args(argv)) == p
