"""`antlink solve`: the JSON contract, the human table, exit codes."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from planner.cli.main import main
from tests.support.helpers import path_is_free, polyline_length


def run_json(capsys, *argv):
    code = main(["solve", *argv, "--json"])
    out = capsys.readouterr().out
    return code, json.loads(out)


def test_json_contract_without_colony(capsys):
    code, r = run_json(capsys, "paper", "--no-colony")
    assert code == 0
    assert {"scene", "start", "target", "links", "dijkstra", "optimum"} <= set(r)
    assert r["scene"] == "paper" and r["start"] == [20, 180] and r["target"] == [160, 90]
    assert len(r["links"]) == 20 and r["links"][7] == [[60, 160], [60, 200]]
    dj = r["dijkstra"]
    assert dj["nodes"] == ["S", "V8", "V7", "V6", "V12", "V13", "V11", "T"]
    assert dj["length"] == pytest.approx(229.0611, abs=1e-4)
    assert dj["path"][1] == [60, 180]
    assert dj["length"] == pytest.approx(polyline_length(dj["path"]))
    opt = r["optimum"]
    assert set(opt) >= {"corridor_length", "corridor_path", "global_length", "global_path"}
    assert opt["corridor_length"] == pytest.approx(polyline_length(opt["corridor_path"]))
    assert opt["global_length"] <= opt["corridor_length"] + 1e-9 < dj["length"]
    assert "aco" not in r


def test_json_with_colony_has_the_aco_object(capsys):
    code, r = run_json(capsys, "paper", "--iterations", "30", "--seed", "7")
    assert code == 0
    aco = r["aco"]
    assert {"variant", "grid", "length", "path", "lambdas", "history", "best_iteration",
            "iterations", "seed", "elapsed_s"} <= set(aco)
    assert aco["iterations"] == 30 and aco["seed"] == 7 and len(aco["history"]) == 30
    assert aco["path"][0] == [20, 180] and aco["path"][-1] == [160, 90]
    assert aco["length"] == pytest.approx(polyline_length(aco["path"]))
    assert r["optimum"]["corridor_length"] - 1e-9 <= aco["length"] <= r["dijkstra"]["length"]


def test_moved_start_and_target(capsys):
    code, r = run_json(capsys, "paper", "--start", "10", "10", "--target", "190", "190",
                       "--no-colony")
    assert code == 0
    assert r["dijkstra"]["path"][0] == [10, 10] and r["dijkstra"]["path"][-1] == [190, 190]
    from planner.formats.load import load_scene

    assert path_is_free(load_scene("paper"), r["optimum"]["global_path"])


def test_no_path_is_exit_3(tmp_path, capsys):
    scene = {"name": "split", "bounds": [0, 0, 10, 10],
             "obstacles": [[[0, 4], [10, 4], [10, 6], [0, 6]]],
             "start": [1, 1], "target": [1, 9]}
    path = tmp_path / "split.json"
    path.write_text(json.dumps(scene))
    code = main(["solve", str(path), "--json"])
    captured = capsys.readouterr()
    assert code == 3
    r = json.loads(captured.out)
    assert r["reachable"] is False and r["dijkstra"]["length"] is None
    assert "no path from S (1, 1) to T (1, 9)" in captured.err
    assert main(["solve", str(path)]) == 3
    assert "no path" in capsys.readouterr().out


def test_human_table(capsys):
    assert main(["solve", "paper", "--iterations", "20"]) == 0
    out = capsys.readouterr().out
    assert "Dijkstra" in out and "229.0611" in out
    assert "corridor optimum" in out and "168.3719" in out
    assert "ACO improved" in out


def test_bad_flag_value_is_exit_2(capsys):
    assert main(["solve", "paper", "--alpha", "-3"]) == 2
    err = capsys.readouterr().err
    assert err == ("antlink solve: error: argument --alpha: '-3': out of range [0, 10]; "
                   "see 'antlink solve --help'\n")


def _flag_cases():
    """Every colony flag of every command that has them: below, above, not a number."""
    from planner.colony.params import COLONY_PARAMS

    for command in ("solve", "bench"):
        for p in COLONY_PARAMS:
            if p.kind in ("int", "float", "grid"):
                # whole-number ends print exactly (the seed's is 4294967295, not 4.29497e+09)
                lo, hi = (str(int(x)) if float(x).is_integer() else f"{x:g}" for x in (p.lo, p.hi))
                yield command, p.flag, [str(p.lo - 1)], ("out of range", lo, hi)
                yield command, p.flag, [str(p.hi * 10 + 1)], ("out of range", lo, hi)
                yield command, p.flag, ["x1"], ("expected", lo, hi)
                yield command, p.flag, [], ("expected one argument",)
            elif p.kind == "choice":
                yield command, p.flag, ["nope"], ("invalid choice: 'nope'", *p.choices)
            elif p.kind == "bool":
                yield command, f"{p.flag}=maybe", [], ("ignored explicit argument 'maybe'",)


@pytest.mark.parametrize("command, flag, values, expected", list(_flag_cases()),
                         ids=lambda v: v if isinstance(v, str) else None)
def test_every_colony_flag_error_is_one_line(command, flag, values, expected, capsys):
    argv = [command, "paper", flag, *values] if command == "solve" else [command, flag, *values]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1, err
    assert err.startswith(f"antlink {command}: error: argument {flag.split('=')[0]}")
    assert err.rstrip().endswith(f"see 'antlink {command} --help'")
    for part in expected:
        assert part in err, (part, err)


def test_help_still_exits_0(capsys):
    assert main(["solve", "--help"]) == 0
    assert "--ants" in capsys.readouterr().out


def test_internal_error_is_one_line_exit_1(monkeypatch, capsys):
    """A genuine bug is not "invalid input": exit 1, one line, a pointer to --debug."""
    import planner.cli.scenes as scenes_command

    def broken(args):
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(scenes_command, "run_scenes", broken)
    assert main(["scenes"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("antlink: internal error: ZeroDivisionError: float division by zero")
    assert "this is a bug" in err and "--debug" in err and len(err.splitlines()) == 1
    with pytest.raises(ZeroDivisionError):
        main(["--debug", "scenes"])
    with pytest.raises(ZeroDivisionError):
        main(["scenes", "--debug"])


def test_config_file_sets_colony_defaults(tmp_path, capsys):
    cfg = tmp_path / "colony.json"
    cfg.write_text(json.dumps({"iterations": 12, "ants": 5}))
    code, r = run_json(capsys, "paper", "--config", str(cfg), "--seed", "3")
    assert code == 0 and r["aco"]["iterations"] == 12 and r["aco"]["seed"] == 3
    cfg.write_text(json.dumps({"wings": 2}))
    assert main(["solve", "paper", "--config", str(cfg)]) == 2
    assert "wings" in capsys.readouterr().err


def test_installed_console_script_runs():
    proc = subprocess.run([sys.executable, "-m", "planner.cli", "solve", "narrow-gap",
                           "--json", "--no-colony"], capture_output=True, text=True, check=True)
    r = json.loads(proc.stdout)
    assert math.isfinite(r["dijkstra"]["length"])


def test_scenes_lists_every_shipped_scene(capsys):
    from planner.formats.load import list_scenes

    assert main(["scenes"]) == 0
    out = capsys.readouterr().out
    assert "invalid" not in out
    for p in list_scenes():
        assert p.stem in out


def test_gap_of_two_equal_optima_prints_as_zero_not_minus_zero():
    from planner.cli.solve import fmt_pct

    assert fmt_pct(-1e-13) == "0.0000 %"  # corridor == global up to rounding
    assert fmt_pct(-0.5) == "-0.5000 %" and fmt_pct(None) == "-"
