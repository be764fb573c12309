"""``antlink bench``: variants x grids x seeds of the colony over scenes, summarised.

The command line of the bench preset (``planner/study/bench.py`` builds the study and writes
``runs.csv``, ``summary.csv`` and the convergence plot; ``planner/study/engine.py`` runs it).
Its flags are added only when the command line names ``bench`` (see ``planner.cli.main``), and
the study modules (numpy) are imported only when it runs.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from planner.cli.sweep import add_engine_arguments
from planner.colony.params import PARAMS_BY_NAME, add_colony_arguments, format_number

__all__ = ["add_command", "add_bench_arguments", "run_bench", "parse_grid"]


def add_command(sub: Any, flags: bool = True) -> argparse.ArgumentParser:
    """The ``bench`` subparser of ``sub`` (``add_subparsers()``); its flags only with ``flags``
    (``solve`` must not pay for building them)."""
    bench = sub.add_parser("bench", help="run variants x grids x seeds and summarise",
                           description="Benchmark the colony variants on scenes.")
    if flags:
        add_bench_arguments(bench)
    bench.set_defaults(func=run_bench, subparser=bench)
    return bench


def parse_grid(text: str) -> int | str:
    """``"paper"`` or an int N in the declared grid range (argparse type)."""
    decl = PARAMS_BY_NAME["grid"]
    if text in decl.choices:
        return text
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected an integer or paper") from None
    lo, hi = decl.bounds
    if not lo <= value <= hi:
        raise argparse.ArgumentTypeError(
            f"{text!r}: out of range [{format_number(lo)}, {format_number(hi)}]")
    return value


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: must be at least 1")
    return value


def add_bench_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``antlink bench``; every colony flag sets the base parameters."""
    parser.add_argument("scenes", nargs="*", metavar="SCENE",
                        help="scene names or JSON paths (default: every shipped scene)")
    parser.add_argument("--seeds", type=_positive, default=10,
                        help="runs per configuration, seeds --seed .. --seed + N - 1 "
                             "(default: 10)")
    parser.add_argument("--variants", nargs="+", choices=("classic", "improved"),
                        default=["classic", "improved"], help="variants to run (default: both)")
    parser.add_argument("--grids", nargs="+", type=parse_grid, default=[11, "paper"],
                        metavar="N|paper", help="lambda grids to run (default: 11 paper)")
    parser.add_argument("--refines", nargs="+", choices=("off", "on"), default=None,
                        help="refine settings to run (default: as --refine / --no-refine)")
    parser.add_argument("--out", type=Path, default=Path("bench-out"),
                        help="output directory for runs.csv, summary.csv, convergence.png")
    parser.add_argument("--no-plot", action="store_true", help="skip the convergence PNG")
    add_engine_arguments(parser)
    add_colony_arguments(parser)


def run_bench(ns: argparse.Namespace) -> int:
    """Run the benchmark described by ``ns`` (from :func:`add_bench_arguments`); exit status.

    A preset of the study engine (``planner/study/engine.py``): runs go to ``--out/study.sqlite`` as
    they finish (a re-run resumes), on every core by default.
    """
    from planner.colony.params import colony_params_from_args
    from planner.study.bench import bench_study, write_bench
    from planner.study.design import StudyError
    from planner.study.engine import Interrupted, load_scenes, run_study

    try:
        refines = None if ns.refines is None else [r == "on" for r in ns.refines]
        study = bench_study(colony_params_from_args(ns), ns.scenes, ns.seeds, ns.variants,
                            ns.grids, refines)
        scenes = load_scenes(study.scenes)
    except (ValueError, OSError) as exc:  # SceneError and StudyError are ValueErrors
        print(f"antlink bench: {exc}", file=sys.stderr)
        return 2
    try:
        outcome = run_study(study, ns.out, workers=ns.workers, scheduler=ns.scheduler,
                            task_seconds=ns.task_seconds, scenes=scenes)
    except Interrupted as exc:
        print(f"antlink bench: {exc} in {ns.out}; run the same command again to resume",
              file=sys.stderr)
        return 130
    except StudyError as exc:
        print(f"antlink bench: {exc}", file=sys.stderr)
        return 2
    write_bench(study, scenes, outcome, ns.out, plot=not ns.no_plot)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Stand-alone entry point (``python -m planner.cli.bench``); the CLI calls run_bench."""
    parser = argparse.ArgumentParser(prog="antlink bench", description=__doc__.splitlines()[0])
    add_bench_arguments(parser)
    return run_bench(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
