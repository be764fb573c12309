"""``antlink sweep``: the command line of a parameter study (engine: ``planner/study/engine.py``).

Every colony parameter of ``planner/colony/params.py`` becomes a flag taking a list of values
(``--alpha 0.5 1.2 2``), generated from the declaration and checked by it; the cartesian
product of the lists is the study. ``--config study.json`` gives the same in a file
(``{"scenes": [...], "params": {"alpha": [0.5, 1.2]}, "seeds": 30}``); flags override it.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from planner.colony.params import PARAMS_BY_NAME, arg_type  # the declaration's own flag parser

if TYPE_CHECKING:
    from planner.study.design import Study
    from planner.study.engine import StudyOutcome

__all__ = ["add_command", "add_sweep_arguments", "add_engine_arguments", "run_sweep",
           "study_from_args", "finish_study"]

STUDY_MAX_BYTES = 1024 * 1024
STUDY_MAX_DEPTH = 4


def add_command(sub: Any, flags: bool = True) -> argparse.ArgumentParser:
    """The ``sweep`` subparser of ``sub`` (``add_subparsers()``); its flags (one list-valued
    flag per colony parameter) only with ``flags``."""
    sweep = sub.add_parser("sweep", help="a parameter study: lists of colony parameters x "
                           "scenes x seeds, on every core or a Dask cluster",
                           description="Run the cartesian product of colony parameter lists "
                           "over scenes and seeds; resumable (DIR/study.sqlite), with a "
                           "report (DIR/report/index.html). See docs/sweeps.md.")
    if flags:
        add_sweep_arguments(sweep)
    sweep.set_defaults(func=run_sweep, subparser=sweep)
    return sweep


def _int_in(lo: int, hi: int) -> Callable[[str], int]:
    """An argparse ``type=`` parsing an integer in [lo, hi]."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r}: expected an integer") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"{text!r}: out of range [{lo}, {hi}]")
        return value

    return parse


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a number") from None
    if not 0.01 <= value <= 3600:
        raise argparse.ArgumentTypeError(f"{text!r}: out of range [0.01, 3600]")
    return value


def add_engine_arguments(parser: argparse.ArgumentParser) -> None:
    """Where a study runs: ``--workers``, ``--scheduler``, ``--task-seconds``."""
    group = parser.add_argument_group("compute", "where the runs go")
    group.add_argument("--workers", type=_int_in(1, 4096), default=None,
                       help=f"local worker processes (default: every core, here "
                            f"{os.cpu_count()}); 1 runs in this process")
    group.add_argument("--scheduler", metavar="ADDRESS|local", default=None,
                       help="run on a Dask cluster: a scheduler address (tcp://host:8786) or "
                            "'local' for a LocalCluster with --workers workers and its "
                            "dashboard (needs pip install 'antlink[dask]')")
    group.add_argument("--task-seconds", type=_seconds, default=1.0, metavar="S",
                       help="target duration of one task, a chunk of seeds (default: 1)")


def add_sweep_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``antlink sweep``: one list-valued flag per colony parameter."""
    from planner.study.design import SWEPT_PARAMS

    parser.add_argument("scenes", nargs="*", metavar="SCENE",
                        help="scene names or JSON paths (default: the config's, else every "
                             "shipped scene)")
    parser.add_argument("--config", dest="study_config", metavar="STUDY.json",
                        help="the study as JSON: scenes, params {name: [values]}, seeds, seed; "
                             "flags override it")
    parser.add_argument("--seeds", type=_int_in(1, 1_000_000), default=None,
                        help="runs per scene and parameter set (default: 10)")
    parser.add_argument("--seed", type=arg_type(PARAMS_BY_NAME["seed"]), default=None,
                        help="root of the per-run seeds (numpy SeedSequence entropy; default 0)")
    parser.add_argument("--out", type=Path, default=Path("sweep-out"), metavar="DIR",
                        help="study directory: study.sqlite (resumable) and report/ "
                             "(default: sweep-out)")
    parser.add_argument("--no-report", action="store_true", help="skip DIR/report/")
    parser.add_argument("--quiet", action="store_true", help="no progress bar or lines")
    add_engine_arguments(parser)
    group = parser.add_argument_group(
        "colony", "ant colony parameters, each a list of values (docs/parameters.md)")
    for name in SWEPT_PARAMS:
        p = PARAMS_BY_NAME[name]
        flags = [p.flag] + (["--variants"] if name == "variant" else [])
        rng = f" [{p.lo:g}..{p.hi:g}]" if p.kind in ("int", "float") else ""
        help_text = f"{p.help}{rng} (default: {p.default})"
        if p.kind == "bool":
            group.add_argument(*flags, dest=name, nargs="+", choices=("on", "off"),
                               default=None, help=help_text)
        elif p.kind == "choice":
            group.add_argument(*flags, dest=name, nargs="+", choices=p.choices, default=None,
                               help=help_text)
        else:
            metavar = "N|paper" if p.kind == "grid" else name.upper()
            group.add_argument(*flags, dest=name, nargs="+", type=arg_type(p), default=None,
                               metavar=metavar, help=help_text)


def study_from_args(ns: argparse.Namespace) -> Study:
    """The study of the command line: the config file's, with the flags given on top.

    Raises:
        StudyError: invalid study (one line, naming the file and the key or value).
    """
    from planner.study.design import SWEPT_PARAMS, Study, StudyError

    data: dict[str, Any] = {}
    if ns.study_config:
        from planner.jsonfile import JSONFileError, read_json_file

        try:
            raw = read_json_file(ns.study_config, max_bytes=STUDY_MAX_BYTES,
                                 max_depth=STUDY_MAX_DEPTH)
            data = Study.from_dict(raw).to_dict()
        except JSONFileError as exc:
            raise StudyError(f"--config {exc}") from None
        except StudyError as exc:
            raise StudyError(f"--config {ns.study_config}: {exc}") from None
    params = dict(data.get("params", {}))
    for name in SWEPT_PARAMS:
        values = getattr(ns, name, None)
        if values is not None:
            params[name] = [v == "on" for v in values] if PARAMS_BY_NAME[name].kind == "bool" \
                else values
    data["params"] = params
    if ns.scenes:
        data["scenes"] = list(ns.scenes)
    if ns.seeds is not None:
        data["seeds"] = ns.seeds
    if ns.seed is not None:
        data["seed"] = ns.seed
    return Study.from_dict(data)


def run_sweep(ns: argparse.Namespace) -> int:
    """Handler of ``antlink sweep``; returns the exit status."""
    from planner.scene.errors import SceneError
    from planner.study.design import StudyError
    from planner.study.engine import Interrupted, run_study

    prog = "antlink sweep"
    try:
        study = study_from_args(ns)
        outcome = run_study(study, ns.out, workers=ns.workers, scheduler=ns.scheduler,
                            task_seconds=ns.task_seconds, progress=not ns.quiet)
    except (StudyError, SceneError) as exc:
        print(f"{prog}: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    except Interrupted as exc:
        print(f"{prog}: {exc} in {ns.out}; run the same command again to resume",
              file=sys.stderr)
        return 130
    finish_study(study, outcome, ns.out, report=not ns.no_report)
    return 0


def finish_study(study: Study, outcome: StudyOutcome, out: Path, report: bool = True
                 ) -> list[dict]:
    """Print the one-screen summary, write ``out/report/``; returns the study's rows."""
    from planner.study.report import aggregate, summary_lines, write_report
    from planner.study.store import StudyStore

    with StudyStore(out) as store:
        rows = store.rows(outcome.keys)
    swept = study.swept
    values = {n: list(study.params[n]) for n in swept}
    groups = aggregate(rows, swept)
    n_sc = len(outcome.scenes) - len(outcome.unreachable)
    rate = outcome.ran / outcome.wall_s if outcome.wall_s > 0 else 0.0
    print(f"study: {n_sc} scene(s) x {study.n_variants} parameter set(s) x {study.seeds} "
          f"seed(s) = {outcome.total} runs: {outcome.ran} run now in {outcome.tasks} tasks "
          f"({rate:.2f} runs/s, {outcome.wall_s:.1f} s), {outcome.skipped} from earlier")
    if swept:
        print("swept: " + "; ".join(f"{n} {' '.join(map(str, values[n]))}" for n in swept))
    if groups:
        for line in summary_lines(groups, rows, swept, values):
            print(line)
    print(f"runs: {outcome.store_path}")
    if report and groups:
        notes = write_report(out / "report", groups, rows, swept, values, study.to_dict())
        for note in notes:
            print(note)
        print(f"report: {out / 'report' / 'index.html'}")
    return rows
